"""The sway-control operation (issue 17): after a large building sway the car is parked at a safe landing.

A building sensor watches the roof displacement or acceleration. Its level is the peak |signal| over the last
``window`` seconds (a peak-hold detector: a sway of amplitude A reads A at every instant, not only at its
peaks; the window defaults to the building's period). The operation

1. **trips** when the level has stayed above ``trip_level`` for ``hold_time``;
2. then commands the drive to the **nearest safe landing ahead** (:meth:`SwayOperation.target`; the landings the
   resonance map rates safe for the building's period, :func:`safe_landings`): a moving car cannot reverse, so
   the nearest safe landing at or beyond the point where it can come to rest (the drive's ``l_brake``) in its
   direction of travel, where the drive stops it in flight; with none ahead, or the car at rest, the nearest
   safe landing to where it will next be at rest (``l_stop``). It holds that command while it waits;
3. **resets** (normal service resumes, the command is withdrawn) once the level has stayed below
   ``reset_level`` for ``reset_time``.

:class:`SwayOperation` is the component: the library steps it and so does the fourth FMU, ``SwayOperation``
(fmu_src/SwayOperation.py). Its command is a rope length [m] (the target landing's), 0 for none; the drive
(:class:`elevator_sway.fmu.components.DriveComponent`) takes it as its input ``command.l``.
:class:`OperatedDrive` steps the operation and the drive together over a run at the co-simulation's
communication step, as a master connects the FMUs, and is then a drive like any other for ``simulate``.
"""
from __future__ import annotations

import math
from collections import deque

import numpy as np

from .parameters import ParameterError, Parameters

__all__ = ["SwayOperation", "safe_landings", "OperatedDrive", "SENSORS", "SENSOR_CODES", "OPERATION_DEFAULTS",
           "NORMAL", "TRIPPED", "DEFAULT_MAX_SCORE", "DEFAULT_PARK_SCORE"]

SENSORS = ("displacement", "acceleration")
SENSOR_CODES = {name: code for code, name in enumerate(SENSORS, start=1)}
"""The SwayOperation FMU's integer ``sensor`` parameter for each of :data:`SENSORS`: 1 displacement, 2 acceleration."""
OPERATION_DEFAULTS = {"sensor": "displacement", "trip_level": 0.1, "hold_time": 2.0, "reset_level": 0.05,
                      "reset_time": 30.0}
"""The operation's default settings (:class:`SwayOperation`; levels in m for the displacement sensor, times in s):
roof displacement over 0.1 m for 2 s trips it, below 0.05 m for 30 s resets it."""
NORMAL, TRIPPED = 0, 1
DEFAULT_MAX_SCORE = 0.5
"""A landing is rated safe when both its rope-midpoint and car-acceleration responses to the building's sway are
at most this fraction of their largest values along the hoistway (:func:`elevator_sway.resonance.safe_parking`)."""
DEFAULT_PARK_SCORE = 0.3
"""The operation parks the car only at landings scoring at most this (``safe_landings(params, T1, max_score=
DEFAULT_PARK_SCORE)``): a margin of 0.2 below the resonance map's safe limit :data:`DEFAULT_MAX_SCORE`. The score
is that of a sine at exactly T1; landings near the limit are not safe against a small error in the period or a
broadband motion (docs/ground-motion.md measures both). For the default building: landings 13 ... 27."""


def safe_landings(params: Parameters, T1: float | None = None, max_score: float = DEFAULT_MAX_SCORE) -> list[int]:
    """The landings the resonance map rates safe for the building period ``T1`` [s] (default params.T1): those
    whose ``score`` in :func:`elevator_sway.resonance.safe_parking` (the worse of the rope-midpoint and car
    responses relative to their hoistway maxima) is at most ``max_score``, in increasing order.

    Raises ParameterError if ``max_score`` is not in (0, 1] or no landing qualifies (the table is empty for that
    period)."""
    from .resonance import safe_parking

    if not (isinstance(max_score, (int, float)) and math.isfinite(max_score) and 0 < max_score <= 1):
        raise ParameterError(f"max_score = {max_score!r} must lie in (0, 1]")
    T1 = params.T1 if T1 is None else T1
    rows = safe_parking(params, T1)
    out = sorted(r["landing"] for r in rows if r["score"] <= max_score)
    if not out:
        best = min(rows, key=lambda r: r["score"])
        raise ParameterError(f"the safe-landing table is empty for T1 = {T1:g} s: no landing scores <= max_score = "
                             f"{max_score:g} (the best, landing {best['landing']}, scores {best['score']:.3g})")
    return out


def _check(name: str, value, lo: float, unit: str, open_lo: bool) -> float:
    try:
        value = float(value)
    except (TypeError, ValueError):
        value = math.nan
    if not (math.isfinite(value) and (value > lo if open_lo else value >= lo)):
        raise ParameterError(f"{name} = {value!r} must be a finite number {'>' if open_lo else '>='} {lo:g} [{unit}]")
    return value


class SwayOperation:
    """The sway-control operation as a co-simulation component (see the module's description).

    Parameters
    ----------
    params : Parameters
        The building and hoistway: landing k's rope length is ``params.rope_length_at_landing(k)``.
    safe : sequence of int
        The safe landings (e.g. :func:`safe_landings`); must not be empty.
    sensor : {"displacement", "acceleration"}
        What the sensor reads: the roof displacement [m] or acceleration [m/s2] relative to the ground.
    trip_level : float
        Trip threshold of the sensor level [m or m/s2], > 0.
    hold_time : float
        Time the level must stay above ``trip_level`` before the operation trips [s], >= 0.
    reset_level : float
        Reset threshold [m or m/s2], > 0 and not above ``trip_level``.
    reset_time : float
        Time the level must stay below ``reset_level`` before normal service resumes [s], >= 0.
    window : float, optional
        Peak-hold window of the sensor [s], > 0; default ``params.T1``.
    t0 : float
        Start time [s].

    :meth:`step` advances over one communication step with the inputs held; :attr:`outputs` are
    ``command.l`` [m] (the target landing's rope length, 0 = no command), ``command.landing`` (0 = none),
    ``tripped`` (0 or 1), ``sensor.level`` [m or m/s2] and ``trips`` (how many times it has tripped).
    """

    OUTPUTS = ("command.l", "command.landing", "tripped", "sensor.level", "trips")

    def __init__(self, params: Parameters, safe, *, sensor: str = OPERATION_DEFAULTS["sensor"],
                 trip_level: float = OPERATION_DEFAULTS["trip_level"], hold_time: float = OPERATION_DEFAULTS["hold_time"],
                 reset_level: float = OPERATION_DEFAULTS["reset_level"],
                 reset_time: float = OPERATION_DEFAULTS["reset_time"], window: float | None = None,
                 t0: float = 0.0) -> None:
        if sensor not in SENSORS:
            raise ParameterError(f"sensor = {sensor!r} must be one of {list(SENSORS)}")
        unit = "m" if sensor == "displacement" else "m/s2"
        self.trip_level = _check("trip_level", trip_level, 0.0, unit, True)
        self.reset_level = _check("reset_level", reset_level, 0.0, unit, True)
        if self.reset_level > self.trip_level:
            raise ParameterError(f"reset_level = {reset_level!r} {unit} must not exceed trip_level = {trip_level!r} "
                                 f"{unit} (the sway must fall below the reset level to resume service)")
        self.hold_time = _check("hold_time", hold_time, 0.0, "s", False)
        self.reset_time = _check("reset_time", reset_time, 0.0, "s", False)
        self.window = _check("window", params.T1 if window is None else window, 0.0, "s", True)
        safe = sorted({int(k) for k in safe})
        if not safe:
            raise ParameterError(f"the safe-landing table is empty (for T1 = {params.T1:g} s): the operation has "
                                 "no landing to send the car to")
        bad = [k for k in safe if not 1 <= k <= params.n_landings]
        if bad:
            raise ParameterError(f"safe landing {bad[0]} is not a landing (1 ... {params.n_landings})")
        self.params, self.sensor, self.safe = params, sensor, safe
        self._safe_l = np.array([params.rope_length_at_landing(k) for k in safe])
        self.time = float(t0)
        self.mode = NORMAL
        self.t_over = 0.0     # time the level has stayed above trip_level [s]
        self.t_below = 0.0    # time (tripped) the level has stayed below reset_level [s]
        self.trips = 0
        self.landing = 0
        # (time, |signal|) inside the window that a later sample does not exceed: decreasing |signal|, so that
        # the level (the window's peak) is the first (a sliding-window maximum, O(1) per step)
        self._peaks: deque[tuple[float, float]] = deque()
        self.level = 0.0

    def nearest_safe(self, l_stop: float) -> int:
        """The safe landing nearest to the rope length ``l_stop`` [m] (where the car will next be at rest); of two
        equally near, the lower landing."""
        d = np.abs(self._safe_l - l_stop)
        return self.safe[int(np.flatnonzero(d <= d.min() + 1e-9)[0])]

    def target(self, l_stop: float, l_brake: float | None = None) -> int:
        """The landing the operation sends the car to, from the drive's ``l_stop`` [m] (where the car will next be
        at rest) and ``l_brake`` [m] (the nearest rope length at which it can come to rest; None: ``l_stop``).

        If the car can still stop elsewhere than at l_stop (l_brake differs from it), it travels from l_brake
        towards l_stop: the target is the nearest safe landing at or beyond l_brake in that direction (the drive
        stops there in flight, or extends its run to it). With none ahead, or l_brake = l_stop (at rest, or
        already decelerating), the safe landing nearest to l_stop (:meth:`nearest_safe`; the car goes there
        after it has stopped).
        """
        if l_brake is None or abs(l_stop - l_brake) <= 1e-9:
            return self.nearest_safe(l_stop)
        ahead = np.sign(l_stop - l_brake) * (self._safe_l - l_brake)  # distance ahead of the brake point
        if not (ahead >= -1e-9).any():
            return self.nearest_safe(l_stop)
        return self.safe[int(np.argmin(np.where(ahead >= -1e-9, ahead, np.inf)))]

    @property
    def outputs(self) -> dict[str, float]:
        """command.l [m], command.landing, tripped, sensor.level [m or m/s2], trips at the current time."""
        l = self.params.rope_length_at_landing(self.landing) if self.landing else 0.0
        return {"command.l": float(l), "command.landing": float(self.landing), "tripped": float(self.mode),
                "sensor.level": float(self.level), "trips": float(self.trips)}

    def step(self, t: float, h: float, y_roof: float, a_roof: float, l_stop: float,
             l_brake: float | None = None) -> dict[str, float]:
        """Advance from ``t`` to ``t + h`` [s] with the roof displacement ``y_roof`` [m], acceleration ``a_roof``
        [m/s2], the drive's next rest position ``l_stop`` [m] and its brake point ``l_brake`` [m] (None:
        ``l_stop``) given at t (held over the step); returns :attr:`outputs` at t + h."""
        from .fmu.components import check_step

        check_step(t, h, self.time)
        l_brake = l_stop if l_brake is None else l_brake
        for name, value in (("y_roof", y_roof), ("a_roof", a_roof), ("l_stop", l_stop), ("l_brake", l_brake)):
            if not math.isfinite(value):
                raise ValueError(f"{name} = {value!r} is not finite")
        signal = abs(y_roof if self.sensor == "displacement" else a_roof)
        t_end = t + h
        self._push(t, signal)
        while self._peaks and self._peaks[0][0] < t_end - self.window - 1e-9:
            self._peaks.popleft()
        self.level = self._peaks[0][1] if self._peaks else 0.0
        if self.mode == NORMAL:
            self.t_over = self.t_over + h if self.level > self.trip_level else 0.0
            if self.t_over >= self.hold_time - 1e-12:
                self.mode, self.t_below, self.trips = TRIPPED, 0.0, self.trips + 1
                self.landing = self.target(l_stop, l_brake)
        else:
            self.t_below = self.t_below + h if self.level < self.reset_level else 0.0
            if self.t_below >= self.reset_time - 1e-12:
                self.mode, self.t_over, self.landing = NORMAL, 0.0, 0
        self.time = t_end
        return self.outputs

    def _push(self, t: float, signal: float) -> None:
        """Add the sample (t [s], |signal|) to the window, dropping the earlier ones it is not below (they can no
        longer be the window's peak: it expires after them)."""
        while self._peaks and self._peaks[-1][1] <= signal:
            self._peaks.pop()
        self._peaks.append((t, signal))

    def get_state(self) -> dict[str, np.ndarray]:
        peaks = np.array(self._peaks, dtype=float).reshape(-1, 2)
        return {"scalars": np.array([self.time, self.mode, self.t_over, self.t_below, self.trips, self.landing,
                                     self.level]), "peaks": peaks}

    def set_state(self, state) -> None:
        s = np.asarray(state["scalars"], dtype=float)
        self.time, self.t_over, self.t_below, self.level = float(s[0]), float(s[2]), float(s[3]), float(s[6])
        self.mode, self.trips, self.landing = int(s[1]), int(s[4]), int(s[5])
        self._peaks = deque()
        for t, signal in np.asarray(state["peaks"], dtype=float).reshape(-1, 2).tolist():
            self._push(t, signal)


class OperatedDrive:
    """A drive commanded by a :class:`SwayOperation`, stepped together at the communication step ``h`` [s] as a
    co-simulation master connects the FMUs (Jacobi: every component takes the others' outputs at the step's
    start): the operation reads the roof motion of ``sway`` (an object with ``evaluate(t)`` and
    ``acceleration(t, left=True)`` such as :class:`elevator_sway.building.ModalSway`; the acceleration at a
    communication point as the BuildingSway FMU reports it there) and the drive's ``l_stop`` and ``l_brake``; the
    drive takes the operation's ``command.l``.

    ``evaluate(t)`` then gives (l [m], v [m/s], a [m/s2], jerk [m/s3]) at any time, from the runs the drive
    planned; :attr:`log` holds the operation's outputs at every communication point.
    """

    def __init__(self, drive, operation: SwayOperation, sway, duration: float, h: float = 0.01) -> None:
        self.drive, self.operation, self.h = drive, operation, float(h)
        n = int(round(duration / h))
        t = drive.time + h * np.arange(n + 1)
        y, _ = sway.evaluate(t)
        acc = sway.acceleration(t, left=True)
        log = np.zeros((n + 1, len(SwayOperation.OUTPUTS)))
        log[0] = list(operation.outputs.values())
        for k in range(n):
            command = operation.outputs["command.l"]
            l_stop, l_brake = drive.outputs["l_stop"], drive.outputs["l_brake"]
            operation.step(t[k], h, float(y[k]), float(acc[k]), l_stop, l_brake)
            drive.step(t[k], h, command)
            log[k + 1] = list(operation.outputs.values())
        self.t, self.log = t, log
        self.segments = drive.history  # [(t_from, parked, l_parked, profile table)]
        self.l_start = drive.history[0][2] if drive.history[0][1] else float(drive.history[0][3][0])
        ls = self.evaluate(t)[0]
        self._l_range = (float(np.min(ls)), float(np.max(ls)))
        self.l_end = float(ls[-1])

    @property
    def l_range(self) -> tuple[float, float]:
        """Shortest and longest rope length of the operated run [m]."""
        return self._l_range

    def evaluate(self, t):
        """(l [m], v [m/s], a [m/s2], jerk [m/s3]) at times ``t`` [s]."""
        from .profile import _evaluate_many

        t = np.atleast_1d(np.asarray(t, dtype=float))
        flat_t = np.ascontiguousarray(t.ravel())
        flat = np.zeros((4, flat_t.size))
        starts = np.array([s[0] for s in self.segments])
        which = np.clip(np.searchsorted(starts, flat_t, side="right") - 1, 0, len(self.segments) - 1)
        for i in np.unique(which).tolist():  # each segment's times at once, in the compiled profile
            _, parked, l_parked, table = self.segments[i]
            sel = np.flatnonzero(which == i)
            if parked:
                flat[0, sel] = l_parked
            else:
                part = np.empty((4, sel.size))
                _evaluate_many(table, flat_t[sel], part)
                flat[:, sel] = part
        out = flat.reshape((4,) + t.shape)
        return out[0], out[1], out[2], out[3]
