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
           "stage_kinematics", "PROFILE_TABLE_SIZE"]

A_MAX_LIMIT = 1.5
"""Largest acceleration the profile accepts [m/s2] (MODEL.md §8, Chinese standard)."""

TABLE2 = {
    1: (1.0, 0.6, 152.0), 2: (2.0, 0.7, 78.0), 3: (3.0, 0.8, 55.0), 4: (4.0, 0.9, 43.0), 5: (5.0, 1.0, 36.0),
    6: (6.0, 1.1, 31.0), 7: (7.0, 1.2, 28.0), 8: (8.0, 1.3, 26.0), 9: (9.0, 1.4, 24.0), 10: (10.0, 1.5, 22.0),
}
"""Table 2 of the paper: case -> (v_max [m/s], a_max [m/s2], t_total [s]); l_total = 150 m for all."""



TABLE_HEAD = ("l_start", "sign", "a_max", "t_start", "t_total", "l_total")
"""The first entries of :attr:`Profile.table`, in this order (table[0] ... table[5])."""
TABLE_STAGE_ARRAYS = ("starts", "durations", "s0", "v0")
"""Then one block of 7 (one entry per stage) each, in this order: the stages' start times [s] into the run,
their durations [s], and the distance [m] and speed [m/s] at each stage's start (magnitudes along the travel).
Stage k + 1's entry of a block is at that block's offset + k (k = 0 ... 6)."""
TABLE_STARTS, TABLE_DURATIONS, TABLE_S0, TABLE_V0 = (len(TABLE_HEAD) + 7 * i for i in range(len(TABLE_STAGE_ARRAYS)))
"""Offsets in :attr:`Profile.table` of the blocks :data:`TABLE_STAGE_ARRAYS` names."""
PROFILE_TABLE_SIZE = len(TABLE_HEAD) + 7 * len(TABLE_STAGE_ARRAYS)
"""Length of :attr:`Profile.table` (:data:`TABLE_HEAD`, then the blocks of :data:`TABLE_STAGE_ARRAYS`)."""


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
    l_start, sign, A, t_start, t_total, l_total = table[0], table[1], table[2], table[3], table[4], table[5]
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


class ProfileError(ValueError):
    """An operating profile that cannot exist (names the offending quantity)."""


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

    Solves v_max = a_max (t_j + t_a), l_total = v_max (2 t_j + t_a + t_v), t_total = 4 t_j + 2 t_a + t_v.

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
    for name, value in (("l_total", l_total), ("t_total", t_total), ("v_max", v_max), ("a_max", a_max)):
        if isinstance(value, bool) or not isinstance(value, numbers.Real) or not (math.isfinite(value) and value > 0):
            raise ProfileError(f"{name} = {value!r} must be a finite number > 0")
    if a_max > A_MAX_LIMIT:
        raise ProfileError(f"a_max = {a_max} m/s2 exceeds the allowed {A_MAX_LIMIT} m/s2 (MODEL.md §8)")
    t_j = t_total - l_total / v_max - v_max / a_max
    t_a = v_max / a_max - t_j
    t_v = t_total - 4 * t_j - 2 * t_a
    tol = 1e-9 * t_total
    for name, value in (("t_j", t_j), ("t_a", t_a), ("t_v", t_v)):
        if value < -tol:
            raise ProfileError(
                f"l_total = {l_total} m, t_total = {t_total} s, v_max = {v_max} m/s, a_max = {a_max} m/s2 give a "
                f"negative stage time {name} = {value:.4g} s: no seven-stage profile fits; "
                f"need l_total/v_max + v_max/a_max <= t_total <= min(l_total/v_max + 2 v_max/a_max, "
                f"2 l_total/v_max) = [{l_total / v_max + v_max / a_max:.4g}, "
                f"{min(l_total / v_max + 2 * v_max / a_max, 2 * l_total / v_max):.4g}] s")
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
    a [m/s2] and jerk [m/s3] with v = dl/dt > 0 going down.
    """

    def __init__(self, l_start: float, l_total: float, t_total: float, v_max: float, a_max: float,
                 direction: str = "up", t_start: float = 0.0) -> None:
        if direction not in ("up", "down"):
            raise ProfileError(f"direction = {direction!r}: must be 'up' or 'down'")
        if not (math.isfinite(t_start) and t_start >= 0):
            raise ProfileError(f"t_start = {t_start!r} must be >= 0")
        self.times = stage_times(l_total, t_total, v_max, a_max)
        self.l_start, self.l_total, self.t_total = float(l_start), float(l_total), float(t_total)
        self.v_max, self.a_max, self.direction, self.t_start = float(v_max), float(a_max), direction, float(t_start)
        self.sign = -1.0 if direction == "up" else 1.0
        tj, ta, tv = self.times.t_j, self.times.t_a, self.times.t_v
        self._durations = np.array([tj, ta, tj, tv, tj, ta, tj])
        self._starts = np.concatenate([[0.0], np.cumsum(self._durations)[:-1]])
        # state (l, v, a) at the start of each stage, accumulated exactly stage by stage
        states = [(0.0, 0.0, 0.0)]
        for k in range(6):
            states.append(self._advance(k, states[-1], self._durations[k]))
        self._stage_start = np.array(states)

    @property
    def l_end(self) -> float:
        """Rope length at the end of the run [m]."""
        return self.l_start + self.sign * self.l_total

    @property
    def t_end(self) -> float:
        """Time at which the car stops [s]."""
        return self.t_start + self.t_total

    def _advance(self, k: int, state: tuple[float, float, float], tau_len: float) -> tuple[float, float, float]:
        """Distance, speed, acceleration (magnitudes, travel direction) after ``tau_len`` s into stage k + 1."""
        s0, v0, _ = state
        pos, vel, acc, _ = stage_kinematics(k, float(tau_len), s0, v0, self.a_max, float(self._durations[k]))
        return pos, vel, acc

    @property
    def table(self) -> np.ndarray:
        """The profile as one float64 array for :func:`profile_at` (layout: :data:`TABLE_HEAD`, then the blocks
        of :data:`TABLE_STAGE_ARRAYS` at :data:`TABLE_STARTS` ...; :data:`PROFILE_TABLE_SIZE` long)."""
        head = [self.l_start, self.sign, self.a_max, self.t_start, self.t_total, self.l_total]
        return np.concatenate([head, self._starts, self._durations, self._stage_start[:, 0], self._stage_start[:, 1]])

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
        _evaluate_many(self.table, t.ravel(), out.reshape(4, -1))
        return out[0], out[1], out[2], out[3]

    def __repr__(self) -> str:
        return (f"Profile(l_start={self.l_start}, l_total={self.l_total}, t_total={self.t_total}, v_max={self.v_max}, "
                f"a_max={self.a_max}, direction={self.direction!r}, t_start={self.t_start})")
