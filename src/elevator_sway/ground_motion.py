"""Ground-motion records and seeded synthetic earthquake ground motion (issue 17, first part).

Readers
    :func:`read_at2` reads a PEER NGA ``.AT2`` acceleration file, :func:`read_ground_csv` a plain two-column
    CSV (time [s], acceleration). Both are small strict parsers: nothing is evaluated, and a malformed file is
    refused with a :class:`GroundMotionError` naming the file, the line and the field. No PyPI library was taken
    for this: the ones that read AT2 (quakeio 0.1.x, earthquakepy, ground-motion-tools) are young one-person
    packages, and none refuses malformed files with the line named; the format is four header lines and a
    list of numbers.

Synthetic motion
    :func:`kanai_tajimi_psd` is the Kanai-Tajimi spectrum with the Clough-Penzien high-pass, and
    :func:`synthetic_ground_motion` draws a seeded record of it (filtered Gaussian white noise) under an
    envelope (:func:`saragoni_hart_envelope`, :func:`trapezoid_envelope`).

Every acceleration returned is in m/s2, every time in s. Records in g are converted with standard gravity
``STANDARD_GRAVITY`` = 9.80665 m/s2 (the unit "g" of strong-motion data is standard gravity, not the local
gravity ``Parameters.g`` the elevator model uses); the readers take ``g=`` to use another value.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .building import DEFAULT_MODAL_MASS, check_ground_acceleration

__all__ = ["STANDARD_GRAVITY", "GroundMotion", "GroundMotionError", "read_at2", "read_ground_csv", "WindForce",
           "read_wind_csv", "read_ground_motion", "von_karman_psd", "davenport_psd", "roof_acceleration_gain",
           "wind_force_psd", "synthetic_wind_force", "WIND_SPECTRA",
           "kanai_tajimi_psd", "saragoni_hart_envelope", "trapezoid_envelope", "synthetic_ground_motion"]

STANDARD_GRAVITY = 9.80665
"""Standard gravity [m/s2] (CGPM 1901): the value of the unit g in strong-motion records."""


class GroundMotionError(ValueError):
    """A ground-motion file or a synthetic-motion parameter that cannot be used; names the line and field or parameter."""


@dataclass(frozen=True, eq=False)
class GroundMotion:
    """A ground acceleration record a(t).

    Attributes
    ----------
    t : ndarray
        Sample times [s], strictly increasing (from 0 for an AT2 file).
    a : ndarray
        Ground acceleration [m/s2], after the scale factor and the baseline correction.
    dt : float or None
        The time step [s] if the samples are equally spaced (always for AT2 and synthetic records), else None.
    npts : int
        Number of samples.
    title : str
        Record title (AT2 line 2, the CSV header, or a description of the synthetic motion).
    source : str or None
        The file it was read from (None for a synthetic motion).
    units : str
        Units of ``a``: always ``"m/s2"``.
    file_units : str
        Units of the acceleration in the file: ``"g"`` or ``"m/s2"``.
    scale : float
        The scale factor applied to the file's values (dimensionless).
    baseline : float
        The baseline (time-weighted mean) removed from the scaled record [m/s2]; 0.0 if not corrected.
    """

    t: np.ndarray
    a: np.ndarray
    dt: float | None
    npts: int
    title: str
    source: str | None
    units: str = "m/s2"
    file_units: str = "m/s2"
    scale: float = 1.0
    baseline: float = 0.0
    info: dict = field(default_factory=dict)

    @property
    def pga(self) -> float:
        """Peak ground acceleration max |a| [m/s2]."""
        return float(np.max(np.abs(self.a)))

    @property
    def duration(self) -> float:
        """t[-1] - t[0] [s]."""
        return float(self.t[-1] - self.t[0])


# ---------------------------------------------------------------- shared post-processing

def _positive(name: str, value, unit: str | None = None) -> float:
    """``value`` as a float, or GroundMotionError naming ``name`` (and ``unit``) unless finite and > 0."""
    rule = "must be a finite number > 0" + (f" [{unit}]" if unit else "")
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise GroundMotionError(f"{name} = {value!r} {rule}") from None
    if not (math.isfinite(value) and value > 0):
        raise GroundMotionError(f"{name} = {value!r} {rule}")
    return value


def _time_mean(t: np.ndarray, a: np.ndarray) -> float:
    """Time-weighted (trapezoidal) mean of a(t) [units of a]: removing it makes the final velocity zero."""
    return float(np.sum(0.5 * (a[1:] + a[:-1]) * np.diff(t)) / (t[-1] - t[0]))


def _finish(t, a_file, *, dt, title, source, file_units, scale, baseline_correct, g) -> GroundMotion:
    scale = _positive("scale", scale)
    to_si = _positive("g", g) if file_units == "g" else 1.0
    a = np.asarray(a_file, dtype=float) * (to_si * scale)
    check_ground_acceleration(t, a, source, file_units, GroundMotionError)
    base = 0.0
    if baseline_correct:
        base = _time_mean(t, a)
        a = a - base
    return GroundMotion(t=t, a=a, dt=dt, npts=int(t.size), title=title, source=source, file_units=file_units,
                        scale=scale, baseline=base)


_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?\Z")


def _number(text: str, where: str, name: str) -> float:
    """A plain decimal number (no nan/inf, no underscores, nothing evaluated), finite."""
    if not _NUMBER.match(text):
        raise GroundMotionError(f"{where}: field {name} = {text!r} is not a number")
    value = float(text)
    if not math.isfinite(value):
        raise GroundMotionError(f"{where}: field {name} = {text!r} is not finite")
    return value


# ---------------------------------------------------------------- PEER NGA .AT2

_NUM = r"([+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)"
_AT2_LINE4 = (
    # NGA-West2: "NPTS=  3930, DT=   .0100 SEC" (comma, SEC and case vary)
    re.compile(rf"\s*NPTS\s*=\s*{_NUM}\s*,?\s*DT\s*=\s*{_NUM}\s*(?:SECS?\.?)?\s*,?\s*\Z", re.IGNORECASE),
    # older PEER/NGA: "  3930    .01000    NPTS, DT"
    re.compile(rf"\s*{_NUM}\s*,?\s*{_NUM}\s*,?\s*NPTS\s*,?\s*DT\b.*\Z", re.IGNORECASE),
)
_AT2_UNITS = re.compile(r"\bUNITS?\s+OF\s+(\S+)", re.IGNORECASE)


def read_at2(path, *, scale: float = 1.0, baseline_correct: bool = False, g: float = STANDARD_GRAVITY) -> GroundMotion:
    """Read a PEER NGA ``.AT2`` ground-acceleration file.

    The format: line 1 a banner (``PEER NGA STRONG MOTION DATABASE RECORD``); line 2 the record title
    (event, date, station, component); line 3 the quantity and units (``ACCELERATION TIME SERIES IN UNITS
    OF G``: only acceleration in g is accepted); line 4 ``NPTS= 3930, DT= .0100 SEC`` (or the older
    ``3930  .01000  NPTS, DT``); then the NPTS accelerations [g], several per line, separated by blanks.

    Parameters
    ----------
    path : str or Path
        The file.
    scale : float
        Scale factor on the record (> 0, dimensionless).
    baseline_correct : bool
        Subtract the time-weighted mean of the scaled record (so that its final velocity is zero).
    g : float
        The value of one g [m/s2]; standard gravity by default.

    Returns
    -------
    GroundMotion
        t = i dt [s] for i = 0..NPTS-1, a [m/s2], dt [s], npts, title (line 2), source (the path).

    Raises
    ------
    GroundMotionError
        Naming the line and field: a missing header line, no NPTS/DT, NPTS not a positive integer, DT not > 0,
        units other than g, a token that is not a number, a non-finite value, or a count of values other
        than NPTS.
    """
    src = str(path)
    with open(path, encoding="utf-8", errors="strict") as fh:
        lines = fh.read().splitlines()
    if len(lines) < 4:
        raise GroundMotionError(f"{src}:{len(lines) + 1}: the header is missing (an AT2 file has 4 header lines; "
                                f"found {len(lines)} lines)")
    title = lines[1].strip()
    m = _AT2_UNITS.search(lines[2])
    if m is None:
        raise GroundMotionError(f"{src}:3: field 'units': no 'UNITS OF G' in {lines[2].strip()!r}")
    if not lines[2].strip().upper().startswith("ACCELERATION") or m.group(1).upper().rstrip(".,") != "G":
        raise GroundMotionError(f"{src}:3: field 'units': {lines[2].strip()!r} is not an acceleration in g")
    for pattern in _AT2_LINE4:
        m = pattern.match(lines[3])
        if m:
            break
    else:
        raise GroundMotionError(f"{src}:4: fields 'NPTS' and 'DT' not found in {lines[3].strip()!r} "
                                f"(expected e.g. 'NPTS=  3930, DT=   .0100 SEC')")
    npts_text, dt_text = m.group(1), m.group(2)
    if not re.fullmatch(r"\+?\d+", npts_text) or int(npts_text) < 2:
        raise GroundMotionError(f"{src}:4: field 'NPTS' = {npts_text!r} must be an integer >= 2")
    npts = int(npts_text)
    dt = float(dt_text)
    if not (math.isfinite(dt) and dt > 0):
        raise GroundMotionError(f"{src}:4: field 'DT' = {dt_text!r} must be a finite number > 0 [s]")
    values: list[float] = []
    last = 4
    for lineno, line in enumerate(lines[4:], start=5):
        tokens = line.split()
        if not tokens:
            continue
        for k, token in enumerate(tokens, start=1):
            if len(values) == npts:
                raise GroundMotionError(f"{src}:{lineno}: field {k} = {token!r}: more values than NPTS = {npts}")
            values.append(_number(token, f"{src}:{lineno}", f"{k}"))
        last = lineno
    if len(values) != npts:
        raise GroundMotionError(f"{src}:{last}: field 'NPTS' = {npts} but the file has {len(values)} values")
    t = np.arange(npts) * dt
    return _finish(t, np.array(values), dt=dt, title=title, source=src, file_units="g", scale=scale,
                   baseline_correct=baseline_correct, g=g)


# ---------------------------------------------------------------- two-column CSV

def read_ground_csv(path, *, units: str = "m/s2", scale: float = 1.0, baseline_correct: bool = False,
                    g: float = STANDARD_GRAVITY) -> GroundMotion:
    """Read a two-column CSV ground-acceleration record: time [s], acceleration.

    One optional header row (its first field not a number, e.g. ``time,a``); then one sample per row, two
    comma-separated fields. Blank lines and lines starting with ``#`` are skipped.

    Parameters
    ----------
    path : str or Path
        The file.
    units : {"m/s2", "g"}
        Units of the acceleration column; "g" is multiplied by ``g``.
    scale : float
        Scale factor on the record (> 0, dimensionless).
    baseline_correct : bool
        Subtract the time-weighted mean of the scaled record (so that its final velocity is zero).
    g : float
        The value of one g [m/s2]; standard gravity by default.

    Returns
    -------
    GroundMotion
        t [s] as in the file, a [m/s2]; dt [s] if the times are equally spaced (to 1e-9 relative), else None.

    Raises
    ------
    GroundMotionError
        Naming the line and field: a row without exactly two fields, a field that is not a number, a
        non-finite value, a time that does not increase, fewer than two samples, or unknown ``units``.
    """
    if units not in ("m/s2", "g"):
        raise GroundMotionError(f"units = {units!r} must be 'm/s2' or 'g'")
    src = str(path)
    t, acc, title = _read_two_columns(src, "acceleration")
    steps = np.diff(t)
    dt = float(np.mean(steps)) if np.all(np.abs(steps - steps[0]) <= 1e-9 * abs(steps[0])) else None
    return _finish(t, acc, dt=dt, title=title, source=src, file_units=units, scale=scale,
                   baseline_correct=baseline_correct, g=g)


def _read_two_columns(src: str, second: str) -> tuple[np.ndarray, np.ndarray, str]:
    """(t [s], values, title) of a two-column CSV (time, ``second``): the strict parser of :func:`read_ground_csv`
    and :func:`read_wind_csv`; GroundMotionError naming the file, line and field."""
    with open(src, encoding="utf-8", errors="strict") as fh:
        lines = fh.read().splitlines()
    ts: list[float] = []
    acc: list[float] = []
    title = Path(src).stem
    first = True
    for lineno, line in enumerate(lines, start=1):
        text = line.strip()
        if not text or text.startswith("#"):
            continue
        fields = [f.strip() for f in text.split(",")]
        if first and fields and not _NUMBER.match(fields[0]):
            first = False
            if len(fields) != 2:
                raise GroundMotionError(f"{src}:{lineno}: the header has {len(fields)} fields; expected 2 "
                                        f"(time [s], {second})")
            title = f"{Path(src).stem} ({', '.join(fields)})"
            continue
        first = False
        if len(fields) != 2:
            raise GroundMotionError(f"{src}:{lineno}: {len(fields)} fields; expected 2 (time [s], {second})")
        where = f"{src}:{lineno}"
        t_i = _number(fields[0], where, "'time'")
        a_i = _number(fields[1], where, f"'{second}'")
        if ts and t_i <= ts[-1]:
            raise GroundMotionError(f"{where}: field 'time' = {fields[0]!r} does not increase (previous {ts[-1]!r})")
        ts.append(t_i)
        acc.append(a_i)
    if len(ts) < 2:
        raise GroundMotionError(f"{src}: needs at least two samples (found {len(ts)})")
    return np.array(ts), np.array(acc), title


def read_ground_motion(path, *, units: str | None = None, scale: float = 1.0,
                       baseline_correct: bool = False) -> GroundMotion:
    """Read a ground-acceleration record by its suffix: ``.AT2`` (any case) with :func:`read_at2`, anything else
    as a two-column CSV with :func:`read_ground_csv` (``units`` "m/s2", the default, or "g"). An AT2 file states
    its units itself (g); ``units="m/s2"`` for one is refused. Returns a :class:`GroundMotion` in m/s2."""
    if Path(str(path)).suffix.lower() == ".at2":
        if units not in (None, "g"):
            raise GroundMotionError(f"{path}: units = {units!r}: a PEER .AT2 file is in g (its line 3 says so)")
        return read_at2(path, scale=scale, baseline_correct=baseline_correct)
    return read_ground_csv(path, units=units or "m/s2", scale=scale, baseline_correct=baseline_correct)


@dataclass(frozen=True, eq=False)
class WindForce:
    """A modal (roof-level) wind force record F(t) on the building's fundamental mode.

    Attributes: ``t`` sample times [s], strictly increasing; ``F`` force [N]; ``title``; ``source`` (the file, or
    None for a synthetic record); ``info`` (the generator's parameters and measured figures).
    """

    t: np.ndarray
    F: np.ndarray
    title: str
    source: str | None
    info: dict = field(default_factory=dict)


def read_wind_csv(path, *, scale: float = 1.0) -> WindForce:
    """Read a two-column CSV wind record: time [s], modal (roof-level) wind force [N] on the fundamental mode.

    The same strict format as :func:`read_ground_csv` (one optional header row, ``#`` comments, two
    comma-separated numbers per row, times strictly increasing). ``scale`` (> 0) multiplies the force.

    Returns
    -------
    WindForce
        t [s], F [N], title, source (the path).
    """
    scale = _positive("scale", scale)
    src = str(path)
    t, force, title = _read_two_columns(src, "force")
    return WindForce(t=t, F=force * scale, title=title, source=src, info={"scale": scale})


# ---------------------------------------------------------------- Kanai-Tajimi / Clough-Penzien

def _kt_cp_response(f, T_g, zeta_g, T_f, zeta_f):
    """Complex frequency response H(i w) of the KT filter times the CP high-pass at frequencies f [Hz]."""
    s = 2j * np.pi * np.asarray(f, dtype=float)
    wg, wf = 2 * np.pi / T_g, 2 * np.pi / T_f
    h_kt = (wg**2 + 2 * zeta_g * wg * s) / (s**2 + 2 * zeta_g * wg * s + wg**2)
    h_cp = s**2 / (s**2 + 2 * zeta_f * wf * s + wf**2)
    return h_kt * h_cp


def kanai_tajimi_psd(f, g0: float, T_g: float, zeta_g: float = 0.4, T_f: float | None = None,
                     zeta_f: float | None = None):
    """One-sided Kanai-Tajimi PSD with the Clough-Penzien high-pass, G(f) [(m/s2)^2/Hz].

    With w = 2 pi f, w_g = 2 pi / T_g and w_f = 2 pi / T_f::

        G(f) = G0 * (w_g^4 + 4 z_g^2 w_g^2 w^2) / ((w_g^2 - w^2)^2 + 4 z_g^2 w_g^2 w^2)
                  * w^4 / ((w_f^2 - w^2)^2 + 4 z_f^2 w_f^2 w^2)

    The first factor is Kanai's (1957) and Tajimi's (1960) soil filter: the absolute acceleration of a
    linear oscillator (the site, period T_g, damping z_g) on bedrock shaken by white noise of one-sided PSD
    G0. The second is the high-pass of Clough & Penzien (Dynamics of Structures, 1975, §21; 3rd ed. 2003)
    that removes the KT spectrum's finite value at w = 0, which would give unbounded ground velocity and
    displacement.

    Parameters
    ----------
    f : array_like
        Frequencies [Hz], >= 0.
    g0 : float
        One-sided PSD of the bedrock white noise [(m/s2)^2/Hz], > 0.
    T_g : float
        The site's predominant period [s] (2 pi / w_g), > 0; long-period ground motion: several seconds.
    zeta_g : float
        The site's damping ratio (dimensionless), > 0.
    T_f : float, optional
        Period of the high-pass [s]; default 10 T_g (w_f = 0.1 w_g, Clough & Penzien's usual choice).
    zeta_f : float, optional
        Damping ratio of the high-pass; default zeta_g.

    Returns
    -------
    ndarray
        G(f) [(m/s2)^2/Hz], shaped like ``f``.
    """
    T_g, zeta_g, T_f, zeta_f = _kt_cp_params(T_g, zeta_g, T_f, zeta_f)
    g0 = _positive("g0", g0, "(m/s2)^2/Hz")
    return g0 * np.abs(_kt_cp_response(f, T_g, zeta_g, T_f, zeta_f)) ** 2


def _kt_cp_params(T_g, zeta_g, T_f, zeta_f):
    T_g = _positive("T_g", T_g, "s")
    zeta_g = _positive("zeta_g", zeta_g, "-")
    T_f = 10.0 * T_g if T_f is None else _positive("T_f", T_f, "s")
    zeta_f = zeta_g if zeta_f is None else _positive("zeta_f", zeta_f, "-")
    if T_f <= T_g:
        raise GroundMotionError(f"T_f = {T_f!r} must exceed T_g = {T_g!r} [s] (the high-pass lies below the site's frequency)")
    return T_g, zeta_g, T_f, zeta_f


def saragoni_hart_envelope(t, duration: float, eps: float = 0.2, eta: float = 0.05):
    """Saragoni & Hart (1974) envelope w(t) = a (t/T)^b exp(-c t/T) (dimensionless), zero for t < 0.

    Parameterised as by Boore (2003, Pure Appl. Geophys. 160, eq. 9): the peak w = 1 lies at t = eps T and
    w(T) = eta, with b = -eps ln(eta) / (1 + eps (ln(eps) - 1)), c = b / eps, a = (e / eps)^b.

    Parameters
    ----------
    t : array_like
        Times [s].
    duration : float
        T [s], > 0.
    eps, eta : float
        Where the peak lies (fraction of T, 0 < eps < 1) and the level at T (0 < eta < 1).

    Returns
    -------
    ndarray
        w(t), dimensionless, shaped like ``t``.
    """
    T = _positive("duration", duration, "s")
    if not 0 < eps < 1:
        raise GroundMotionError(f"eps = {eps!r} must lie in (0, 1)")
    if not 0 < eta < 1:
        raise GroundMotionError(f"eta = {eta!r} must lie in (0, 1)")
    b = -eps * math.log(eta) / (1 + eps * (math.log(eps) - 1))
    c, a = b / eps, (math.e / eps) ** b
    x = np.maximum(np.asarray(t, dtype=float) / T, 0.0)
    return a * x**b * np.exp(-c * x)


def trapezoid_envelope(t, duration: float, rise: float = 0.1, hold: float = 0.5):
    """Trapezoid envelope (dimensionless): linear rise 0 -> 1 over ``rise`` T, 1 until (rise + hold) T, linear
    decay to 0 at T; zero outside [0, T].

    Parameters
    ----------
    t : array_like
        Times [s].
    duration : float
        T [s], > 0.
    rise, hold : float
        Fractions of T (> 0, rise + hold < 1).

    Returns
    -------
    ndarray
        w(t), shaped like ``t``.
    """
    T = _positive("duration", duration, "s")
    if not (rise > 0 and hold > 0 and rise + hold < 1):
        raise GroundMotionError(f"rise = {rise!r}, hold = {hold!r} must be > 0 with rise + hold < 1")
    x = np.asarray(t, dtype=float) / T
    return np.interp(x, [0.0, rise, rise + hold, 1.0], [0.0, 1.0, 1.0, 0.0], left=0.0, right=0.0)


_ENVELOPES = {"saragoni-hart": saragoni_hart_envelope, "trapezoid": trapezoid_envelope}


def synthetic_ground_motion(duration: float, dt: float, T_g: float, *, seed, zeta_g: float = 0.4,
                            T_f: float | None = None, zeta_f: float | None = None, pga: float | None = None,
                            g0: float | None = None, envelope: str | None = "saragoni-hart") -> GroundMotion:
    """A seeded synthetic earthquake ground acceleration: Kanai-Tajimi / Clough-Penzien filtered white noise
    under an envelope.

    Gaussian white noise of one-sided PSD ``g0`` (variance g0 / (2 dt) per sample) is filtered by the
    KT x CP frequency response H(i w) (see :func:`kanai_tajimi_psd`; the filter is applied exactly at the FFT
    frequencies, i.e. as a circular convolution over the record), so that the stationary process has the
    one-sided PSD ``kanai_tajimi_psd(f, g0, T_g, zeta_g, T_f, zeta_f)``; it is then multiplied by the
    envelope (none: the stationary sample). With ``pga`` the final record is scaled so that max |a| = pga.

    Parameters
    ----------
    duration : float
        Record length [s], > 0.
    dt : float
        Time step [s], > 0; resolve the site's frequency (dt well below T_g / 10).
    T_g : float
        The site's predominant period [s]; long-period ground motion (deep sedimentary basins): 2-10 s.
    seed : int or numpy.random.Generator
        Required: the same seed gives the same record bit for bit.
    zeta_g, T_f, zeta_f : float
        Site damping, high-pass period [s] (default 10 T_g) and damping (default zeta_g).
    pga : float, optional
        Target peak ground acceleration [m/s2] (> 0). Exactly one of ``pga`` and ``g0``.
    g0 : float, optional
        Bedrock white-noise one-sided PSD [(m/s2)^2/Hz] (> 0), the intensity.
    envelope : {"saragoni-hart", "trapezoid", None}
        The envelope over [0, duration] (defaults of :func:`saragoni_hart_envelope`,
        :func:`trapezoid_envelope`); None: stationary.

    Returns
    -------
    GroundMotion
        t = i dt [s] (i = 0..n-1, n = round(duration / dt) + 1), a [m/s2]; ``info`` holds the parameters.
    """
    duration = _positive("duration", duration, "s")
    dt = _positive("dt", dt, "s")
    T_g, zeta_g, T_f, zeta_f = _kt_cp_params(T_g, zeta_g, T_f, zeta_f)
    if (pga is None) == (g0 is None):
        raise GroundMotionError("give exactly one of pga [m/s2] and g0 [(m/s2)^2/Hz]")
    if pga is not None:
        pga = _positive("pga", pga, "m/s2")
    level = 1.0 if g0 is None else _positive("g0", g0, "(m/s2)^2/Hz")
    if dt > T_g / 10:
        raise GroundMotionError(f"dt = {dt!r} must be <= T_g / 10 = {T_g / 10!r} [s] to resolve the site's period")
    if envelope is not None and envelope not in _ENVELOPES:
        raise GroundMotionError(f"envelope = {envelope!r} must be one of {sorted(_ENVELOPES)} or None")
    if isinstance(seed, np.random.Generator):
        rng = seed
    elif isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
        rng = np.random.default_rng(int(seed))
    else:
        raise GroundMotionError(f"seed = {seed!r} must be an int or a numpy.random.Generator (no unseeded motion)")
    n = int(round(duration / dt)) + 1
    w = rng.standard_normal(n) * math.sqrt(level / (2.0 * dt))
    f = np.fft.rfftfreq(n, dt)
    a = np.fft.irfft(np.fft.rfft(w) * _kt_cp_response(f, T_g, zeta_g, T_f, zeta_f), n)
    t = np.arange(n) * dt
    if envelope is not None:
        a = a * _ENVELOPES[envelope](t, duration)
    if pga is not None:
        a = a * (pga / np.max(np.abs(a)))
    info = dict(T_g=T_g, zeta_g=zeta_g, T_f=T_f, zeta_f=zeta_f, pga=pga, g0=g0, envelope=envelope,
                seed=seed if not isinstance(seed, np.random.Generator) else "Generator")
    title = (f"synthetic KT-CP ground motion T_g={T_g:g} s zeta_g={zeta_g:g} T_f={T_f:g} s zeta_f={zeta_f:g} "
             f"envelope={envelope} seed={info['seed']}")
    return GroundMotion(t=t, a=a, dt=dt, npts=n, title=title, source=None, info=info)


# ---------------------------------------------------------------- wind: gust spectra and the modal wind force

WIND_SPECTRA = ("von-karman", "davenport")


def von_karman_psd(f, U: float, L_u: float = 300.0):
    """Von Kármán's one-sided PSD of the along-wind gust u' with unit variance, S_u(f) [1/Hz]:

    S_u(f) = 4 (L_u / U) / (1 + 70.8 (f L_u / U)^2)^(5/6)

    (von Kármán 1948; in this form ESDU 74031 / 85020 and Simiu & Scanlan, Wind Effects on Structures, 3rd ed.
    1996, eq. 2.3.32). Its integral over f in [0, inf) is 1.

    Parameters
    ----------
    f : array_like
        Frequencies [Hz], >= 0.
    U : float
        Mean wind speed at the building's height [m/s], > 0.
    L_u : float
        Integral length scale of the along-wind turbulence [m], > 0 (EN 1991-1-4 takes 300 m at 200 m height).

    Returns
    -------
    ndarray
        S_u(f) [1/Hz] (multiply by sigma_u^2 [(m/s)^2] for the gust PSD [(m/s)^2/Hz]).
    """
    U = _positive("U", U, "m/s")
    L_u = _positive("L_u", L_u, "m")
    n = np.asarray(f, dtype=float) * L_u / U
    return 4.0 * (L_u / U) / (1.0 + 70.8 * n * n) ** (5.0 / 6.0)


def davenport_psd(f, U10: float):
    """Davenport's (1961) one-sided PSD of the along-wind gust with unit variance, S_u(f) [1/Hz]:

    f S_u(f) / (kappa U10^2) = 4 x^2 / (1 + x^2)^(4/3),  x = 1200 f / U10,

    whose variance is 6 kappa U10^2; divided by it, S_u(f) = (2/3) x^2 / (f (1 + x^2)^(4/3)) (Davenport, Q. J. R.
    Meteorol. Soc. 87, 1961; Simiu & Scanlan 1996, eq. 2.3.28). Independent of height; U10 is the mean speed
    at 10 m [m/s]. S_u(0) = 0.

    Returns
    -------
    ndarray
        S_u(f) [1/Hz], shaped like ``f``.
    """
    U10 = _positive("U10", U10, "m/s")
    f = np.asarray(f, dtype=float)
    x = 1200.0 * f / U10
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (2.0 / 3.0) * x * x / (f * (1.0 + x * x) ** (4.0 / 3.0))
    return np.where(f > 0, s, 0.0)


def _gust_psd(f, spectrum: str, U: float, L_u: float):
    if spectrum == "von-karman":
        return von_karman_psd(f, U, L_u)
    if spectrum == "davenport":
        return davenport_psd(f, U)
    raise GroundMotionError(f"spectrum = {spectrum!r} must be one of {list(WIND_SPECTRA)}")


def roof_acceleration_gain(f, T1: float, zeta: float):
    """|H(f)|^2 of the modal building from the modal forcing F / M [m/s2] to the roof acceleration q'' [m/s2]:
    W^4 / ((w^2 - W^2)^2 + (2 zeta w W)^2), W = 2 pi f, w = 2 pi / T1 (dimensionless)."""
    W = 2 * np.pi * np.asarray(f, dtype=float)
    w = 2 * np.pi / _positive("T1", T1, "s")
    return W**4 / ((w * w - W * W) ** 2 + (2 * zeta * w * W) ** 2)


def wind_force_psd(f, a_rms: float, T1: float, zeta: float, modal_mass: float, U: float, *,
                   spectrum: str = "von-karman", L_u: float = 300.0, f_max: float | None = None):
    """One-sided PSD S_F(f) [N^2/Hz] of the fluctuating modal wind force that :func:`synthetic_wind_force` draws:
    the gust spectrum (quasi-steady drag, F' = rho C_D A U u', so S_F = c^2 S_u with the aerodynamic admittance
    taken as 1), scaled so that the modal building (T1 [s], zeta, modal_mass [kg]) has the roof acceleration
    RMS ``a_rms`` [m/s2]: c^2 = a_rms^2 M^2 / integral_0^f_max |H(f)|^2 S_u(f) df (:func:`roof_acceleration_gain`;
    f_max the Nyquist frequency of the record, default 50 / T1)."""
    a_rms = _positive("a_rms", a_rms, "m/s2")
    modal_mass = _positive("modal_mass", modal_mass, "kg")
    if not (math.isfinite(zeta) and 0 < zeta < 1):
        raise GroundMotionError(f"zeta = {zeta!r} must lie in (0, 1)")
    f_max = 50.0 / T1 if f_max is None else _positive("f_max", f_max, "Hz")
    grid = np.linspace(0.0, f_max, 200001)
    integrand = roof_acceleration_gain(grid, T1, zeta) * _gust_psd(grid, spectrum, U, L_u)
    variance = float(np.sum(0.5 * (integrand[1:] + integrand[:-1]) * np.diff(grid)))
    c2 = (a_rms * modal_mass) ** 2 / variance
    return c2 * _gust_psd(f, spectrum, U, L_u)


def synthetic_wind_force(duration: float, dt: float, U: float, *, seed, a_rms: float, T1: float,
                         zeta: float = 0.02, modal_mass: float = DEFAULT_MODAL_MASS, spectrum: str = "von-karman",
                         L_u: float = 300.0) -> WindForce:
    """A seeded fluctuating modal (roof-level) wind force F(t) [N] from a standard gust spectrum, scaled so that
    the modal building gives the RMS roof acceleration ``a_rms`` [m/s2] (a narrow-band random sway at T1).

    Gaussian white noise of one-sided PSD 1 (variance 1 / (2 dt) per sample) is filtered at the FFT frequencies
    by sqrt(S_F(f)) (:func:`wind_force_psd`), so that the stationary record has the one-sided PSD S_F; the mean
    wind's static force is not part of it (F has zero mean). The building starts at rest, so its response
    becomes stationary after a few 1 / (zeta w) (about 30 s at T1 = 4 s, zeta = 0.02).

    Parameters
    ----------
    duration, dt : float
        Record length and step [s] (dt <= T1 / 20).
    U : float
        Mean wind speed [m/s]: at the building's height for von Kármán, at 10 m for Davenport.
    seed : int or numpy.random.Generator
        Required: the same seed gives the same record bit for bit.
    a_rms : float
        RMS roof acceleration of the stationary response [m/s2], > 0 (e.g. 0.05 m/s2, 5 milli-g).
    T1, zeta, modal_mass : float
        The modal building: period [s], damping ratio, generalised mass [kg] (``Parameters`` T1, zeta_building,
        modal_mass).
    spectrum : {"von-karman", "davenport"}
    L_u : float
        Von Kármán's integral length scale [m].

    Returns
    -------
    WindForce
        t = i dt [s], F [N]; ``info`` holds the parameters and ``sigma_F`` [N], the force's RMS by its PSD.
    """
    duration = _positive("duration", duration, "s")
    dt = _positive("dt", dt, "s")
    T1 = _positive("T1", T1, "s")
    if dt > T1 / 20:
        raise GroundMotionError(f"dt = {dt!r} must be <= T1 / 20 = {T1 / 20!r} [s] to resolve the building's period")
    if spectrum not in WIND_SPECTRA:
        raise GroundMotionError(f"spectrum = {spectrum!r} must be one of {list(WIND_SPECTRA)}")
    if isinstance(seed, np.random.Generator):
        rng = seed
    elif isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
        rng = np.random.default_rng(int(seed))
    else:
        raise GroundMotionError(f"seed = {seed!r} must be an int or a numpy.random.Generator (no unseeded wind)")
    n = int(round(duration / dt)) + 1
    f = np.fft.rfftfreq(n, dt)
    S = wind_force_psd(f, a_rms, T1, zeta, modal_mass, U, spectrum=spectrum, L_u=L_u, f_max=0.5 / dt)
    w = rng.standard_normal(n) * math.sqrt(1.0 / (2.0 * dt))
    force = np.fft.irfft(np.fft.rfft(w) * np.sqrt(S), n)
    t = np.arange(n) * dt
    sigma_F = math.sqrt(float(np.sum(0.5 * (S[1:] + S[:-1]) * np.diff(f))))
    info = dict(spectrum=spectrum, U=U, L_u=L_u if spectrum == "von-karman" else None, a_rms=a_rms, T1=T1,
                zeta=zeta, modal_mass=modal_mass, sigma_F=sigma_F,
                seed=seed if not isinstance(seed, np.random.Generator) else "Generator")
    title = (f"synthetic {spectrum} wind force U={U:g} m/s a_rms={a_rms:g} m/s2 T1={T1:g} s zeta={zeta:g} "
             f"seed={info['seed']}")
    return WindForce(t=t, F=force, title=title, source=None, info=info)
