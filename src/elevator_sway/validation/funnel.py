"""Tolerance-funnel comparison of one signal with its reference (pyfunnel), and the funnel plot.

A funnel is built around the reference curve: half-width ``tol_y`` in y and
``tol_t`` in time (the L1 rectangles of lbl-srg/funnel, as the Modelica
Buildings library uses them). A test curve passes if no test point leaves
the funnel. ``pyfunnel.compareAndReport`` returns 0 whether or not the curve
left the funnel, so pass/fail is read from the ``errors.csv`` it writes: every
row holds the distance of one test point outside the funnel (0 inside).

Tolerances are given per signal (:class:`Tolerance`): an absolute floor in y
and a part of the reference's range, the larger of the two wins
(``tol_y = max(atol_y, rtol_y * range)``), and an absolute time tolerance.

Converging stand-ins for the plate impacts (MODEL.md §9): the raw peak of a
retainer-plate impact does not converge, its impulse does. :func:`derived_signals`
turns the cumulative impulses ``shoe.J_*`` and ``plate.J_*`` into the mean
force over each output interval, low-passed at :data:`LOWPASS_CUTOFF`
(``shoe.F_lp_*``, ``plate.P_lp_*``); the test's impulses are first sampled on
the reference's time grid, so reference and test go through the same filter.

pyfunnel is imported inside the functions that need it.
"""
from __future__ import annotations

import csv
import math
import shutil
import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

__all__ = ["Tolerance", "FunnelResult", "compare_signal", "derived_signals", "DERIVED", "LOWPASS_CUTOFF",
           "plot_funnel_png", "pyfunnel_version"]

LOWPASS_CUTOFF = 5.0
"""Cutoff of the low-passed impact forces [Hz]: keeps the sway (0.25 Hz) and the v / l_r band (2 Hz at 5 m/s),
lies well below the Nyquist frequency of a 0.02 s reference (25 Hz) and below the first rail mode (26 Hz)."""

SHOES = ("UL", "UR", "LL", "LR")
DERIVED: dict[str, str] = {**{f"shoe.F_lp_{s}": f"shoe.J_{s}" for s in SHOES},
                           **{f"plate.P_lp_{s}": f"plate.J_{s}" for s in SHOES}}
"""Derived signal -> the cumulative impulse column [N.s] it is computed from."""


@dataclass(frozen=True)
class Tolerance:
    """Funnel half-widths of one signal: y absolute floor ``atol_y`` [signal unit], ``rtol_y`` (part of the
    reference's range), time ``atol_t`` [s]."""

    atol_y: float
    rtol_y: float
    atol_t: float

    def __post_init__(self) -> None:
        for name in ("atol_y", "rtol_y", "atol_t"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
                    and value >= 0):
                raise ValueError(f"tolerance {name} = {value!r} must be a finite number >= 0")
        if self.atol_t == 0:
            raise ValueError("tolerance atol_t must be > 0 (the funnel needs a time tolerance)")
        if self.atol_y == 0 and self.rtol_y == 0:
            raise ValueError("give atol_y or rtol_y > 0 (the funnel needs a y tolerance)")

    def half_width(self, y_reference: np.ndarray) -> float:
        """The funnel's half-width in y for this reference: max(atol_y, rtol_y * range) [signal unit]."""
        return max(self.atol_y, self.rtol_y * float(np.ptp(y_reference)) if y_reference.size else 0.0)

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


@dataclass
class FunnelResult:
    """Outcome of one funnel comparison.

    ``passed``: no test point outside the funnel, no non-finite test value,
    and the test covers the reference's time span. ``max_error``: the largest
    distance of a test point outside the funnel [signal unit] (0 when inside);
    ``max_error_rel``: the same over the reference's range; ``max_difference``:
    the largest |test - reference| at the test's times (interpolated reference),
    ``max_difference_rel`` over the range (the magnitude for a constant reference); ``t_max_error`` [s]: where the
    largest excursion (or, if none, difference) is. ``funnel_dir``: pyfunnel's
    output folder when kept (failures), else None.
    """

    passed: bool
    max_error: float
    max_error_rel: float
    max_difference: float
    max_difference_rel: float
    t_max_error: float
    points_outside: int
    tol_y: float
    reason: str = ""
    funnel_dir: Path | None = None


def pyfunnel_version() -> str:
    """Installed pyfunnel version ('' if pyfunnel is missing)."""
    try:
        import pyfunnel
    except ImportError:
        return ""
    return str(getattr(pyfunnel, "__version__", "unknown"))


def _read_xy(path: Path) -> tuple[np.ndarray, np.ndarray]:
    with path.open(newline="") as fh:
        header = next(csv.reader(fh), [])
        if [c.strip() for c in header[:2]] != ["x", "y"]:
            raise ValueError(f"{path}: expected a header 'x,y' from pyfunnel, found {header}")
        data = np.loadtxt(fh, delimiter=",", usecols=(0, 1), ndmin=2)
    return data[:, 0], data[:, 1]


def compare_signal(t_reference, y_reference, t_test, y_test, tolerance: Tolerance, keep_dir: Path | None = None,
                   keep: str = "failed", resample: bool = True) -> FunnelResult:
    """Compare one test curve with its reference by a tolerance funnel (pyfunnel); pass/fail from errors.csv.

    Parameters
    ----------
    t_reference, y_reference : array_like
        Reference samples, time [s] increasing.
    t_test, y_test : array_like
        Test samples, time [s] increasing (any grid).
    tolerance : Tolerance
        Funnel half-widths.
    keep_dir : Path, optional
        Where pyfunnel's output (reference, test, bounds, errors CSVs) is kept.
    keep : {"failed", "always", "never"}
        When to keep it in ``keep_dir`` (default: for a failing signal only).
    resample : bool
        Compare the test sampled on the reference's times (linear interpolation;
        default), not on its own grid.
    """
    import pyfunnel

    t_ref = np.asarray(t_reference, dtype=float)
    y_ref = np.asarray(y_reference, dtype=float)
    t_tst = np.asarray(t_test, dtype=float)
    y_tst = np.asarray(y_test, dtype=float)
    tol_y = tolerance.half_width(y_ref)
    span = float(np.ptp(y_ref)) if y_ref.size else 0.0
    # (a constant signal: its magnitude, so that "/ range" stays a relative difference)
    scale = span if span > 0 else max(float(np.max(np.abs(y_ref))) if y_ref.size else 0.0, tol_y, 1e-300)
    if t_ref.size < 2 or t_ref.shape != y_ref.shape or t_tst.shape != y_tst.shape or t_tst.size < 2:
        return FunnelResult(False, math.inf, math.inf, math.inf, math.inf, math.nan, 0, tol_y,
                            "reference or test has fewer than 2 samples or mismatched lengths")
    if not np.all(np.isfinite(y_ref)):
        return FunnelResult(False, math.inf, math.inf, math.inf, math.inf, math.nan, 0, tol_y,
                            "reference holds non-finite values")
    bad = np.flatnonzero(~np.isfinite(y_tst) | ~np.isfinite(t_tst))
    if bad.size:
        return FunnelResult(False, math.inf, math.inf, math.inf, math.inf, float(t_tst[bad[0]]), int(bad.size), tol_y,
                            f"test holds {bad.size} non-finite value(s), the first at t = {t_tst[bad[0]]:g} s")
    if t_tst[0] > t_ref[0] + tolerance.atol_t or t_tst[-1] < t_ref[-1] - tolerance.atol_t:
        return FunnelResult(False, math.inf, math.inf, math.inf, math.inf, float(t_tst[-1]), 0, tol_y,
                            f"test covers [{t_tst[0]:g}, {t_tst[-1]:g}] s, the reference [{t_ref[0]:g}, {t_ref[-1]:g}] s")
    if resample and not (t_tst.shape == t_ref.shape and np.array_equal(t_tst, t_ref)):
        # the test on the reference's grid: no interpolation error of the coarser reference enters the comparison
        # (exact where the test has those times, as an FMU's 0.01 s grid has a 0.02 s reference's)
        y_tst = np.interp(np.clip(t_ref, t_tst[0], t_tst[-1]), t_tst, y_tst)
        t_tst = t_ref
    inside = (t_tst >= t_ref[0]) & (t_tst <= t_ref[-1])
    difference = np.abs(y_tst[inside] - np.interp(t_tst[inside], t_ref, y_ref))
    work = Path(tempfile.mkdtemp(prefix="funnel-"))
    try:
        # the C library writes through fopen: hand it plain Python floats on the test's own grid
        pyfunnel.compareAndReport(t_ref.tolist(), y_ref.tolist(), t_tst.tolist(), y_tst.tolist(), str(work),
                                  atolx=tolerance.atol_t, atoly=tol_y)
        errors_csv = work / "errors.csv"
        if not errors_csv.is_file():
            raise RuntimeError(f"pyfunnel wrote no errors.csv in {work}")
        t_err, err = _read_xy(errors_csv)
        err = np.where(np.isfinite(err), err, math.inf)
        outside = int(np.count_nonzero(err > 0))
        k = int(np.argmax(err)) if outside else int(np.argmax(difference)) if difference.size else 0
        t_at = float(t_err[k]) if outside else float(t_tst[inside][k]) if difference.size else math.nan
        max_err = float(err.max()) if err.size else 0.0
        max_diff = float(difference.max()) if difference.size else 0.0
        result = FunnelResult(outside == 0, max_err, max_err / scale, max_diff, max_diff / scale, t_at, outside, tol_y,
                              "" if outside == 0 else f"{outside} test point(s) outside the funnel")
        if keep_dir is not None and (keep == "always" or (keep == "failed" and not result.passed)):
            keep_dir = Path(keep_dir)
            if keep_dir.exists():
                shutil.rmtree(keep_dir)
            keep_dir.parent.mkdir(parents=True, exist_ok=True)
            shutil.copytree(work, keep_dir)
            result.funnel_dir = keep_dir
        return result
    finally:
        shutil.rmtree(work, ignore_errors=True)


def _lowpassed_mean_force(t: np.ndarray, impulse: np.ndarray, cutoff: float) -> tuple[np.ndarray, np.ndarray]:
    """Interval-mean force dJ/dt at the interval mid-times, zero-phase 4th-order Butterworth low-passed."""
    from ..filters import lowpass_zero_phase

    mid = 0.5 * (t[1:] + t[:-1])
    force = np.diff(impulse) / np.diff(t)
    fs = 1.0 / float(np.median(np.diff(t)))
    if cutoff >= 0.5 * fs or force.size <= 27:  # too coarse or too short to filter: the interval means as they are
        return mid, force
    return mid, lowpass_zero_phase(force, cutoff, fs, order=4)


def derived_signals(t_reference: np.ndarray, columns: dict[str, np.ndarray], t_source: np.ndarray | None = None,
                    cutoff: float = LOWPASS_CUTOFF) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The low-passed impact forces ``shoe.F_lp_*`` and ``plate.P_lp_*`` [N] on the reference's time grid.

    ``columns`` maps names to samples at ``t_source`` (default ``t_reference``);
    the cumulative impulses are interpolated onto ``t_reference`` first (exact
    where the source has those times, as an FMU's 0.01 s grid has a 0.02 s
    reference's). Returns name -> (interval mid-times [s], force [N]) for
    every derived signal whose impulse column is present.
    """
    t_ref = np.asarray(t_reference, dtype=float)
    t_src = t_ref if t_source is None else np.asarray(t_source, dtype=float)
    out = {}
    for name, source in DERIVED.items():
        if source not in columns:
            continue
        impulse = np.asarray(columns[source], dtype=float)
        if t_src is not t_ref:
            impulse = np.interp(t_ref, t_src, impulse)
        out[name] = _lowpassed_mean_force(t_ref, impulse, cutoff)
    return out


def plot_funnel_png(funnel_dir: Path, path: Path, title: str, unit: str = "") -> Path:
    """Plot the reference, the funnel and the test curve from pyfunnel's output folder, errors below; PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    funnel_dir = Path(funnel_dir)
    t_ref, y_ref = _read_xy(funnel_dir / "reference.csv")
    t_lo, y_lo = _read_xy(funnel_dir / "lowerBound.csv")
    t_hi, y_hi = _read_xy(funnel_dir / "upperBound.csv")
    t_tst, y_tst = _read_xy(funnel_dir / "test.csv")
    t_err, err = _read_xy(funnel_dir / "errors.csv")
    outside = np.flatnonzero(err > 0)
    k = outside[np.argmax(err[outside])] if outside.size else int(np.argmax(err)) if err.size else 0
    t_worst = float(t_err[k]) if err.size else float(t_ref[0])
    fig = plt.figure(figsize=(12, 6))
    grid = fig.add_gridspec(2, 3, height_ratios=[3, 1])
    ax, ax_zoom = fig.add_subplot(grid[0, :2]), fig.add_subplot(grid[0, 2])
    ax_err = fig.add_subplot(grid[1, :2], sharex=ax)
    # the whole run, and a window around the largest excursion where the funnel's width can be seen
    step = float(np.median(np.diff(t_ref)))
    half = max(10 * step, 0.0025 * float(t_ref[-1] - t_ref[0]))
    for axis, (a, b) in ((ax, (t_ref[0], t_ref[-1])), (ax_zoom, (t_worst - half, t_worst + half))):
        sel_lo, sel_ref, sel_tst = ((x >= a - step) & (x <= b + step) for x in (t_lo, t_ref, t_tst))
        axis.fill_between(t_lo[sel_lo], y_lo[sel_lo], np.interp(t_lo[sel_lo], t_hi, y_hi), color="tab:blue", alpha=0.25,
                          lw=0, label="funnel")
        axis.plot(t_ref[sel_ref], y_ref[sel_ref], color="tab:blue", lw=0.8, label="reference")
        axis.plot(t_tst[sel_tst], y_tst[sel_tst], color="tab:red", lw=0.8, label="test")
        axis.grid(alpha=0.3)
    if outside.size:
        for axis in (ax, ax_zoom):
            axis.plot([t_worst], [np.interp(t_worst, t_tst, y_tst)], "o", mfc="none", color="black", ms=8,
                      label=f"largest excursion, t = {t_worst:.4g} s")
    ax_zoom.set_xlim(t_worst - half, t_worst + half)
    ax_zoom.set_title(f"around t = {t_worst:.4g} s", fontsize=9)
    ax.set_ylabel(f"[{unit}]" if unit else "")
    ax.set_title(title, fontsize=10)
    ax.legend(loc="upper right", fontsize=8)
    ax_err.plot(t_err, err, color="black", lw=0.8)
    ax_err.set_ylabel(f"outside [{unit}]" if unit else "outside")
    ax_err.set_xlabel("time [s]")
    ax_err.grid(alpha=0.3)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
