"""Traction rope: an axially moving string of time-varying length (MODEL.md §3).

Lateral displacement u(x, t), x measured down from the sheave, 0 < x < l(t):

    rho (u_tt + 2 v u_xt + v^2 u_xx + a u_x) - d/dx (T u_x) + c (u_t + v u_x) = 0
    T(x, t) = [m_car + rho (l - x)] (g - a),  u(0, t) = w0(t),  u(l, t) = y_T(t)

With xi = x / l(t) and q(xi, t) = u(x, t) the domain is fixed, [0, 1]:

    rho [ q_tt + (2 v (1-xi)/l) q_xit + (v^2 (1-xi)^2/l^2) q_xixi + ((1-xi)/l)(a - 2 v^2/l) q_xi ]
      - [ T q_xixi - rho l (g - a) q_xi ] / l^2 + c [ q_t + (v (1-xi)/l) q_xi ] = 0

discretised by central differences on xi_i = i/N. The pair
T_i q_xixi - rho l (g - a) q_xi is, exactly, the difference of the link
tensions T_{i+1/2} (q_{i+1} - q_i) - T_{i-1/2} (q_i - q_{i-1}) over h^2, so at
rest the discrete rope is a symmetric (conservative) chain of links; its last
link pulls the car with its own (mid-link) tension **[choice: T(1 - h/2)
instead of T(1), a 0.1 % difference that keeps the rope-car coupling
conservative]**.

``rho`` here is the equivalent rope, n_ropes * rho_rope.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .inputs import INPUT_OK, INPUTS, first_broken_input, input_error, input_limits

__all__ = ["transformed_coefficients", "rope_accelerations", "rope_force_on_car",
           "critical_speed", "string_frequencies", "rope_length_bounds_check"]


def transformed_coefficients(xi, l, v, a, m_car, rho, g, c):
    """Coefficients of the transformed rope equation, solved for q_tt (MODEL.md §3).

    Returns a dict of arrays: q_tt = C_xixi q_xixi + C_xi q_xi + C_xit q_xit + C_t q_t.
    These are the formulas that :func:`rope_accelerations` discretises.
    """
    s = 1.0 - np.asarray(xi, dtype=float)
    T = (m_car + rho * l * s) * (g - a)
    return {
        "C_xixi": T / (rho * l * l) - v * v * s * s / (l * l),
        "C_xi": -(s / l) * (a - 2.0 * v * v / l) - (g - a) / l - c * v * s / (rho * l),
        "C_xit": -2.0 * v * s / l,
        "C_t": -c / rho + 0.0 * s,
    }


@njit(cache=True, fastmath=True, inline='always')
def rope_accelerations(X, V, n_seg, q0, q0d, qN, qNd, l, v, a, rho, m_car, g, c, out):
    """Accelerations of the interior rope nodes q_1 ... q_{N-1} [m/s2] into out[0 : N-1].

    X, V hold q_1 ... q_{N-1} and their rates at indices 0 ... N-2; q0, qN (and
    their rates q0d, qNd) are the sheave and hitch boundary values [m, m/s].
    """
    h = 1.0 / n_seg
    inv_l = 1.0 / l
    ga = g - a
    # q_tt = C_xixi q_xixi + C_xi q_xi + C_xit q_xit + C_t q_t  (transformed_coefficients), with s = 1 - xi:
    #   C_xixi = (m_car + rho l s)(g - a) / (rho l^2) - v^2 s^2 / l^2     = k0 + k1 s - k2 s^2
    #   C_xi   = -(s / l)(a - 2 v^2 / l) - (g - a) / l - c v s / (rho l) = d0 + d1 s
    #   C_xit  = -2 v s / l                                               = e1 s
    k0 = m_car * ga / (rho * l * l)
    k1 = ga * inv_l
    k2 = v * v * inv_l * inv_l
    d0 = -ga * inv_l
    d1 = -inv_l * (a - 2.0 * v * v * inv_l) - c * v / (rho * l)
    e1 = -2.0 * v * inv_l
    c_t = c / rho
    inv_h2 = 1.0 / (h * h)
    inv_2h = 0.5 / h
    last = n_seg - 2  # index of q_{N-1} in X
    # end nodes (their neighbours are the boundary values), then a branch-free interior loop
    out[0] = _node(1.0 - h, q0, X[0], X[1] if last > 0 else qN, q0d, V[1] if last > 0 else qNd, V[0],
                   k0, k1, k2, d0, d1, e1, c_t, inv_h2, inv_2h)
    if last > 0:
        out[last] = _node(h, X[last - 1], X[last], qN, V[last - 1], qNd, V[last],
                          k0, k1, k2, d0, d1, e1, c_t, inv_h2, inv_2h)
    # interior nodes i = 2 ... N-2 through shifted views (0-based loops the compiler vectorises)
    Xm, Xc, Xp = X[0:last - 1], X[1:last], X[2:last + 1]
    Vm, Vc, Vp = V[0:last - 1], V[1:last], V[2:last + 1]
    oc = out[1:last]
    for j in range(last - 1):  # node i = j + 2, s = 1 - xi_i
        s = 1.0 - (j + 2) * h
        oc[j] = _node(s, Xm[j], Xc[j], Xp[j], Vm[j], Vp[j], Vc[j], k0, k1, k2, d0, d1, e1, c_t, inv_h2, inv_2h)


@njit(cache=True, fastmath=True, inline='always')
def _node(s, qm, qi, qp, qdm, qdp, qdi, k0, k1, k2, d0, d1, e1, c_t, inv_h2, inv_2h):
    """q_tt at one node from its neighbours (central differences in xi)."""
    q_xixi = (qp - 2.0 * qi + qm) * inv_h2
    q_xi = (qp - qm) * inv_2h
    q_xit = (qdp - qdm) * inv_2h
    return (k0 + k1 * s - k2 * s * s) * q_xixi + (d0 + d1 * s) * q_xi + e1 * s * q_xit - c_t * qdi


@njit(cache=True, inline='always')
def rope_force_on_car(q_last, qN, n_seg, l, a, rho, m_car, g):
    """Lateral pull of the last rope link on the car hitch [N]: -T(1 - h/2) (q_N - q_{N-1}) / (l h)."""
    h = 1.0 / n_seg
    T_link = (m_car + rho * l * 0.5 * h) * (g - a)
    return -T_link * (qN - q_last) / (l * h)


def critical_speed(l: float, a: float, m_car: float, rho: float, g: float) -> float:
    """Axial speed at which the rope stops being subcritical, sqrt(T(0) / rho) [m/s].

    T - rho v^2 (1 - xi)^2 > 0 is tightest at the sheave (xi = 0), MODEL.md §3.
    """
    return math.sqrt((m_car + rho * l) * (g - a) / rho)


def string_frequencies(l: float, m_car: float, rho: float, g: float, n: int = 3) -> np.ndarray:
    """Exact natural frequencies [Hz] of a fixed-fixed string with tension (m_car + rho (l - x)) g.

    Independent of the discretisation: with s = m_car/rho + l - x, the mode is
    J0(2 w sqrt(s/g)) and Y0(2 w sqrt(s/g)) combined to vanish at both ends, so w
    solves J0(a0) Y0(a1) - J0(a1) Y0(a0) = 0 with a = 2 w sqrt(s/g) at s0 = m_car/rho
    (car) and s1 = s0 + l (sheave).
    """
    from scipy import optimize, special  # (a reference only: the model itself needs no scipy)

    s0 = m_car / rho
    s1 = s0 + l

    def det(w):
        a0, a1 = 2 * w * math.sqrt(s0 / g), 2 * w * math.sqrt(s1 / g)
        return special.j0(a0) * special.y0(a1) - special.j0(a1) * special.y0(a0)

    # WKB estimate of the spacing: w_k ~ k pi / integral(dx / c(x))
    travel = 2 * (math.sqrt(s1) - math.sqrt(s0)) / math.sqrt(g)  # integral of dx / sqrt(T / rho)
    dw = math.pi / travel
    roots = []
    w = 0.05 * dw
    while len(roots) < n:
        if w > (n + 2) * dw * 4:
            raise RuntimeError(f"string_frequencies: found only {len(roots)} of {n} roots")
        w_next = w + 0.05 * dw
        if det(w) * det(w_next) < 0:
            roots.append(optimize.brentq(det, w, w_next, xtol=1e-14))
        w = w_next
    return np.array(roots) / (2 * math.pi)


def rope_length_bounds_check(l, params) -> None:
    """Raise :class:`~elevator_sway.inputs.InputError` (a ValueError) naming ``drive.l`` if any rope length [m]
    is not finite or lies outside the hoistway (the rule of :mod:`elevator_sway.inputs`)."""
    arr = np.atleast_1d(np.asarray(l, dtype=float)).ravel()
    rows = np.zeros((arr.size, len(INPUTS)))
    rows[:, INPUTS.index("drive.l")] = arr
    i, rule, column = first_broken_input(rows, *input_limits(params))
    if rule != INPUT_OK:
        raise input_error(rule, column, rows[i], params)
