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
(:func:`crossing_fraction`), and the two parts are taken with a variable-step
form, never with a restart.

Which weight multiplies psi and phi after a change of step is a choice:
MODEL.md §9 writes r; this project uses 1/r by default (``ratio_power`` = -1,
``Parameters.zhai_ratio_power``). For psi = phi = 1/2 the uniform scheme is
Stormer-Verlet in the positions (X_{n+1} - 2 X_n + X_{n-1} = X''_n dt^2), and
the 1/r weights are the variable-step form that keeps that structure; the r
weights do not, and extrapolate the acceleration difference of a short
sub-step over the long one that follows it. Measured (tests/test_zhai.py,
tests/test_system.py): with 1/r, splitting at the contact breakpoints cuts the
impulse error of an impact oscillator several-fold and an undamped coupled run
with ~800 splits drifts 1.5 % in energy; with r, splitting makes the impact
worse and the same coupled run drifts 8.6 %. Both reduce to Zhai at r = 1.

:func:`predict`, :func:`accept_split` and :func:`fraction_done` are the compiled
primitives of the coupled solver's split loop (:func:`elevator_sway.solver.advance`);
:func:`integrate` runs the same loop with the same primitives in plain Python for
any ``accel(t, x, v)``, so the scheme's tests exercise the rules production runs.
"""
from __future__ import annotations

import functools
import math

import numpy as np
from numba import njit

__all__ = ["predict", "step_weight", "crossing_fraction", "accept_split", "fraction_done", "MAX_SPLITS",
           "stability_limit", "split_stability_limit", "integrate",
           "amplification", "split_pattern_growth"]


@njit(cache=True, inline='always')
def step_weight(dt, dt_prev, ratio_power):
    """The weight w that multiplies psi and phi in :func:`predict`: (dt / dt_prev) ** ratio_power (+1 or -1)."""
    return dt / dt_prev if ratio_power > 0 else dt_prev / dt


@njit(cache=True, fastmath=True)
def predict(X, V, A, A_prev, dt, r, psi, phi, X_out, V_out):
    """Displacements and velocities one step of length ``dt`` ahead.

    ``r`` is the step weight of :func:`step_weight` (the step ratio in MODEL.md's form).
    """
    cx_now = (0.5 + psi * r) * dt * dt
    cx_old = psi * r * dt * dt
    cv_now = (1.0 + phi * r) * dt
    cv_old = phi * r * dt
    for i in range(X.size):
        X_out[i] = X[i] + V[i] * dt + cx_now * A[i] - cx_old * A_prev[i]
        V_out[i] = V[i] + cv_now * A[i] - cv_old * A_prev[i]


MAX_SPLITS = 4
"""Splits of one step at most: a step that meets more breakpoints takes its rest whole."""


@njit(cache=True, inline='always')
def accept_split(alpha, h, dt, n_split, split_min):
    """True if a (sub)step of length ``h`` [s] of the step ``dt`` [s] is split at the crossing fraction ``alpha``:
    a crossing inside it, fewer than :data:`MAX_SPLITS` splits of this step so far, and both parts longer than
    ``split_min`` dt."""
    return alpha < 1.0 and n_split < MAX_SPLITS and alpha * h > split_min * dt and (1.0 - alpha) * h > split_min * dt


@njit(cache=True, inline='always')
def fraction_done(done, h, dt):
    """The fraction of the step ``dt`` taken after a further (sub)step ``h`` [s] (1 within 1e-12)."""
    done += h / dt
    return 1.0 if done > 1.0 - 1e-12 else done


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


def _step_matrix(omega_dt: float, h: float, h_prev: float, psi: float, phi: float, ratio_power: float) -> np.ndarray:
    """One (variable) step on x'' = -w^2 x in units of the nominal step: (x, v, a_prev) -> (x', v', a)."""
    w2 = omega_dt**2
    r = (h / h_prev) ** ratio_power
    M = np.zeros((3, 3))
    for j, (x, v, ap) in enumerate(np.eye(3)):
        a = -w2 * x
        M[:, j] = (x + v * h + (0.5 + psi * r) * a * h * h - psi * r * ap * h * h,
                   v + (1 + phi * r) * a * h - phi * r * ap * h, a)
    return M


def split_pattern_growth(omega_dt: float, alpha: float, full_steps: int, psi: float = 0.5, phi: float = 0.5,
                         ratio_power: float = -1.0) -> float:
    """Growth per step of a mode when every (full_steps + 1)-th step is split at fraction ``alpha``.

    Spectral radius of the repeating pattern's map, per step; 1 means neutral,
    above 1 the mode grows. This is the worst case that a run with many
    breakpoint splits can meet.
    """
    P = np.eye(3)
    h_prev = 1.0
    for h in [alpha, 1.0 - alpha] + [1.0] * full_steps:
        P = _step_matrix(omega_dt, h, h_prev, psi, phi, ratio_power) @ P
        h_prev = h
    return float(np.max(np.abs(np.linalg.eigvals(P)))) ** (1.0 / (full_steps + 2))


SPLIT_GROWTH_TOLERANCE = 1e-2
"""Growth per step that a worst-case periodic split pattern may give a mode within the split-safe limit."""


SPLIT_LIMITS = {(0.5, 0.5, -1.0): 0.98, (0.5, 0.5, 1.0): 0.30}
"""w dt limits of :func:`_split_limit_scan` for the usual settings (the scan takes a second; a test re-runs it)."""


def _split_limit(psi: float, phi: float, ratio_power: float) -> float:
    known = SPLIT_LIMITS.get((psi, phi, ratio_power))
    return known if known is not None else _split_limit_scan(psi, phi, ratio_power)


@functools.lru_cache(maxsize=32)
def _split_limit_scan(psi: float, phi: float, ratio_power: float) -> float:
    alphas = np.linspace(0.05, 0.95, 19)
    patterns = (0, 1, 2, 3, 5)
    uniform = stability_limit(1.0, 0.0, psi, phi)
    wdt = 0.0
    while wdt < uniform:
        nxt = wdt + 0.01
        worst = max(split_pattern_growth(nxt, a, k, psi, phi, ratio_power) for a in alphas for k in patterns)
        if worst > 1.0 + SPLIT_GROWTH_TOLERANCE:
            break
        wdt = nxt
    return wdt


def split_stability_limit(omega_max: float, psi: float = 0.5, phi: float = 0.5, ratio_power: float = -1.0) -> float:
    """Largest dt [s] for which no split pattern grows a mode of ``omega_max`` [rad/s] by more than 1 % per step.

    A run with many breakpoint splits changes the step length again and again;
    a split that repeats with the right period pumps a mode (a parametric
    resonance of the step sequence) even below the uniform limit 2/w. This
    scans split fractions 0.05 ... 0.95 with a split every 2nd to 7th step and
    returns the largest w dt below which the worst pattern grows a mode by at
    most :data:`SPLIT_GROWTH_TOLERANCE` per step (undamped). For psi = phi = 1/2
    with the 1/r weights this is w dt = 0.98, about half the uniform limit;
    with MODEL.md's r weights it is 0.30 (:data:`SPLIT_LIMITS`, re-scanned by a test).
    """
    kappa = _split_limit(float(psi), float(phi), float(ratio_power))
    return kappa / omega_max if omega_max > 0 else math.inf


def integrate(accel, x0, v0, t_end: float, dt: float, psi: float = 0.5, phi: float = 0.5,
              breakpoints=None, split_min: float = 0.05, ratio_power: float = -1.0):
    """Integrate x'' = accel(t, x, v) from rest state (x0, v0) at t = 0 to ``t_end`` with steps ``dt``.

    ``breakpoints`` is an optional function g(x) -> array whose sign changes
    mark force-law breakpoints (threshold 0); a step across one is split.
    ``ratio_power`` selects the variable-step weights (-1: 1/r, the default; +1: r, MODEL.md §9).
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
        # the split loop of elevator_sway.solver.advance, with the same rules (accept_split, fraction_done)
        done = 0.0
        n_split = 0
        while done < 1.0:
            h = (1.0 - done) * dt
            predict(x, v, a, a_prev, h, step_weight(h, dt_prev, ratio_power), psi, phi, xn, vn)
            if breakpoints is not None:
                g0, g1 = np.atleast_1d(breakpoints(x)), np.atleast_1d(breakpoints(xn))
                alpha = min([crossing_fraction(p, q, 0.0) for p, q in zip(g0, g1)] + [1.0])
                if accept_split(alpha, h, dt, n_split, split_min):
                    h = alpha * h
                    predict(x, v, a, a_prev, h, step_weight(h, dt_prev, ratio_power), psi, phi, xn, vn)
                    n_split += 1
            an = np.asarray(accel(t + h, xn, vn), dtype=float)
            a_prev, a = a, an
            x, v = xn.copy(), vn.copy()
            dt_prev = h
            t += h
            done = fraction_done(done, h, dt)
        t = (k + 1) * dt
        ts.append(t)
        xs.append(x.copy())
        vs.append(v.copy())
    return np.array(ts), np.array(xs), np.array(vs)
