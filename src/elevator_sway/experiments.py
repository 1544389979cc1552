"""Scenarios (what moves the system) and the named experiments of the paper.

A :class:`Scenario` bundles a roof-sway signal, a drive (rope length over
time), an optional actuator, and a duration. The named experiments:

- ``stationary-bottom``, ``stationary-middle``, ``stationary-top``: car parked
  at landing 1, 28, 55 under the paper's sway (A_roof, T1) for 120 s;
- ``up-5``, ``down-5``: Table 2 case 5 between landings 1 and 51 with
  ``t_rest`` = 5 s at rest before and after;
- ``table2-<case>-<up|down>``: any Table 2 case, same layout.

Scenario settings (``landing``, ``v_max``, ``a_max``, ``t_total``,
``l_total``, ``direction``, ``t_rest``, ``duration``) can be overridden by
name, like parameters.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from .building import SineSway, TabulatedSway
from .operation import OPERATION_DEFAULTS
from .parameters import ParameterError, Parameters
from .profile import TABLE2, Profile

__all__ = ["Sway", "Drive", "Actuator", "Scenario", "ParkedDrive", "TabulatedDrive", "EXPERIMENTS", "experiment",
           "experiment_names", "is_quake", "is_operated", "quake_ground_motion", "QUAKE_OPERATION", "QUAKE_RECORD",
           "ExperimentSettings", "SETTING_NAMES", "SETTING_INFO", "setting_table",
           "tabulated_sway_from_csv"]


@runtime_checkable
class Sway(Protocol):
    """What a :class:`Scenario` needs of its roof sway: the roof's motion at any times.

    :class:`~elevator_sway.building.SineSway`, :class:`~elevator_sway.building.TabulatedSway` and
    :class:`~elevator_sway.building.ModalSway` provide it; so can any object with this method.
    """

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Roof motion at the given times.

        Parameters
        ----------
        t : array of float
            Times [s], increasing.

        Returns
        -------
        y : array of float
            Roof displacement [m], of the shape of ``t``.
        v : array of float
            Roof velocity [m/s], its time derivative.
        """


@runtime_checkable
class Drive(Protocol):
    """What a :class:`Scenario` needs of its drive: the rope length over time and where it starts and ends.

    :class:`ParkedDrive`, :class:`~elevator_sway.profile.Profile` and :class:`TabulatedDrive` provide it. A
    drive whose rope length leaves [l_start, l_end] between its ends (a recorded trip) should also have an
    ``l_range`` property (shortest, longest rope length [m]): the solver chooses its stable step from it.
    """

    l_start: float
    """Rope length at t = 0 [m]."""
    l_end: float
    """Rope length at the end of the drive [m]."""

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The drive at the given times.

        Parameters
        ----------
        t : array of float
            Times [s], increasing.

        Returns
        -------
        l : array of float
            Rope length [m] (it shortens as the car goes up).
        v : array of float
            dl/dt [m/s], positive when the car goes down.
        a : array of float
            d2l/dt2 [m/s2].
        jerk : array of float
            d3l/dt3 [m/s3] (not used by the solver).
        """


Actuator = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]
"""An active guide: times [s] -> (force on the car [N], moment on the car [N.m]), arrays of the shape of t."""


class ParkedDrive:
    """A car standing still.

    Parameters
    ----------
    l : float
        Rope length [m] at which the car stands.
    """

    def __init__(self, l: float) -> None:
        self.l_start = self.l_end = float(l)

    def evaluate(self, t):
        """The drive at the given times.

        Parameters
        ----------
        t : float or array of float
            Times [s].

        Returns
        -------
        l : array of float
            Rope length [m], constant.
        v, a, jerk : array of float
            Zeros [m/s], [m/s2], [m/s3].
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        z = np.zeros_like(t)
        return np.full_like(t, self.l_start), z, z, z

    def __repr__(self) -> str:
        return f"ParkedDrive(l={self.l_start})"


class TabulatedDrive:
    """Rope length from samples (t [s], l [m]); v and a from a shape-preserving cubic (PCHIP) through them.

    PCHIP never leaves the range of neighbouring samples, so a drive record that
    stays inside the hoistway stays inside it between samples too (a C2 spline
    overshoots near the start and stop of a run). The acceleration is
    piecewise continuous; the jerk reported is its derivative.

    Parameters
    ----------
    t : array of float
        Strictly increasing sample times [s].
    l : array of float
        Rope length at those times [m].
    """

    def __init__(self, t, l) -> None:
        from scipy.interpolate import PchipInterpolator

        t = np.asarray(t, dtype=float)
        l = np.asarray(l, dtype=float)
        if t.ndim != 1 or t.shape != l.shape or t.size < 2:
            raise ValueError("drive time series: t and l must be 1-D arrays of equal length >= 2")
        for name, arr in (("t", t), ("drive.l", l)):
            bad = np.flatnonzero(~np.isfinite(arr))
            if bad.size:
                raise ValueError(f"drive time series: {name}[{bad[0]}] = {arr[bad[0]]} is not finite")
        if np.any(np.diff(t) <= 0):
            raise ValueError("drive time series: t must increase strictly")
        self._spline = PchipInterpolator(t, l)
        self.t0, self.t1 = t[0], t[-1]
        self.l_start, self.l_end = float(l[0]), float(l[-1])
        self._l = l

    def evaluate(self, t):
        """The drive at the given times; held (at rest) outside the samples.

        Parameters
        ----------
        t : float or array of float
            Times [s].

        Returns
        -------
        l : array of float
            Rope length [m].
        v : array of float
            dl/dt [m/s].
        a : array of float
            d2l/dt2 [m/s2].
        jerk : array of float
            d3l/dt3 [m/s3].
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        tc = np.clip(t, self.t0, self.t1)
        inside = (t >= self.t0) & (t <= self.t1)
        return (self._spline(tc), np.where(inside, self._spline(tc, 1), 0.0), np.where(inside, self._spline(tc, 2), 0.0),
                np.where(inside, self._spline(tc, 3), 0.0))

    @property
    def l_range(self) -> tuple[float, float]:
        """Shortest and longest rope length of the record [m]."""
        return float(self._l.min()), float(self._l.max())


@dataclass
class Scenario:
    """What drives the model: roof sway, car motion, actuator, and how long.

    Parameters
    ----------
    sway : Sway
        Roof motion: ``evaluate(t) -> (Y [m], dY/dt [m/s])``, e.g. :class:`~elevator_sway.building.SineSway` or
        :class:`~elevator_sway.building.TabulatedSway` (see :class:`Sway`).
    drive : Drive
        Rope length over time: ``evaluate(t) -> (l [m], v [m/s], a [m/s2], jerk [m/s3])`` and ``l_start``,
        ``l_end`` [m], e.g. :class:`ParkedDrive`, :class:`~elevator_sway.profile.Profile`,
        :class:`TabulatedDrive` (see :class:`Drive`).
    duration : float
        Simulated time [s].
    actuator : Actuator, optional
        Active guide force and moment on the car, t [s] -> (F [N], M [N.m]) arrays (default none).
    name : str
        Label used for output files.
    description : str
        One line on what the scenario is (printed by the CLI, in plot titles).
    feedback : (gain, reference), optional
        Linear state feedback of the active guides, added to the actuator:
        [F; M] = -gain @ [X - reference; V] in SI units (see :func:`elevator_sway.system.with_feedback`).

    A sway or drive that lacks what :class:`Sway` or :class:`Drive` names is refused with a TypeError.
    """

    sway: Sway
    drive: Drive
    duration: float
    actuator: Actuator | None = None
    name: str = "custom"
    description: str = ""
    feedback: tuple[np.ndarray, np.ndarray] | None = None

    def __post_init__(self) -> None:
        for what, value, protocol in (("sway", self.sway, Sway), ("drive", self.drive, Drive)):
            if not isinstance(value, protocol):
                needs = ("evaluate(t) -> (y [m], v [m/s])" if protocol is Sway else
                         "evaluate(t) -> (l [m], v [m/s], a [m/s2], jerk [m/s3]) and l_start, l_end [m]")
                raise TypeError(f"Scenario {what}: {type(value).__name__} lacks what a {what} needs: {needs} "
                                f"(see elevator_sway.experiments.{protocol.__name__})")

    def inputs(self, t: np.ndarray) -> np.ndarray:
        """The model's inputs at the given times.

        Parameters
        ----------
        t : float or array of float
            Times [s].

        Returns
        -------
        array of float
            (len(t), 7) in the order and SI units of :data:`elevator_sway.system.INPUTS`.
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        out = np.zeros((t.size, 7))
        out[:, 0], out[:, 1] = self.sway.evaluate(t)
        l, v, a, _ = self.drive.evaluate(t)
        out[:, 2], out[:, 3], out[:, 4] = l, v, a
        if self.actuator is not None:
            F, M = self.actuator(t)
            out[:, 5], out[:, 6] = F, M
        return out

    @property
    def l_range(self) -> tuple[float, float]:
        """Range of rope lengths the run visits [m]."""
        if hasattr(self.drive, "l_range"):
            return self.drive.l_range
        return min(self.drive.l_start, self.drive.l_end), max(self.drive.l_start, self.drive.l_end)


@dataclass(frozen=True)
class ExperimentSettings:
    """Scenario settings of the named experiments (SI units)."""

    landing: int = 1              # parked car: landing number (1 = bottom)
    duration: float = math.nan    # simulated time [s]; NaN = the experiment's own
    v_max: float = 5.0            # [m/s]
    a_max: float = 1.0            # [m/s2]
    t_total: float = 36.0         # run time [s]
    l_total: float = 150.0        # travel [m]
    direction: str = "up"         # "up" or "down"
    t_rest: float = 5.0           # at rest before and after the run [s]
    seed: int = 17                # quake experiments: seed of the synthetic ground motion
    pga: float = 0.2              # quake experiments: its peak ground acceleration [m/s2]
    ground_csv: str = ""          # quake experiments: a ground record (.AT2 or CSV in m/s2) instead


SETTING_NAMES = [f.name for f in fields(ExperimentSettings)]

SETTING_INFO: dict[str, tuple[str, str, str]] = {
    "landing": ("1", "[1, n_landings]", "parked car: the landing it stands at (1 = bottom)"),
    "duration": ("s", "(0, inf)", "simulated time; default: 120 s parked, t_total + 2 t_rest for a run"),
    "v_max": ("m/s", "(0, critical speed)", "run: top speed"),
    "a_max": ("m/s2", "(0, 1.5]", "run: acceleration of stages 2 and 6"),
    "t_total": ("s", "(0, inf), a seven-stage profile", "run: travel time"),
    "l_total": ("m", "(0, hoistway]", "run: travel from the bottom landing's rope length"),
    "direction": ("", "up or down", "run: direction of travel"),
    "t_rest": ("s", "[0, inf)", "run: parked before and after the travel"),
    "seed": ("1", "integer >= 0", "quake: seed of the synthetic long-period ground motion (KT-CP, T_g = T1)"),
    "pga": ("m/s2", "(0, 20]", "quake: peak ground acceleration of the synthetic motion"),
    "ground_csv": ("", "a file", "quake: ground acceleration record (.AT2, or CSV in m/s2) instead of the "
                   "synthetic motion"),
}
"""Per scenario setting: (unit, allowed range, description); the defaults are each experiment's own."""


def setting_table() -> list[dict[str, Any]]:
    """Rows (name, default, unit, range, description) for every scenario setting; ``default`` is the value of
    the generic settings, which every named experiment overrides with its own (Table 2 case, landing)."""
    defaults = ExperimentSettings()
    rows = []
    for name in SETTING_NAMES:
        unit, allowed, description = SETTING_INFO[name]
        value = getattr(defaults, name)
        default = "per experiment" if name in ("landing", "duration") else value
        rows.append({"name": name, "default": default, "unit": unit, "range": allowed, "description": description})
    return rows


def _parked(params: Parameters, s: ExperimentSettings, name: str) -> Scenario:
    if not (isinstance(s.landing, int) and 1 <= s.landing <= params.n_landings):
        raise ParameterError(f"landing = {s.landing!r} must be an integer in [1, {params.n_landings}]")
    duration = 120.0 if math.isnan(s.duration) else s.duration
    l = params.rope_length_at_landing(s.landing)
    return Scenario(SineSway(params.A_roof, params.T1), ParkedDrive(l), duration, name=name,
                    description=f"car parked at landing {s.landing} (rope {l:.1f} m), sine sway "
                                f"A_roof = {params.A_roof} m, T1 = {params.T1} s")


def _run(params: Parameters, s: ExperimentSettings, name: str) -> Scenario:
    if s.direction not in ("up", "down"):
        raise ParameterError(f"direction = {s.direction!r} must be 'up' or 'down'")
    if not (math.isfinite(s.t_rest) and s.t_rest >= 0):
        raise ParameterError(f"t_rest = {s.t_rest!r} must be >= 0 s")
    l_bottom = params.rope_length_at_landing(1)
    l_start = l_bottom if s.direction == "up" else l_bottom - s.l_total
    if l_bottom - s.l_total < params.rope_length_min - 1e-9:
        raise ParameterError(f"l_total = {s.l_total} m exceeds the hoistway (at most "
                             f"{l_bottom - params.rope_length_min:.1f} m from the bottom landing)")
    profile = Profile(l_start, s.l_total, s.t_total, s.v_max, s.a_max, s.direction, t_start=s.t_rest)
    duration = s.t_total + 2 * s.t_rest if math.isnan(s.duration) else s.duration
    return Scenario(SineSway(params.A_roof, params.T1), profile, duration, name=name,
                    description=f"{s.direction} run, v_max = {s.v_max} m/s, a_max = {s.a_max} m/s2, "
                                f"t_total = {s.t_total} s over {s.l_total} m, {s.t_rest} s rest before and after")


_PARKED_SETTINGS = ("landing", "duration")
_RUN_SETTINGS = ("v_max", "a_max", "t_total", "l_total", "direction", "t_rest", "duration")
_QUAKE_SETTINGS = _RUN_SETTINGS + ("seed", "pga", "ground_csv")

QUAKE_RECORD = 180.0
"""Length of the quake experiments' synthetic ground motion [s] (fixed: a shorter run sees its beginning)."""
QUAKE_OPERATION = dict(OPERATION_DEFAULTS)
"""The sway-control operation of the operated quake experiments: the operation's defaults
(:data:`elevator_sway.operation.OPERATION_DEFAULTS`: roof displacement over 0.1 m for 2 s trips it, below 0.05 m
for 30 s resets it; the peak-hold window is T1)."""
QUAKE_STEP = 0.01
"""Communication step [s] at which the operated experiments step the operation and the drive (as the FMUs)."""


def quake_ground_motion(params: Parameters, s: ExperimentSettings):
    """The quake experiments' ground motion: the record ``s.ground_csv`` (read by suffix, baseline-corrected), or
    the seeded synthetic long-period motion: KT-CP filtered noise with the site period T_g = params.T1 (the
    building's resonance, the worst case), zeta_g = 0.4, Saragoni-Hart envelope over QUAKE_RECORD, peak
    ``s.pga`` [m/s2], 0.01 s step. Returns a :class:`~elevator_sway.ground_motion.GroundMotion`."""
    from .ground_motion import read_ground_motion, synthetic_ground_motion

    if s.ground_csv:
        return read_ground_motion(s.ground_csv, baseline_correct=True)
    if not (math.isfinite(s.pga) and 0 < s.pga <= 20):
        raise ParameterError(f"pga = {s.pga!r} must lie in (0, 20] m/s2")
    return synthetic_ground_motion(QUAKE_RECORD, 0.01, T_g=params.T1, seed=s.seed, pga=s.pga)


def _quake(params: Parameters, s: ExperimentSettings, name: str, operated: bool) -> Scenario:
    from .building import ModalSway

    scenario = _run(params, s, name)
    drive = scenario.drive
    if math.isnan(s.duration):
        scenario.duration = QUAKE_RECORD
    rec = quake_ground_motion(params, s)
    scenario.sway = ModalSway.from_parameters(params, rec)
    what = f"ground motion {Path(s.ground_csv).name}" if s.ground_csv else f"synthetic ground motion seed {s.seed}"
    scenario.description = (f"{scenario.description}; modal building T1 = {params.T1:g} s under {what}, PGA "
                            f"{rec.pga:.3g} m/s2")
    if operated:
        from .fmu.components import DriveComponent
        from .operation import DEFAULT_PARK_SCORE, OperatedDrive, SwayOperation, safe_landings

        operation = SwayOperation(params, safe_landings(params, max_score=DEFAULT_PARK_SCORE), **QUAKE_OPERATION)
        component = DriveComponent(drive.l_start, drive.l_total, drive.t_total, drive.v_max, drive.a_max,
                                   drive.direction, drive.t_start)
        scenario.drive = OperatedDrive(component, operation, scenario.sway, scenario.duration, QUAKE_STEP)
        scenario.description += (f"; sway-control operation (trip at {QUAKE_OPERATION['trip_level']:g} m roof "
                                 f"sway for {QUAKE_OPERATION['hold_time']:g} s, safe landings "
                                 f"{operation.safe[0]}-{operation.safe[-1]})")
    return scenario


def _quake_plain(params: Parameters, s: ExperimentSettings, name: str) -> Scenario:
    return _quake(params, s, name, False)


def _quake_operated(params: Parameters, s: ExperimentSettings, name: str) -> Scenario:
    return _quake(params, s, name, True)


_QUAKE_BUILDS = (_quake_plain, _quake_operated)


@dataclass(frozen=True)
class _Experiment:
    build: Callable[[Parameters, ExperimentSettings, str], Scenario]
    settings: ExperimentSettings = field(default_factory=ExperimentSettings)
    summary: str = ""

    @property
    def uses(self) -> tuple[str, ...]:
        """Scenario settings this experiment reads."""
        if self.build in _QUAKE_BUILDS:
            return _QUAKE_SETTINGS
        return _PARKED_SETTINGS if self.build is _parked else _RUN_SETTINGS

    @property
    def has_fmu_equivalent(self) -> bool:
        """Whether the three FMUs of the default SSP can run it (the sine and a run; the quake experiments need
        BuildingSway's ground record, and the operated one the fourth FMU, SwayOperation)."""
        return self.build in (_parked, _run)


def _table2(case: int, direction: str) -> _Experiment:
    v, a, t = TABLE2[case]
    return _Experiment(_run, ExperimentSettings(v_max=v, a_max=a, t_total=t, direction=direction),
                       f"Table 2 case {case} {direction}: v_max {v} m/s, a_max {a} m/s2, t_total {t} s")


EXPERIMENTS: dict[str, _Experiment] = {
    "stationary-bottom": _Experiment(_parked, ExperimentSettings(landing=1), "car parked at landing 1, 120 s"),
    "stationary-middle": _Experiment(_parked, ExperimentSettings(landing=28), "car parked at landing 28, 120 s"),
    "stationary-top": _Experiment(_parked, ExperimentSettings(landing=55), "car parked at landing 55, 120 s"),
    "up-5": _table2(5, "up"),
    "down-5": _table2(5, "down"),
}
for _case in TABLE2:
    for _d in ("up", "down"):
        EXPERIMENTS[f"table2-{_case}-{_d}"] = _table2(_case, _d)
_QUAKE_RUN = ExperimentSettings(v_max=5.0, a_max=1.0, t_total=36.0, direction="down")
EXPERIMENTS["quake-down-5"] = _Experiment(
    _quake_plain, _QUAKE_RUN, "long-period ground motion (T_g = T1), Table 2 case 5 down run, no operation, 180 s")
EXPERIMENTS["quake-down-5-operated"] = _Experiment(
    _quake_operated, _QUAKE_RUN, "the same with the sway-control operation parking the car at a safe landing")


def is_quake(name: str) -> bool:
    """Whether the named experiment is a quake experiment (the modal building under a ground record)."""
    return name in EXPERIMENTS and EXPERIMENTS[name].build in _QUAKE_BUILDS


def is_operated(name: str) -> bool:
    """Whether the named experiment has the sway-control operation (its run is then ``name`` less
    ``-operated``)."""
    return name in EXPERIMENTS and EXPERIMENTS[name].build is _quake_operated


def experiment_names() -> list[str]:
    """The named experiments.

    Returns
    -------
    list of str
        Their names, as :func:`experiment` and ``elevator-sway run`` take them.
    """
    return list(EXPERIMENTS)


def experiment(name: str, params: Parameters | None = None, **settings: Any) -> Scenario:
    """A named experiment of the paper as a :class:`Scenario`.

    Parameters
    ----------
    name : str
        One of :func:`experiment_names`; an unknown name raises KeyError.
    params : Parameters, optional
        Model parameters (default Table 1); the sway uses their A_roof and T1.
    **settings
        Scenario settings by name (``landing``, ``duration`` [s], ``v_max`` [m/s], ``a_max`` [m/s2],
        ``t_total`` [s], ``l_total`` [m], ``direction``, ``t_rest`` [s]; see :func:`setting_table`); one
        that the experiment does not use raises ParameterError.

    Returns
    -------
    Scenario
        The sway, drive and duration of the experiment.
    """
    if name not in EXPERIMENTS:
        raise KeyError(f"unknown experiment {name!r}; known: {', '.join(EXPERIMENTS)}")
    params = params or Parameters()
    exp = EXPERIMENTS[name]
    unknown = [k for k in settings if k not in SETTING_NAMES]
    if unknown:
        raise ParameterError(f"unknown scenario setting(s) {unknown}; known: {', '.join(SETTING_NAMES)}")
    unused = [k for k in settings if k not in exp.uses]
    if unused:
        raise ParameterError(f"scenario setting(s) {unused} do not apply to {name!r}, which takes "
                             f"{', '.join(exp.uses)}")
    conv = {}
    for k, v in settings.items():
        if k in ("direction", "ground_csv"):
            conv[k] = str(v)
        elif k == "seed":
            try:
                number = float(v)
            except (TypeError, ValueError):
                raise ParameterError(f"seed = {v!r} must be an integer >= 0") from None
            if not (number.is_integer() and number >= 0):
                raise ParameterError(f"seed = {v!r} must be an integer >= 0")
            conv[k] = int(number)
        elif k == "landing":
            try:
                number = float(v)
            except (TypeError, ValueError):
                raise ParameterError(f"landing = {v!r} must be an integer in [1, {params.n_landings}]") from None
            if not number.is_integer():
                raise ParameterError(f"landing = {v!r} must be an integer in [1, {params.n_landings}]")
            conv[k] = int(number)
        else:
            try:
                conv[k] = float(v)
            except (TypeError, ValueError):
                raise ParameterError(f"{k} = {v!r} must be a number") from None
            if not math.isfinite(conv[k]) and not (k == "duration" and math.isnan(conv[k])):
                raise ParameterError(f"{k} = {v!r} must be finite")
    if "duration" in conv and not (conv["duration"] > 0):
        raise ParameterError(f"duration = {conv['duration']} must be > 0 s")
    return exp.build(params, replace(exp.settings, **conv), name)


def tabulated_sway_from_csv(path: str) -> TabulatedSway:
    """Read a roof-sway CSV with columns ``time`` [s] and ``y_roof`` [m] (optional ``v_roof`` [m/s]).

    Plain text parsing, nothing evaluated. A malformed file is refused with the
    line and the field named: a missing or non-numeric value, a non-finite
    one, or times that do not increase.
    """
    import csv

    with open(path, newline="") as fh:
        reader = csv.DictReader(fh)
        header = [h.strip() for h in (reader.fieldnames or [])]
        if "time" not in header or "y_roof" not in header:
            raise ValueError(f"{path}:1: needs columns 'time' and 'y_roof' (found {header})")
        keys = ["time", "y_roof"] + (["v_roof"] if "v_roof" in header else [])
        cols: dict[str, list[float]] = {k: [] for k in keys}
        for lineno, row in enumerate(reader, start=2):
            row = {(k or "").strip(): v for k, v in row.items()}
            for key in keys:
                text = row.get(key)
                if text is None or text.strip() == "":
                    raise ValueError(f"{path}:{lineno}: field {key!r} is missing")
                try:
                    value = float(text)
                except ValueError:
                    raise ValueError(f"{path}:{lineno}: field {key!r} = {text!r} is not a number") from None
                if not math.isfinite(value):
                    raise ValueError(f"{path}:{lineno}: field {key!r} = {text!r} is not finite")
                if key == "time" and cols["time"] and value <= cols["time"][-1]:
                    raise ValueError(f"{path}:{lineno}: field 'time' = {text!r} does not increase")
                cols[key].append(value)
    if len(cols["time"]) < 2:
        raise ValueError(f"{path}: needs at least two rows of samples")
    return TabulatedSway(cols["time"], cols["y_roof"], cols.get("v_roof"))
