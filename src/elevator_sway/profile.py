"""The seven-stage operating profile of the car (MODEL.md §8).

Stages 1, 3, 5, 7 vary the acceleration along a cubic smoothstep (each t_j
long), stages 2 and 6 hold +-a_max (t_a), stage 4 holds v_max (t_v). The
position is then a fifth-order polynomial per stage and l, v, a and the jerk
are continuous. Rope length l(t) is the drive's output; v = dl/dt is positive
when the car goes down (MODEL.md §1).
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np
from numba import njit

__all__ = ["ProfileError", "StageTimes", "stage_times", "Profile", "A_MAX_LIMIT", "TABLE2", "profile_at",
           "stage_kinematics", "PROFILE_TABLE_SIZE", "profile_fill", "stage_times_code", "profile_error",
           "PROFILE_OK", "PROFILE_ERRORS", "run_time_range"]

A_MAX_LIMIT = 1.5
"""Largest acceleration the profile accepts [m/s2] (MODEL.md §8, Chinese standard)."""

TABLE2 = {
    1: (1.0, 0.6, 152.0), 2: (2.0, 0.7, 78.0), 3: (3.0, 0.8, 55.0), 4: (4.0, 0.9, 43.0), 5: (5.0, 1.0, 36.0),
    6: (6.0, 1.1, 31.0), 7: (7.0, 1.2, 28.0), 8: (8.0, 1.3, 26.0), 9: (9.0, 1.4, 24.0), 10: (10.0, 1.5, 22.0),
}
"""Table 2 of the paper: case -> (v_max [m/s], a_max [m/s2], t_total [s]); l_total = 150 m for all."""



TABLE_HEAD = ("l_start", "sign", "a_max", "t_start", "t_total", "l_total")
"""The first entries of :attr:`Profile.table`, in this order (table[0] ... table[5])."""
TABLE_L_START, TABLE_SIGN, TABLE_A_MAX, TABLE_T_START, TABLE_T_TOTAL, TABLE_L_TOTAL = range(len(TABLE_HEAD))
"""Offsets in :attr:`Profile.table` of the entries :data:`TABLE_HEAD` names."""
TABLE_STAGE_ARRAYS = ("starts", "durations", "s0", "v0")
"""Then one block of 7 (one entry per stage) each, in this order: the stages' start times [s] into the run,
their durations [s], and the distance [m] and speed [m/s] at each stage's start (magnitudes along the travel).
Stage k + 1's entry of a block is at that block's offset + k (k = 0 ... 6)."""
TABLE_STARTS, TABLE_DURATIONS, TABLE_S0, TABLE_V0 = (len(TABLE_HEAD) + 7 * i for i in range(len(TABLE_STAGE_ARRAYS)))
"""Offsets in :attr:`Profile.table` of the blocks :data:`TABLE_STAGE_ARRAYS` names."""
PROFILE_TABLE_SIZE = len(TABLE_HEAD) + 7 * len(TABLE_STAGE_ARRAYS)
"""Length of :attr:`Profile.table` (:data:`TABLE_HEAD`, then the blocks of :data:`TABLE_STAGE_ARRAYS`)."""

PROFILE_OK = 0
"""Result of :func:`profile_fill` and :func:`stage_times_code` for a profile that exists."""
PROFILE_ERRORS = ("direction", "t_start", "l_total", "t_total", "v_max", "a_max", "a_max_limit", "t_j", "t_a", "t_v")
"""What the other results name, in the order they are checked: result PE_FIRST + i is PROFILE_ERRORS[i] (a
direction other than +-1, t_start not finite or < 0, l_total ... a_max not finite or <= 0, a_max above
A_MAX_LIMIT, a negative stage time t_j, t_a or t_v). The codes start above the step results of
:mod:`elevator_sway.fmu.fastpath`, so that a compiled start can return them as they are."""
PE_FIRST = 16
(PE_DIRECTION, PE_T_START, PE_L_TOTAL, PE_T_TOTAL, PE_V_MAX, PE_A_MAX, PE_A_MAX_LIMIT, PE_T_J, PE_T_A,
 PE_T_V) = range(PE_FIRST, PE_FIRST + len(PROFILE_ERRORS))


@njit(cache=True)
def stage_kinematics(k, tau, s0, v0, A, T):
    """Distance, speed, acceleration and jerk (magnitudes along the travel) at local time ``tau`` [s] in stage
    k + 1 (k = 0 ... 6; the stages are numbered 1 ... 7 as in MODEL.md §8).

    Stages 2 and 6 (k = 1, 5) hold +-A, stage 4 (k = 3) cruises, stages 1, 3, 5, 7 follow the cubic smoothstep
    over T; s0 [m] and v0 [m/s] are the distance and speed at the stage start. Returns (s [m], v [m/s],
    a [m/s2], jerk [m/s3]).
    """
    if k == 1 or k == 5:  # stages 2 and 6: constant +-a_max
        a = A if k == 1 else -A
        return s0 + v0 * tau + 0.5 * a * tau * tau, v0 + a * tau, a, 0.0
    if k == 3:  # stage 4: cruise
        return s0 + v0 * tau, v0, 0.0, 0.0
    # smoothstep stages: a = A (3x^2 - 2x^3) rising (stage 1), A (1 - ...) falling (stage 3),
    # -A (...) rising in magnitude (stage 5), -A (1 - ...) (stage 7)
    x = tau / T if T > 0 else 1.0
    sgn = 1.0 if k == 0 or k == 2 else -1.0
    x2 = x * x
    x3 = x2 * x
    x4 = x3 * x
    S = 3.0 * x2 - 2.0 * x3                      # smoothstep
    I1 = T * (x3 - 0.5 * x4)                     # integral of S dtau
    I2 = T * T * (0.25 * x4 - 0.1 * x4 * x)      # double integral of S
    dS = (6.0 * x - 6.0 * x2) / T if T > 0 else 0.0
    if k == 0 or k == 4:
        return s0 + v0 * tau + sgn * A * I2, v0 + sgn * A * I1, sgn * A * S, sgn * A * dS
    return (s0 + v0 * tau + sgn * A * (0.5 * tau * tau - I2), v0 + sgn * A * (tau - I1), sgn * A * (1.0 - S),
            -sgn * A * dS)


@njit(cache=True)
def profile_at(table, t):
    """(l [m], v [m/s], a [m/s2], jerk [m/s3]) of the profile ``table`` (:attr:`Profile.table`) at time t [s].

    The car stands at l_start before t_start and exactly at the end of the run after it.
    """
    l_start, sign, A = table[TABLE_L_START], table[TABLE_SIGN], table[TABLE_A_MAX]
    t_start, t_total, l_total = table[TABLE_T_START], table[TABLE_T_TOTAL], table[TABLE_L_TOTAL]
    t_end = t_start + t_total
    if t >= t_end:
        return l_start + sign * l_total, 0.0, 0.0, 0.0
    tl = min(max(t - t_start, 0.0), t_total)
    k = 0
    for i in range(1, 7):
        if table[TABLE_STARTS + i] <= tl:
            k = i
    s, v, a, j = stage_kinematics(k, tl - table[TABLE_STARTS + k], table[TABLE_S0 + k], table[TABLE_V0 + k], A,
                                  table[TABLE_DURATIONS + k])
    if not t > t_start:
        v, a, j = 0.0, 0.0, 0.0
    return l_start + sign * s, sign * v, sign * a, sign * j


@njit(cache=True)
def _evaluate_many(table, t, out):
    for i in range(t.size):
        out[0, i], out[1, i], out[2, i], out[3, i] = profile_at(table, t[i])


@njit(cache=True)
def stage_times_code(l_total, t_total, v_max, a_max):
    """The stage durations of a seven-stage run (MODEL.md §8), compiled: solves v_max = a_max (t_j + t_a),
    l_total = v_max (2 t_j + t_a + t_v), t_total = 4 t_j + 2 t_a + t_v.

    Returns (code, t_j [s], t_a [s], t_v [s]): code :data:`PROFILE_OK`, or the first check that fails
    (:data:`PROFILE_ERRORS`: PE_L_TOTAL ... PE_A_MAX for an input not finite or <= 0, PE_A_MAX_LIMIT for
    a_max > A_MAX_LIMIT, PE_T_J, PE_T_A, PE_T_V for a stage time below -1e-9 t_total). The times are as solved
    (not clamped at 0; NaN when an input was refused)."""
    nan = math.nan
    if not (math.isfinite(l_total) and l_total > 0):
        return PE_L_TOTAL, nan, nan, nan
    if not (math.isfinite(t_total) and t_total > 0):
        return PE_T_TOTAL, nan, nan, nan
    if not (math.isfinite(v_max) and v_max > 0):
        return PE_V_MAX, nan, nan, nan
    if not (math.isfinite(a_max) and a_max > 0):
        return PE_A_MAX, nan, nan, nan
    if a_max > A_MAX_LIMIT:
        return PE_A_MAX_LIMIT, nan, nan, nan
    t_j = t_total - l_total / v_max - v_max / a_max
    t_a = v_max / a_max - t_j
    t_v = t_total - 4 * t_j - 2 * t_a
    tol = 1e-9 * t_total
    if t_j < -tol:
        return PE_T_J, t_j, t_a, t_v
    if t_a < -tol:
        return PE_T_A, t_j, t_a, t_v
    if t_v < -tol:
        return PE_T_V, t_j, t_a, t_v
    return PROFILE_OK, t_j, t_a, t_v


@njit(cache=True)
def profile_fill(table, l_start, l_total, t_total, v_max, a_max, sign, t_start):
    """Fill ``table`` (:data:`PROFILE_TABLE_SIZE` float64) with the seven-stage run from rope length l_start [m]
    over l_total [m] in t_total [s] with top speed v_max [m/s] and acceleration a_max [m/s2], sign -1 (up: the
    rope shortens) or +1 (down), starting at t_start [s]: the table of :attr:`Profile.table` and
    :func:`profile_at`, the one construction of a profile (the Python :class:`Profile`, the drive's planning in
    :mod:`elevator_sway.fmu.kernels`, the native drive's start).

    Returns :data:`PROFILE_OK`, or the code of the first check that fails (:data:`PROFILE_ERRORS`: the direction,
    t_start finite and >= 0, then :func:`stage_times_code`'s); a refused run leaves ``table`` unchanged."""
    if sign != 1.0 and sign != -1.0:
        return PE_DIRECTION
    if not (math.isfinite(t_start) and t_start >= 0):
        return PE_T_START
    code, t_j, t_a, t_v = stage_times_code(l_total, t_total, v_max, a_max)
    if code != PROFILE_OK:
        return code
    tj, ta, tv = max(t_j, 0.0), max(t_a, 0.0), max(t_v, 0.0)
    table[TABLE_L_START], table[TABLE_SIGN], table[TABLE_A_MAX] = l_start, sign, a_max
    table[TABLE_T_START], table[TABLE_T_TOTAL], table[TABLE_L_TOTAL] = t_start, t_total, l_total
    for k in range(7):
        table[TABLE_DURATIONS + k] = ta if k == 1 or k == 5 else (tv if k == 3 else tj)
    table[TABLE_STARTS] = 0.0
    table[TABLE_S0] = 0.0
    table[TABLE_V0] = 0.0
    for k in range(6):  # the state at each stage's start, accumulated exactly stage by stage
        duration = table[TABLE_DURATIONS + k]
        table[TABLE_STARTS + k + 1] = table[TABLE_STARTS + k] + duration
        s, v, _, _ = stage_kinematics(k, duration, table[TABLE_S0 + k], table[TABLE_V0 + k], a_max, duration)
        table[TABLE_S0 + k + 1], table[TABLE_V0 + k + 1] = s, v
    return PROFILE_OK


@njit(cache=True)
def run_time_range(l_total, v_max, a_max):
    """The run times [s] for which a seven-stage run over l_total [m] with v_max [m/s] and a_max [m/s2] exists:
    (l_total/v_max + v_max/a_max, min(l_total/v_max + 2 v_max/a_max, 2 l_total/v_max)) (empty if the first is
    larger: v_max is then out of reach over l_total)."""
    return l_total / v_max + v_max / a_max, min(l_total / v_max + 2 * v_max / a_max, 2 * l_total / v_max)


class ProfileError(ValueError):
    """An operating profile that cannot exist (names the offending quantity)."""


def profile_error(code: int, l_total, t_total, v_max, a_max, direction="up", t_start=0.0,
                  stage: tuple[float, float, float] | None = None) -> ProfileError:
    """The :class:`ProfileError` that names what the result ``code`` of :func:`profile_fill` or
    :func:`stage_times_code` refused, for the run's values as given (their repr, as the user wrote them);
    ``stage``: the solved (t_j, t_a, t_v) [s] for a negative stage time. Returns it (the caller raises)."""
    what = PROFILE_ERRORS[code - PE_FIRST]
    if what == "direction":
        return ProfileError(f"direction = {direction!r}: must be 'up' or 'down'")
    if what == "t_start":
        return ProfileError(f"t_start = {t_start!r} must be >= 0")
    if what in ("l_total", "t_total", "v_max", "a_max"):
        value = {"l_total": l_total, "t_total": t_total, "v_max": v_max, "a_max": a_max}[what]
        return ProfileError(f"{what} = {value!r} must be a finite number > 0")
    if what == "a_max_limit":
        return ProfileError(f"a_max = {a_max} m/s2 exceeds the allowed {A_MAX_LIMIT} m/s2 (MODEL.md §8)")
    value = stage[("t_j", "t_a", "t_v").index(what)]
    lo, hi = run_time_range(float(l_total), float(v_max), float(a_max))
    return ProfileError(
        f"l_total = {l_total} m, t_total = {t_total} s, v_max = {v_max} m/s, a_max = {a_max} m/s2 give a "
        f"negative stage time {what} = {value:.4g} s: no seven-stage profile fits; "
        f"need l_total/v_max + v_max/a_max <= t_total <= min(l_total/v_max + 2 v_max/a_max, "
        f"2 l_total/v_max) = [{lo:.4g}, {hi:.4g}] s")


def _real(value) -> float:
    """``value`` as a float for the compiled checks; NaN (refused there, named with its repr) for a bool or a
    value that is not a real number."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        return math.nan
    return float(value)


@dataclass(frozen=True)
class StageTimes:
    """Durations of the varying-acceleration (t_j), constant-acceleration (t_a) and cruise (t_v) stages [s]."""

    t_j: float
    t_a: float
    t_v: float

    @property
    def t_total(self) -> float:
        """4 t_j + 2 t_a + t_v [s]."""
        return 4 * self.t_j + 2 * self.t_a + self.t_v


def stage_times(l_total: float, t_total: float, v_max: float, a_max: float) -> StageTimes:
    """The stage durations of a seven-stage run (MODEL.md §8).

    Solves v_max = a_max (t_j + t_a), l_total = v_max (2 t_j + t_a + t_v), t_total = 4 t_j + 2 t_a + t_v
    (:func:`stage_times_code`).

    Parameters
    ----------
    l_total : float
        Travel distance [m], > 0.
    t_total : float
        Run time [s], > 0.
    v_max : float
        Top speed [m/s], > 0.
    a_max : float
        Top acceleration [m/s2], in (0, 1.5].

    Returns
    -------
    StageTimes
        t_j (each jerk stage), t_a (each constant-acceleration stage) and t_v (the cruise) [s].

    Raises :class:`ProfileError` naming the quantity when a stage time comes out negative or an input is out
    of range.
    """
    code, t_j, t_a, t_v = stage_times_code(_real(l_total), _real(t_total), _real(v_max), _real(a_max))
    if code != PROFILE_OK:
        raise profile_error(code, l_total, t_total, v_max, a_max, stage=(t_j, t_a, t_v))
    return StageTimes(max(t_j, 0.0), max(t_a, 0.0), max(t_v, 0.0))


class Profile:
    """Rope length, speed, acceleration and jerk of one run, as functions of time.

    Parameters
    ----------
    l_start : float
        Rope length at the start of the run [m].
    l_total : float
        Travel distance [m] (> 0).
    t_total, v_max, a_max : float
        Run time [s], top speed [m/s], top acceleration [m/s2] (MODEL.md §8).
    direction : {"up", "down"}
        Up shortens the rope (v < 0), down lengthens it.
    t_start : float
        Time at which the car starts moving [s]; before it, and after the run,
        the car stands still.

    The methods take times in s (scalars or arrays) and return l [m], v [m/s],
    a [m/s2] and jerk [m/s3] with v = dl/dt > 0 going down. The table is built by the compiled
    :func:`profile_fill`, the construction the drive's compiled planning uses too.
    """

    def __init__(self, l_start: float, l_total: float, t_total: float, v_max: float, a_max: float,
                 direction: str = "up", t_start: float = 0.0) -> None:
        if direction not in ("up", "down"):
            raise profile_error(PE_DIRECTION, l_total, t_total, v_max, a_max, direction=direction)
        sign = -1.0 if direction == "up" else 1.0
        table = np.zeros(PROFILE_TABLE_SIZE)
        values = (_real(l_total), _real(t_total), _real(v_max), _real(a_max))
        start = float(t_start) if isinstance(t_start, numbers.Real) else math.nan  # (a bool is 0 or 1 s)
        code = profile_fill(table, float(l_start), *values, sign, start)
        if code != PROFILE_OK:
            raise profile_error(code, l_total, t_total, v_max, a_max, direction, t_start,
                                stage=stage_times_code(*values)[1:])
        self._table = table
        self.times = StageTimes(*(float(table[TABLE_DURATIONS + k]) for k in (0, 1, 3)))
        self.l_start, self.l_total, self.t_total = float(l_start), float(l_total), float(t_total)
        self.v_max, self.a_max, self.direction, self.t_start = float(v_max), float(a_max), direction, float(t_start)
        self.sign = sign

    @property
    def l_end(self) -> float:
        """Rope length at the end of the run [m]."""
        return self.l_start + self.sign * self.l_total

    @property
    def t_end(self) -> float:
        """Time at which the car stops [s]."""
        return self.t_start + self.t_total

    @property
    def table(self) -> np.ndarray:
        """The profile as one float64 array for :func:`profile_at` (layout: :data:`TABLE_HEAD`, then the blocks
        of :data:`TABLE_STAGE_ARRAYS` at :data:`TABLE_STARTS` ...; :data:`PROFILE_TABLE_SIZE` long; a copy)."""
        return self._table.copy()

    def evaluate(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The run at the given times; the car stands still before ``t_start`` and after the run.

        Parameters
        ----------
        t : float or array of float
            Times [s].

        Returns
        -------
        l : array of float
            Rope length [m].
        v : array of float
            dl/dt [m/s], > 0 going down.
        a : array of float
            d2l/dt2 [m/s2].
        jerk : array of float
            d3l/dt3 [m/s3].
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        out = np.empty((4,) + t.shape)
        _evaluate_many(self._table, t.ravel(), out.reshape(4, -1))
        return out[0], out[1], out[2], out[3]

    def __repr__(self) -> str:
        return (f"Profile(l_start={self.l_start}, l_total={self.l_total}, t_total={self.t_total}, v_max={self.v_max}, "
                f"a_max={self.a_max}, direction={self.direction!r}, t_start={self.t_start})")
