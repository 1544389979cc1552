"""Roller guide shoe: piecewise-linear contact with pre-load, lift-off and retainer plate (MODEL.md §4).

Approach Delta of a shoe toward its rail (positive = roller compressed further):

    F(Delta) = 0                                  Delta <= -delta0        (lift-off, point A1)
    F(Delta) = f0 + k_e Delta                     -delta0 < Delta <= d0
    F(Delta) = f0 + k_e Delta + k_cr (Delta - d0) Delta > d0              (plate on the rail, point A)

P = k_cr max(Delta - d0, 0) is the retainer-plate force, s = d0 - Delta the
plate gap (contact when s <= 0).

With residual rail flexibility (rail.py) the rail under the shoe gives way by
R F more than its kept modes say, so the approach Delta solves
Delta + R F(Delta) = Delta_m, where Delta_m is the approach computed from the
kept modes. F is monotone, so the solution is unique and, the law being
piecewise linear, is found in closed form (:func:`solve_approach`). Its
breakpoints in Delta_m are -delta0 and d0 + R (f0 + k_e d0)
(:func:`breakpoints_modal`).
"""
from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["contact_force", "plate_force", "plate_gap", "solve_approach", "solve_pair", "breakpoints_modal",
           "shoe_potential", "force_law", "PAIR_ITERATIONS"]

PAIR_ITERATIONS = 8
"""Branch updates of :func:`solve_pair` at most (one or two in practice)."""


@njit(cache=True)
def contact_force(delta, f0, k_e, k_cr, delta0, d0):
    """Compressive roller force F(Delta) on the rail face [N] (never negative)."""
    if delta <= -delta0:
        return 0.0
    force = f0 + k_e * delta
    if delta > d0:
        force += k_cr * (delta - d0)
    return force


@njit(cache=True, inline='always')
def plate_force(delta, k_cr, d0):
    """Retainer-plate contact force P = k_cr max(Delta - d0, 0) [N]."""
    return k_cr * (delta - d0) if delta > d0 else 0.0


@njit(cache=True)
def plate_gap(delta, d0):
    """Plate-to-rail relative displacement s = d0 - Delta [m] (contact when s <= 0)."""
    return d0 - delta


@njit(cache=True, inline='always')
def breakpoints_modal(R, f0, k_e, delta0, d0):
    """Lift-off and plate-contact thresholds expressed in the modal approach Delta_m [m]."""
    return -delta0, d0 + R * (f0 + k_e * d0)


@njit(cache=True, inline='always')
def solve_approach(delta_m, R, f0, k_e, k_cr, delta0, d0):
    """Solve Delta + R F(Delta) = Delta_m; returns (Delta [m], F [N]).

    R >= 0 is the residual rail flexibility under the shoe [m/N]; R = 0 gives Delta = Delta_m.
    """
    lift, plate = breakpoints_modal(R, f0, k_e, delta0, d0)
    if delta_m <= lift:
        return delta_m, 0.0
    if delta_m <= plate:
        delta = (delta_m - R * f0) / (1.0 + R * k_e)
        return delta, f0 + k_e * delta
    delta = (delta_m - R * (f0 - k_cr * d0)) / (1.0 + R * (k_e + k_cr))
    return delta, f0 + k_e * delta + k_cr * (delta - d0)


@njit(cache=True, inline='always')
def _branch_law(delta, f0, k_e, k_cr, delta0, d0):
    """(offset c, slope k) of the force-law branch that contains Delta: F = c + k Delta."""
    if delta <= -delta0:
        return 0.0, 0.0
    if delta <= d0:
        return f0, k_e
    return f0 - k_cr * d0, k_e + k_cr


@njit(cache=True, inline='always')
def solve_pair(dm1, dm2, R11, R12, R22, f0, k_e, k_cr, delta0, d0, max_iterations=PAIR_ITERATIONS):
    """Solve the two shoes of one rail together: Delta + R F(Delta) = Delta_m with the 2x2 residual flexibility R.

    R = [[R11, R12], [R12, R22]] [m/N] couples the upper and lower shoe through
    the dropped rail modes. The law is monotone and R positive semidefinite, so
    the solution is unique; starting from the uncoupled solution, the branch
    pair is updated until it is consistent (one or two passes in practice), at
    most ``max_iterations`` times.
    Returns (Delta1, F1, Delta2, F2, converged) [m, N, m, N, bool]: converged is
    False if the last update still changed a branch (the result is then the
    last iterate, not the solution).
    """
    d1, F1 = solve_approach(dm1, R11, f0, k_e, k_cr, delta0, d0)
    d2, F2 = solve_approach(dm2, R22, f0, k_e, k_cr, delta0, d0)
    if R12 == 0.0:
        return d1, F1, d2, F2, True
    c1, k1 = _branch_law(d1, f0, k_e, k_cr, delta0, d0)
    c2, k2 = _branch_law(d2, f0, k_e, k_cr, delta0, d0)
    converged = False
    for _ in range(max_iterations):
        # (I + R K) Delta = Delta_m - R c
        a11, a12 = 1.0 + R11 * k1, R12 * k2
        a21, a22 = R12 * k1, 1.0 + R22 * k2
        b1 = dm1 - R11 * c1 - R12 * c2
        b2 = dm2 - R12 * c1 - R22 * c2
        det = a11 * a22 - a12 * a21
        d1 = (b1 * a22 - a12 * b2) / det
        d2 = (a11 * b2 - a21 * b1) / det
        n1, m1 = _branch_law(d1, f0, k_e, k_cr, delta0, d0)
        n2, m2 = _branch_law(d2, f0, k_e, k_cr, delta0, d0)
        if m1 == k1 and m2 == k2:
            converged = True
            break
        c1, k1, c2, k2 = n1, m1, n2, m2
    return d1, c1 + k1 * d1, d2, c2 + k2 * d2, converged


@njit(cache=True)
def shoe_potential(delta, force, R, k_e, k_cr, delta0, d0):
    """Elastic energy of a shoe and of the rail's residual flexibility under it [J].

    integral of F dDelta from lift-off (0.5 k_e (Delta + delta0)^2 + 0.5 k_cr (Delta - d0)^2 beyond d0)
    plus 0.5 R F^2 (the cross term of two coupled shoes is added by the caller).
    """
    if delta <= -delta0:
        return 0.0
    energy = 0.5 * k_e * (delta + delta0) ** 2
    if delta > d0:
        energy += 0.5 * k_cr * (delta - d0) ** 2
    return energy + 0.5 * R * force * force


def force_law(delta, params) -> np.ndarray:
    """Vectorised F(Delta) [N] for the shoe of ``params`` (Delta in m)."""
    d = np.asarray(delta, dtype=float)
    f = np.where(d > -params.delta0, params.f0 + params.k_e * d, 0.0)
    return f + np.where(d > params.d0, params.k_cr * (d - params.d0), 0.0)
