"""Building sway: the fundamental cantilever mode and roof-motion signals (MODEL.md §7).

The building is an excitation only (it is not loaded back by the elevator).
Its roof displacement Y(t) moves the sheave by psi(H) Y and bracket j of both
rails by psi(z_j) Y.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["mode_shape", "SineSway", "TabulatedSway", "ModalSway", "SwayError", "CUBIC_PARTICIPATION",
           "oscillator_propagator"]

CUBIC_PARTICIPATION = 0.375 / 0.2357142857142857
"""Participation factor of the cubic cantilever shape psi = 1.5 s^2 - 0.5 s^3 with uniform mass:
integral(psi) / integral(psi^2) over s = z / H in [0, 1] = 0.375 / 0.23571 = 1.591 (dimensionless)."""


class SwayError(ValueError):
    """A sway signal that cannot be used (non-finite values, bad time base)."""


def mode_shape(z, H: float):
    """Cubic cantilever mode psi(z) = 1.5 (z/H)^2 - 0.5 (z/H)^3 (dimensionless; psi(H) = 1)."""
    s = np.asarray(z, dtype=float) / H
    return 1.5 * s**2 - 0.5 * s**3


def _checked_series(what: str, t, name: str, values) -> tuple[np.ndarray, np.ndarray]:
    """(t, values) as float arrays, or SwayError naming ``what`` and the sample: 1-D, same length >= 2, finite,
    t strictly increasing."""
    t, values = np.asarray(t, dtype=float), np.asarray(values, dtype=float)
    if t.ndim != 1 or t.size < 2 or t.shape != values.shape:
        raise SwayError(f"{what}: t and {name} must be 1-D arrays of the same length >= 2")
    for label, arr in (("t", t), (name, values)):
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            raise SwayError(f"{what}: {label}[{bad[0]}] = {arr[bad[0]]} is not finite")
    if np.any(np.diff(t) <= 0):
        i = int(np.flatnonzero(np.diff(t) <= 0)[0])
        raise SwayError(f"{what}: t must increase strictly (t[{i}] = {t[i]}, t[{i + 1}] = {t[i + 1]})")
    return t, values


class SineSway:
    """The paper's roof sway Y(t) = A sin(2 pi t / T1) from t = t_start on (zero before).

    ``evaluate(t)`` returns (Y [m], dY/dt [m/s]).
    """

    def __init__(self, amplitude: float, period: float, t_start: float = 0.0) -> None:
        if not (math.isfinite(amplitude) and amplitude >= 0):
            raise SwayError(f"A_roof = {amplitude!r} must be a finite number >= 0 [m]")
        if not (math.isfinite(period) and period > 0):
            raise SwayError(f"T1 = {period!r} must be a finite number > 0 [s]")
        self.amplitude, self.period, self.t_start = float(amplitude), float(period), float(t_start)

    def evaluate(self, t) -> tuple[np.ndarray, np.ndarray]:
        t = np.asarray(t, dtype=float)
        w = 2 * math.pi / self.period
        tau = t - self.t_start
        on = tau >= 0
        return (np.where(on, self.amplitude * np.sin(w * tau), 0.0),
                np.where(on, self.amplitude * w * np.cos(w * tau), 0.0))

    def __repr__(self) -> str:
        return f"SineSway(amplitude={self.amplitude}, period={self.period}, t_start={self.t_start})"


class TabulatedSway:
    """Roof sway from a recorded time series (linear interpolation; held at the ends).

    Parameters
    ----------
    t : array of float
        Strictly increasing sample times [s].
    y : array of float
        Roof displacement at those times [m].
    v : array of float, optional
        Roof velocity [m/s]; if omitted, the derivative of the piecewise-linear
        displacement is used (the slope of each sample interval).
    """

    def __init__(self, t, y, v=None) -> None:
        t, y = _checked_series("sway time series", t, "y", y)
        if v is not None:
            v = np.asarray(v, dtype=float)
            if v.shape != t.shape:
                raise SwayError("sway time series: v must have the shape of t")
            bad = np.flatnonzero(~np.isfinite(v))
            if bad.size:
                raise SwayError(f"sway time series: v[{bad[0]}] = {v[bad[0]]} is not finite")
        self.t, self.y, self.v = t, y, v

    def evaluate(self, t) -> tuple[np.ndarray, np.ndarray]:
        t = np.asarray(t, dtype=float)
        y = np.interp(t, self.t, self.y)
        if self.v is not None:
            return y, np.interp(t, self.t, self.v)
        slope = np.diff(self.y) / np.diff(self.t)
        k = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, slope.size - 1)
        inside = (t >= self.t[0]) & (t <= self.t[-1])
        return y, np.where(inside, slope[k], 0.0)


def oscillator_propagator(omega: float, zeta: float, h: float) -> tuple[float, float, float, float, float, float]:
    """Exact step over h [s] of q'' + 2 zeta w q' + w^2 q = f with f held (w = ``omega`` [rad/s], 0 <= zeta < 1):
    (q, q')(t + h) = Phi (q, q')(t) + Gamma f. Returns (Phi11, Phi12 [s], Phi21 [1/s], Phi22, Gamma1 [s2],
    Gamma2 [s]): the closed form of the matrix exponential of x' = A x + (0, 1) f, A = [[0, 1], [-w^2, -2 zeta w]],
    Gamma = A^-1 (Phi - I) (0, 1)."""
    w, z = omega, zeta
    wd = w * math.sqrt(1.0 - z * z)
    k, e, c, s = z * w / wd, math.exp(-z * w * h), math.cos(wd * h), math.sin(wd * h)
    p11, p12 = e * (c + k * s), e * s / wd
    p21, p22 = -e * w * w / wd * s, e * (c - k * s)
    # Gamma = (int_0^h Phi_12, int_0^h Phi_22) = ((1 - Phi_11) / w^2, Phi_12); 1 - Phi_11 from exp - 1 and
    # cos - 1 (expm1, sin^2), not from Phi_11 itself: its first-order terms still cancel, so its relative error
    # grows as h shrinks (5e-13 at h = 1e-5 s, 1e-14 at 1e-3 s and above; checked against expm and mpmath)
    em1, cm1 = math.expm1(-z * w * h), -2.0 * math.sin(0.5 * wd * h) ** 2
    one_minus_p11 = -(cm1 + k * s + em1 * (1.0 + cm1 + k * s))
    return p11, p12, p21, p22, one_minus_p11 / (w * w), p12


class ModalSway:
    """Roof sway of the building's fundamental mode driven by a ground acceleration record (an earthquake).

    The roof displacement q relative to the ground obeys q'' + 2 zeta w q' + w^2 q = -participation a_g,
    w = 2 pi / T1, from rest at t[0]; a_g is held over each sample interval (as the BuildingSway FMU holds
    ground.a over a communication step) and each interval is stepped exactly
    (:func:`oscillator_propagator`). ``evaluate(t)`` returns (q [m], q' [m/s]); before t[0] the roof is at
    rest, after the last sample its acceleration is held.

    Parameters
    ----------
    t : array of float
        Strictly increasing sample times [s].
    ground_a : array of float
        Ground acceleration at those times [m/s2].
    T1 : float
        Period of the fundamental mode [s].
    zeta : float
        Damping ratio of the mode, in [0, 1).
    participation : float
        Modal participation factor (default: the cubic shape's, :data:`CUBIC_PARTICIPATION`).
    """

    def __init__(self, t, ground_a, T1: float = 4.0, zeta: float = 0.02,
                 participation: float = CUBIC_PARTICIPATION) -> None:
        t, a = _checked_series("ground acceleration record", t, "ground_a", ground_a)
        if not (math.isfinite(T1) and T1 > 0):
            raise SwayError(f"T1 = {T1!r} must be a finite number > 0 [s]")
        if not (math.isfinite(zeta) and 0 <= zeta < 1):
            raise SwayError(f"zeta = {zeta!r} must lie in [0, 1)")
        self.t, self.ground_a = t, a
        self.omega, self.zeta, self.participation = 2 * math.pi / T1, float(zeta), float(participation)
        self.forcing = -self.participation * a
        self.states = np.zeros((t.size, 2))  # (q, q') at the samples
        for i in range(t.size - 1):
            self.states[i + 1] = self._step(self.states[i], self.forcing[i], t[i + 1] - t[i])

    def _step(self, x, f, h):
        p11, p12, p21, p22, g1, g2 = oscillator_propagator(self.omega, self.zeta, h)
        return np.array([p11 * x[0] + p12 * x[1] + g1 * f, p21 * x[0] + p22 * x[1] + g2 * f])

    def evaluate(self, t) -> tuple[np.ndarray, np.ndarray]:
        t = np.asarray(t, dtype=float)
        q, v = np.zeros(t.shape), np.zeros(t.shape)
        k = np.searchsorted(self.t, t.ravel(), side="right") - 1
        for j, (i, tj) in enumerate(zip(k.tolist(), t.ravel().tolist())):
            if i < 0:
                continue
            x = self.states[i] if tj == self.t[i] else self._step(self.states[i], self.forcing[i], tj - self.t[i])
            q.flat[j], v.flat[j] = x
        return q, v

    def __repr__(self) -> str:
        return (f"ModalSway({self.t.size} samples, T1={2 * math.pi / self.omega:g}, zeta={self.zeta}, "
                f"participation={self.participation:g})")
