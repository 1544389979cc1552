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

__all__ = ["ProfileError", "StageTimes", "stage_times", "Profile", "A_MAX_LIMIT", "TABLE2"]

A_MAX_LIMIT = 1.5
"""Largest acceleration the profile accepts [m/s2] (MODEL.md §8, Chinese standard)."""

TABLE2 = {
    1: (1.0, 0.6, 152.0), 2: (2.0, 0.7, 78.0), 3: (3.0, 0.8, 55.0), 4: (4.0, 0.9, 43.0), 5: (5.0, 1.0, 36.0),
    6: (6.0, 1.1, 31.0), 7: (7.0, 1.2, 28.0), 8: (8.0, 1.3, 26.0), 9: (9.0, 1.4, 24.0), 10: (10.0, 1.5, 22.0),
}
"""Table 2 of the paper: case -> (v_max [m/s], a_max [m/s2], t_total [s]); l_total = 150 m for all."""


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
    """Solve v_max = a_max (t_j + t_a), l_total = v_max (2 t_j + t_a + t_v), t_total = 4 t_j + 2 t_a + t_v.

    Returns the :class:`StageTimes` [s]; raises :class:`ProfileError` naming the
    quantity when a stage time comes out negative or an input is out of range.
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
        """Distance, speed, acceleration (magnitudes, travel direction) after ``tau_len`` s into stage k."""
        s0, v0, a0 = state
        pos, vel, acc, _ = self._stage_kinematics(k, np.asarray(tau_len, dtype=float), s0, v0)
        return float(pos), float(vel), float(acc)

    def _stage_kinematics(self, k: int, tau: np.ndarray, s0, v0):
        """Kinematics inside stage k at local time tau (magnitudes along the travel)."""
        A, T = self.a_max, self._durations[k]
        if k in (1, 5):  # constant +-a_max
            a = A if k == 1 else -A
            return s0 + v0 * tau + 0.5 * a * tau**2, v0 + a * tau, np.full_like(tau, a), np.zeros_like(tau)
        if k == 3:  # cruise
            return s0 + v0 * tau, v0 + 0 * tau, np.zeros_like(tau), np.zeros_like(tau)
        # smoothstep stages: a = A (3x^2 - 2x^3) rising (k=0), A (1 - ...) falling (k=2),
        # -A (...) rising in magnitude (k=4), -A (1 - ...) (k=6)
        x = tau / T if T > 0 else np.ones_like(tau)
        rise = k in (0, 4)
        sgn = 1.0 if k in (0, 2) else -1.0
        S = 3 * x**2 - 2 * x**3                    # smoothstep
        I1 = T * (x**3 - 0.5 * x**4)               # integral of S dtau
        I2 = T**2 * (0.25 * x**4 - 0.1 * x**5)     # double integral of S
        dS = (6 * x - 6 * x**2) / T if T > 0 else 0 * x
        if rise:
            a, vint, sint, j = sgn * A * S, sgn * A * I1, sgn * A * I2, sgn * A * dS
        else:
            a = sgn * A * (1 - S)
            vint = sgn * A * (tau - I1)
            sint = sgn * A * (0.5 * tau**2 - I2)
            j = -sgn * A * dS
        return s0 + v0 * tau + sint, v0 + vint, a, j

    def evaluate(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Return (l [m], v [m/s], a [m/s2], jerk [m/s3]) at times ``t`` [s]."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        tl = np.clip(t - self.t_start, 0.0, self.t_total)
        k = np.clip(np.searchsorted(self._starts, tl, side="right") - 1, 0, 6)
        s = np.empty_like(tl)
        v = np.empty_like(tl)
        a = np.empty_like(tl)
        j = np.empty_like(tl)
        for stage in range(7):
            m = k == stage
            if not m.any():
                continue
            s0, v0, _ = self._stage_start[stage]
            s[m], v[m], a[m], j[m] = self._stage_kinematics(stage, tl[m] - self._starts[stage], s0, v0)
        moving = (t > self.t_start) & (t < self.t_end)
        # exact rest outside the run (removes round-off of the accumulated stages)
        s = np.where(t >= self.t_end, self.l_total, s)
        v = np.where(moving, v, 0.0)
        a = np.where(moving, a, 0.0)
        j = np.where(moving, j, 0.0)
        return self.l_start + self.sign * s, self.sign * v, self.sign * a, self.sign * j

    def __repr__(self) -> str:
        return (f"Profile(l_start={self.l_start}, l_total={self.l_total}, t_total={self.t_total}, v_max={self.v_max}, "
                f"a_max={self.a_max}, direction={self.direction!r}, t_start={self.t_start})")
