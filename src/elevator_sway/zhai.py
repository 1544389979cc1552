"""The modified Zhai explicit two-step method (MODEL.md §9). Knows nothing of elevators.

For M X'' = F(t, X, X') with diagonal M, a step of length dt_n after a step
of length dt_{n-1} (r = dt_n / dt_{n-1}) is

    X_{n+1} = X_n + X'_n dt_n + (1/2 + psi r) X''_n dt_n^2 - psi r X''_{n-1} dt_n^2
    X'_{n+1} = X'_n + (1 + phi r) X''_n dt_n - phi r X''_{n-1} dt_n
    X''_{n+1} = M^-1 F(t_{n+1}, X_{n+1}, X'_{n+1})

(the variable-step form reduces to Zhai's uniform scheme at r = 1 and keeps
second order for psi = phi = 1/2). Starting with X''_{-1} = X''_0 gives the
one-step start (psi = phi = 0). A step that carries a piecewise-linear force
across a breakpoint is split at the linearly interpolated crossing
(:func:`crossing_fraction`), and the two parts are taken with this same
variable-step form, never with a restart.

:func:`predict` is the compiled primitive the coupled solver uses;
:func:`integrate` is a plain-Python driver for any ``accel(t, x, v)``, used to
test the scheme itself.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["predict", "crossing_fraction", "stability_limit", "integrate", "amplification"]


@njit(cache=True, fastmath=True)
def predict(X, V, A, A_prev, dt, r, psi, phi, X_out, V_out):
    """Displacements and velocities one step of length ``dt`` ahead (r = dt / previous dt)."""
    cx_now = (0.5 + psi * r) * dt * dt
    cx_old = psi * r * dt * dt
    cv_now = (1.0 + phi * r) * dt
    cv_old = phi * r * dt
    for i in range(X.size):
        X_out[i] = X[i] + V[i] * dt + cx_now * A[i] - cx_old * A_prev[i]
        V_out[i] = V[i] + cv_now * A[i] - cv_old * A_prev[i]


@njit(cache=True)
def crossing_fraction(g_old, g_new, threshold):
    """Fraction in (0, 1) of a step at which g crosses ``threshold`` (linear interpolation), else 1."""
    if (g_old - threshold) * (g_new - threshold) < 0.0:
        return (threshold - g_old) / (g_new - g_old)
    return 1.0


def amplification(omega_dt: float, zeta: float = 0.0, psi: float = 0.5, phi: float = 0.5) -> float:
    """Spectral radius of one uniform Zhai step on x'' + 2 zeta w x' + w^2 x = 0 (w dt = ``omega_dt``)."""
    w2 = omega_dt**2
    c = 2 * zeta * omega_dt
    # state (x_n, v_n dt, a_{n-1} dt^2); a_n dt^2 = -w2 x_n - c v_n dt
    def acc(x, vd):
        return -w2 * x - c * vd
    T = np.zeros((3, 3))
    for j, e in enumerate(np.eye(3)):
        x, vd, ap = e
        a = acc(x, vd)
        x1 = x + vd + (0.5 + psi) * a - psi * ap
        v1 = vd + (1 + phi) * a - phi * ap
        T[:, j] = (x1, v1, a)
    return float(np.max(np.abs(np.linalg.eigvals(T))))


def stability_limit(omega_max: float, zeta: float = 0.0, psi: float = 0.5, phi: float = 0.5) -> float:
    """Largest stable dt [s] for a mode of circular frequency ``omega_max`` [rad/s] and damping ``zeta``.

    Found by bisection on the spectral radius of the scheme's amplification
    matrix (2 / omega undamped for psi = phi = 1/2, less with damping).
    """
    lo, hi = 0.0, 4.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if amplification(mid, zeta, psi, phi) <= 1.0 + 1e-9:
            lo = mid
        else:
            hi = mid
    return lo / omega_max if omega_max > 0 else math.inf


def integrate(accel, x0, v0, t_end: float, dt: float, psi: float = 0.5, phi: float = 0.5,
              breakpoints=None, split_min: float = 0.05):
    """Integrate x'' = accel(t, x, v) from rest state (x0, v0) at t = 0 to ``t_end`` with steps ``dt``.

    ``breakpoints`` is an optional function g(x) -> array whose sign changes
    mark force-law breakpoints (threshold 0); a step across one is split.
    Returns (t, x, v) arrays sampled at every full step (SI units of the caller).
    """
    x = np.array(x0, dtype=float, ndmin=1)
    v = np.array(v0, dtype=float, ndmin=1)
    a = np.asarray(accel(0.0, x, v), dtype=float)
    a_prev = a.copy()
    dt_prev = dt
    n = int(round(t_end / dt))
    ts, xs, vs = [0.0], [x.copy()], [v.copy()]
    xn, vn = np.empty_like(x), np.empty_like(v)
    t = 0.0
    for k in range(n):
        remaining = dt
        while remaining > 0:
            h = remaining
            predict(x, v, a, a_prev, h, h / dt_prev, psi, phi, xn, vn)
            if breakpoints is not None:
                g0, g1 = np.atleast_1d(breakpoints(x)), np.atleast_1d(breakpoints(xn))
                alpha = min([crossing_fraction(p, q, 0.0) for p, q in zip(g0, g1)] + [1.0])
                if split_min * dt < alpha * h < h - split_min * dt:
                    h = alpha * h
                    predict(x, v, a, a_prev, h, h / dt_prev, psi, phi, xn, vn)
            an = np.asarray(accel(t + h, xn, vn), dtype=float)
            a_prev, a = a, an
            x, v = xn.copy(), vn.copy()
            dt_prev = h
            t += h
            remaining -= h
            if remaining < 1e-12 * dt:
                remaining = 0.0
        t = (k + 1) * dt
        ts.append(t)
        xs.append(x.copy())
        vs.append(v.copy())
    return np.array(ts), np.array(xs), np.array(vs)
