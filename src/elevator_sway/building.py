"""Building sway: the fundamental cantilever mode and roof-motion signals (MODEL.md §7).

The building is an excitation only (it is not loaded back by the elevator).
Its roof displacement Y(t) moves the sheave by psi(H) Y and bracket j of both
rails by psi(z_j) Y.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["mode_shape", "SineSway", "TabulatedSway", "SwayError"]


class SwayError(ValueError):
    """A sway signal that cannot be used (non-finite values, bad time base)."""


def mode_shape(z, H: float):
    """Cubic cantilever mode psi(z) = 1.5 (z/H)^2 - 0.5 (z/H)^3 (dimensionless; psi(H) = 1)."""
    s = np.asarray(z, dtype=float) / H
    return 1.5 * s**2 - 0.5 * s**3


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
        t = np.asarray(t, dtype=float)
        y = np.asarray(y, dtype=float)
        if t.ndim != 1 or t.size < 2 or t.shape != y.shape:
            raise SwayError("sway time series: t and y must be 1-D arrays of the same length >= 2")
        for name, arr in (("t", t), ("y", y)):
            bad = np.flatnonzero(~np.isfinite(arr))
            if bad.size:
                raise SwayError(f"sway time series: {name}[{bad[0]}] = {arr[bad[0]]} is not finite")
        if np.any(np.diff(t) <= 0):
            i = int(np.flatnonzero(np.diff(t) <= 0)[0])
            raise SwayError(f"sway time series: t must increase strictly (t[{i}] = {t[i]}, t[{i + 1}] = {t[i + 1]})")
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
