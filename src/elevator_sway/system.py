"""Assembly of the coupled rope-car-shoe-rail system (MODEL.md §1-§7).

State vector X (and its rates V, accelerations A):

    X[0 : N-1]            rope interior nodes q_1 ... q_{N-1}          [m]
    X[N-1], X[N]          car y_c [m], theta [rad]
    X[N+1 : N+1+Nm]       left rail modal coordinates eta_L          [m sqrt(kg)]
    X[N+1+Nm : N+1+2 Nm]  right rail modal coordinates eta_R         [m sqrt(kg)]

The mass matrix is diagonal (rope rho, car m_c and J_c, mass-normalised
modes), so :func:`accelerations` returns X'' directly. It reads in the order
of the physics: sway -> sheave and rails -> shoes -> rope -> car -> rail
modes. Inputs at one instant are the vector ``inp``:

    inp = [Y_roof [m], dY_roof/dt [m/s], l [m], v [m/s], a [m/s2], F_act [N], M_act [N.m]]

Shoes are numbered 0 = UL, 1 = UR, 2 = LL, 3 = LR (upper/lower, left/right).
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from . import car, rail, rope, shoe
from .building import mode_shape
from .inputs import INPUTS
from .parameters import Parameters
from .slots import indices

__all__ = ["Model", "build_model", "with_feedback", "accelerations", "new_scratch", "Layout", "INPUTS", "SHOES",
           "static_equilibrium", "energy",
           "SHOE_FIELDS"]

SHOES = ("UL", "UR", "LL", "LR")
# columns of the per-shoe work array filled by accelerations()
SHOE_FIELDS = ("delta", "force", "force_total", "delta_modal", "lift_threshold", "plate_threshold", "plate_force",
               "residual_flexibility", "residual_cross_flexibility", "pair_unconverged")
"""pair_unconverged: 1 when the coupled solve of the shoe's rail (shoe.solve_pair) stopped unconverged."""
S_DELTA, S_FORCE, S_TOTAL, S_MODAL, S_LIFT, S_PLATE, S_P, S_R, S_RC, S_UNCONVERGED = indices(
    SHOE_FIELDS, "delta", "force", "force_total", "delta_modal", "lift_threshold", "plate_threshold", "plate_force",
    "residual_flexibility", "residual_cross_flexibility", "pair_unconverged")


class Model(NamedTuple):
    """Everything the compiled kernel needs, as plain numbers and arrays (SI units)."""

    n_seg: int
    n_modes: int
    rho: float
    m_car: float
    J_car: float
    g: float
    c_rope: float
    h_T: float
    h_B: float
    H: float
    sheave_psi: float
    f0: float
    k_e: float
    k_cr: float
    delta0: float
    d0: float
    c_sr: float
    hitch_moment: bool
    node_z: np.ndarray        # rail mesh heights [m]
    elem_lookup: np.ndarray   # element of each bucket of a uniform grid over the rail (rail.element_lookup)
    lookup_step: float        # bucket width [m]
    phi: np.ndarray           # (n_dof_rail, n_modes) mass-normalised modes
    omega2: np.ndarray        # omega_n^2 [rad2/s2]
    damping: np.ndarray       # 2 zeta omega_n [rad/s]
    bracket_forcing: np.ndarray  # b_n: modal force per metre of roof sway
    residual: np.ndarray      # (n_dof_rail, n_dof_rail) residual flexibility, zeros if off
    residual_bracket: np.ndarray  # (n_dof_rail,), zeros if off
    feedback_gain: np.ndarray  # (2, 2 n_state) active-guide state feedback [F_act; M_act] = -G [X - X_ref; V]; (0, 0) = none
    feedback_ref: np.ndarray   # (n_state,) state the feedback acts about (the static equilibrium)


class Layout(NamedTuple):
    """Index ranges of the state vector."""

    rope: slice
    car_y: int
    car_theta: int
    rail_left: slice
    rail_right: slice
    size: int


def layout(n_seg: int, n_modes: int) -> Layout:
    """The state-vector layout for N rope segments and Nm rail modes."""
    i_l = n_seg + 1
    return Layout(slice(0, n_seg - 1), n_seg - 1, n_seg, slice(i_l, i_l + n_modes),
                  slice(i_l + n_modes, i_l + 2 * n_modes), i_l + 2 * n_modes)


def build_model(params: Parameters) -> Model:
    """Assemble the kernel's :class:`Model` from ``params`` (rail modes are cached)."""
    rm = rail.rail_model(params)
    if params.rail_residual_flexibility:
        residual, bracket = rm.residual, rm.residual_bracket
    else:
        residual, bracket = np.zeros_like(rm.residual), np.zeros_like(rm.residual_bracket)
    lookup, step = rail.element_lookup(rm.node_z)
    return Model(
        n_seg=params.n_rope_segments, n_modes=rm.n_modes, rho=params.rho, m_car=params.m_car, J_car=params.J_car,
        g=params.g, c_rope=params.c_rope, h_T=params.h_T, h_B=params.h_B, H=params.H,
        sheave_psi=float(mode_shape(params.H, params.H)), f0=params.f0, k_e=params.k_e, k_cr=params.k_cr,
        delta0=params.delta0, d0=params.d0, c_sr=params.c_sr, hitch_moment=bool(params.rope_hitch_moment),
        node_z=rm.node_z, elem_lookup=lookup, lookup_step=step, phi=rm.phi, omega2=rm.omega**2,
        damping=2 * params.zeta_rail * rm.omega,
        bracket_forcing=rm.bracket_forcing, residual=residual, residual_bracket=bracket,
        feedback_gain=np.zeros((0, 0)), feedback_ref=np.zeros(0))


def with_feedback(model: Model, gain: np.ndarray, reference: np.ndarray) -> Model:
    """The model with an active-guide state feedback: actuator.F, actuator.M += -gain @ [X - reference; V].

    ``gain`` is (2, 2 n) with n the state size (rows: force [N per state unit], moment [N.m per state unit]).
    """
    n = layout(model.n_seg, model.n_modes).size
    gain = np.ascontiguousarray(gain, dtype=float)
    reference = np.ascontiguousarray(reference, dtype=float)
    if gain.shape != (2, 2 * n) or reference.shape != (n,):
        raise ValueError(f"feedback gain must be (2, {2 * n}) and reference ({n},); got {gain.shape}, {reference.shape}")
    if not (np.all(np.isfinite(gain)) and np.all(np.isfinite(reference))):
        raise ValueError("feedback gain and reference must be finite")
    return model._replace(feedback_gain=gain, feedback_ref=reference)


Z_UNSET = -1.0e30
"""Height that no shoe ever has: marks the mode-shape cache empty (not NaN: the kernel is built with fastmath)."""


Z_CACHE_SIZE = 7
"""Scratch of :func:`accelerations`: [z_up, z_low, R_uu, R_ul, R_ll, r_up, r_low] of the last shoe heights."""


@njit(cache=True)
def reset_z_cache(z_cache):
    """Empty the rail-point cache ``z_cache`` (Z_CACHE_SIZE,) of :func:`accelerations` in place."""
    for i in range(Z_CACHE_SIZE):
        z_cache[i] = 0.0
    z_cache[0] = Z_UNSET
    z_cache[1] = Z_UNSET


@njit(cache=True)
def fresh_z_cache():
    """An empty rail-point cache for :func:`accelerations` (callable from compiled code too)."""
    out = np.empty(Z_CACHE_SIZE)
    reset_z_cache(out)
    return out


@njit(cache=True)
def new_scratch(n_modes):
    """The scratch arrays :func:`accelerations` needs: (phi_up, phi_low, z_cache), for ``n_modes`` rail modes."""
    return np.empty(n_modes), np.empty(n_modes), fresh_z_cache()


@njit(cache=True, inline='always')
def _rail_at_shoes(model, z_up, z_low, phi_up, phi_low, cache):
    """Rail data at the two shoe heights, recomputed only when a height changed (a parked car never does).

    Fills phi_up, phi_low (kept mode shapes) and returns (R_uu, R_ul, R_ll, r_up, r_low): the 2x2
    residual flexibility [m/N] and the residual bracket-motion shapes [m/m].
    """
    if z_up != cache[0] or z_low != cache[1]:
        eu, u1, u2, u3, u4, r_up = _rail_point(model.node_z, model.elem_lookup, model.lookup_step, model.phi,
                                               model.residual_bracket, z_up, phi_up, cache, 0)
        el, l1, l2, l3, l4, r_low = _rail_point(model.node_z, model.elem_lookup, model.lookup_step, model.phi,
                                                model.residual_bracket, z_low, phi_low, cache, 1)
        cache[2] = _residual_between(model.residual, eu, u1, u2, u3, u4, eu, u1, u2, u3, u4)
        cache[3] = _residual_between(model.residual, eu, u1, u2, u3, u4, el, l1, l2, l3, l4)
        cache[4] = _residual_between(model.residual, el, l1, l2, l3, l4, el, l1, l2, l3, l4)
        cache[5], cache[6] = r_up, r_low
    return cache[2], cache[3], cache[4], cache[5], cache[6]


@njit(cache=True, inline='always')
def _rail_point(node_z, lookup, step, phi, residual_bracket, z, phi_out, z_cache, k):
    """Mode shapes at z into phi_out; returns (element e, Hermite weights n1..n4, residual bracket shape r(z) [m/m]).

    z_cache[k] holds the height phi_out was last evaluated at: a parked car skips the evaluation.
    Takes arrays, not the Model, so that the hot loop passes no reference-counted tuple around.
    """
    e, n1, n2, n3, n4 = rail.hermite_weights_lookup(node_z, lookup, step, z)
    if z != z_cache[k]:
        rail.modal_values(phi, e, n1, n2, n3, n4, phi_out)
        z_cache[k] = z
    rb = residual_bracket
    r = n1 * rb[2 * e] + n2 * rb[2 * e + 1] + n3 * rb[2 * e + 2] + n4 * rb[2 * e + 3]
    return e, n1, n2, n3, n4, r


@njit(cache=True, inline='always')
def _residual_between(R, ea, a1, a2, a3, a4, eb, b1, b2, b3, b4):
    """Residual flexibility between two rail points given by their elements and Hermite weights [m/N]."""
    ia, ib = 2 * ea, 2 * eb

    def row(i):  # (R b)_i over the four DOFs of element eb
        return R[ia + i, ib] * b1 + R[ia + i, ib + 1] * b2 + R[ia + i, ib + 2] * b3 + R[ia + i, ib + 3] * b4

    return a1 * row(0) + a2 * row(1) + a3 * row(2) + a4 * row(3)


def rail_point(model: Model, z: float, phi_out: np.ndarray) -> tuple[float, float]:
    """Mode shapes at z into ``phi_out``; returns (R(z, z) [m/N], r(z) [m/m]) for a :class:`Model` (Python side)."""
    e, n1, n2, n3, n4, r = _rail_point(model.node_z, model.elem_lookup, model.lookup_step, model.phi,
                                       model.residual_bracket, z, phi_out, fresh_z_cache(), 0)
    return _residual_between(model.residual, e, n1, n2, n3, n4, e, n1, n2, n3, n4), r


def residual_pair(model: Model, z1: float, z2: float) -> np.ndarray:
    """The 2x2 residual flexibility matrix between rail heights z1 and z2 [m/N]."""
    scratch, unset = np.empty(model.n_modes), fresh_z_cache()
    args = (model.node_z, model.elem_lookup, model.lookup_step, model.phi, model.residual_bracket)
    p = _rail_point(*args, z1, scratch, unset, 0)[:5]
    q = _rail_point(*args, z2, scratch, fresh_z_cache(), 0)[:5]
    R = model.residual
    r12 = _residual_between(R, *p, *q)
    return np.array([[_residual_between(R, *p, *p), r12], [r12, _residual_between(R, *q, *q)]])


@njit(cache=True, fastmath=True, inline='always')
def _rail_displacements(phi_up, phi_low, XL, XR, VL, VR):
    """Kept-mode rail displacements and rates at the shoes: sum_n phi_n(z_k) eta_n (and eta_n').

    XL, XR, VL, VR are the left and right rails' modal coordinates and rates.
    Returns (wL_up, wR_up, wL_low, wR_low, wLd_up, wRd_up, wLd_low, wRd_low) [m, m/s].
    """
    s0 = s1 = s2 = s3 = s4 = s5 = s6 = s7 = 0.0
    for n in range(XL.size):
        pu, pl = phi_up[n], phi_low[n]
        xl, xr, vl, vr = XL[n], XR[n], VL[n], VR[n]
        s0 += pu * xl
        s1 += pu * xr
        s2 += pl * xl
        s3 += pl * xr
        s4 += pu * vl
        s5 += pu * vr
        s6 += pl * vl
        s7 += pl * vr
    return s0, s1, s2, s3, s4, s5, s6, s7


@njit(cache=True, inline='always')
def _rail_shoes(dm_up, dm_low, rate_up, rate_low, R_uu, R_ul, R_ll, f0, k_e, k_cr, delta0, d0, c_sr, shoes, k_up,
                k_low):
    """Forces of the upper and lower shoe on one rail (MODEL.md §4 with the rail's residual flexibility).

    Fills shoes[k_up] and shoes[k_low]; returns their total forces (law + dashpot) [N].
    """
    d_up, F_up, d_low, F_low, converged = shoe.solve_pair(dm_up, dm_low, R_uu, R_ul, R_ll, f0, k_e, k_cr, delta0, d0)
    lift_up, plate_up = shoe.breakpoints_modal(R_uu, f0, k_e, delta0, d0)
    lift_low, plate_low = shoe.breakpoints_modal(R_ll, f0, k_e, delta0, d0)
    # thresholds in the modal approach, with the other shoe's force held at its present value
    shoes[k_up, S_LIFT] = lift_up + R_ul * F_low
    shoes[k_up, S_PLATE] = plate_up + R_ul * F_low
    shoes[k_low, S_LIFT] = lift_low + R_ul * F_up
    shoes[k_low, S_PLATE] = plate_low + R_ul * F_up
    total_up = F_up + (c_sr * rate_up if d_up > -delta0 else 0.0)
    total_low = F_low + (c_sr * rate_low if d_low > -delta0 else 0.0)
    shoes[k_up, S_DELTA], shoes[k_low, S_DELTA] = d_up, d_low
    shoes[k_up, S_FORCE], shoes[k_low, S_FORCE] = F_up, F_low
    shoes[k_up, S_TOTAL], shoes[k_low, S_TOTAL] = total_up, total_low
    shoes[k_up, S_MODAL], shoes[k_low, S_MODAL] = dm_up, dm_low
    shoes[k_up, S_P] = shoe.plate_force(d_up, k_cr, d0)
    shoes[k_low, S_P] = shoe.plate_force(d_low, k_cr, d0)
    shoes[k_up, S_R], shoes[k_low, S_R] = R_uu, R_ll
    shoes[k_up, S_RC], shoes[k_low, S_RC] = R_ul, R_ul
    shoes[k_up, S_UNCONVERGED] = shoes[k_low, S_UNCONVERGED] = 0.0 if converged else 1.0
    return total_up, total_low


@njit(cache=True, fastmath=True)
def accelerations(X, V, inp, model, phi_up, phi_low, z_cache, shoes, A):
    """Fill A = X'' of the coupled system at state (X, V) and inputs ``inp``; per-shoe data into ``shoes``.

    ``phi_up``, ``phi_low`` (n_modes) and ``z_cache`` (from :func:`fresh_z_cache`) are
    scratch that holds the rail data at the shoes between calls.
    Returns the rope's lateral pull on the car [N].
    """
    N = model.n_seg
    nm = model.n_modes
    i_y, i_th = N - 1, N
    i_l, i_r = N + 1, N + 1 + nm
    Y, Yd, l, v, a, F_act, M_act = inp[0], inp[1], inp[2], inp[3], inp[4], inp[5], inp[6]

    # sway -> sheave (MODEL.md §7)
    q0, q0d = model.sheave_psi * Y, model.sheave_psi * Yd

    # car kinematics: shoe levels and rope hitch (MODEL.md §1)
    y_c, theta = X[i_y], X[i_th]
    y_up, y_low = car.shoe_positions(y_c, theta, model.h_T, model.h_B)
    yd_up, yd_low = car.shoe_positions(V[i_y], V[i_th], model.h_T, model.h_B)
    z_up = model.H - l
    z_low = z_up - model.h_T - model.h_B

    # rails at the shoes: kept modes + static residual of the dropped ones (MODEL.md §6, rail.py)
    R_uu, R_ul, R_ll, r_up, r_low = _rail_at_shoes(model, z_up, z_low, phi_up, phi_low, z_cache)
    XL, XR, VL, VR = X[i_l:i_r], X[i_r:i_r + nm], V[i_l:i_r], V[i_r:i_r + nm]
    wL_up, wR_up, wL_low, wR_low, wLd_up, wRd_up, wLd_low, wRd_low = _rail_displacements(
        phi_up, phi_low, XL, XR, VL, VR)
    wL_up += r_up * Y
    wR_up += r_up * Y
    wL_low += r_low * Y
    wR_low += r_low * Y

    # shoes: Delta_L = w_L - y, Delta_R = y - w_R (MODEL.md §4); total force = law + dashpot
    f0, k_e, k_cr, delta0, d0, c_sr = model.f0, model.k_e, model.k_cr, model.delta0, model.d0, model.c_sr
    F_L1, F_L2 = _rail_shoes(wL_up - y_up, wL_low - y_low, wLd_up + r_up * Yd - yd_up, wLd_low + r_low * Yd - yd_low,
                             R_uu, R_ul, R_ll, f0, k_e, k_cr, delta0, d0, c_sr, shoes, 0, 2)
    F_R1, F_R2 = _rail_shoes(y_up - wR_up, y_low - wR_low, yd_up - wRd_up - r_up * Yd, yd_low - wRd_low - r_low * Yd,
                             R_uu, R_ul, R_ll, f0, k_e, k_cr, delta0, d0, c_sr, shoes, 1, 3)

    # rope (MODEL.md §3), hitch at the upper shoe level
    q_last = X[N - 2]
    rope.rope_accelerations(X, V, N, q0, q0d, y_up, yd_up, l, v, a, model.rho, model.m_car, model.g,
                            model.c_rope, A)
    F_rope = rope.rope_force_on_car(q_last, y_up, N, l, a, model.rho, model.m_car, model.g)

    # active guides: external actuator input plus an optional linear state feedback
    if model.feedback_gain.shape[0] == 2:
        G, ref = model.feedback_gain, model.feedback_ref
        n_state = ref.size
        for j in range(n_state):
            dx = X[j] - ref[j]
            F_act -= G[0, j] * dx + G[0, n_state + j] * V[j]
            M_act -= G[1, j] * dx + G[1, n_state + j] * V[j]

    # car (MODEL.md §5)
    T_hitch = model.m_car * (model.g - a)
    A[i_y], A[i_th] = car.car_accelerations(F_rope, T_hitch, theta, F_L1, F_R1, F_L2, F_R2, F_act, M_act,
                                            model.m_car, model.J_car, model.h_T, model.h_B, model.hitch_moment)

    # rail modes: brackets move psi(z_j) Y; a left shoe loads its rail by -F_L, a right shoe by +F_R (MODEL.md §6)
    # (views of the rail blocks: plain 0-based loops that the compiler vectorises)
    AL, AR = A[i_l:i_r], A[i_r:i_r + nm]
    b, c, k = model.bracket_forcing, model.damping, model.omega2
    for n in range(nm):
        common = b[n] * Y
        AL[n] = common - c[n] * VL[n] - k[n] * XL[n] - F_L1 * phi_up[n] - F_L2 * phi_low[n]
        AR[n] = common - c[n] * VR[n] - k[n] * XR[n] + F_R1 * phi_up[n] + F_R2 * phi_low[n]
    return F_rope


def static_equilibrium(params: Parameters, model: Model, l: float) -> np.ndarray:
    """State X at rest under the roller preloads with the car centred at rope length ``l`` [m].

    Each rail carries its two shoes' preload and deflects outward a little;
    the car's preloads cancel (MODEL.md §9). Solves the 2x2 linear shoe problem
    per rail with the same rail flexibility the kernel uses (kept modes plus
    the 2x2 residual flexibility of the dropped ones).
    """
    lay = layout(model.n_seg, model.n_modes)
    X = np.zeros(lay.size)
    z_up = params.H - l
    z_low = z_up - params.h_T - params.h_B
    ph = np.empty((2, model.n_modes))
    for k, z in enumerate((z_up, z_low)):
        rail_point(model, z, ph[k])
    G = (ph / model.omega2) @ ph.T + residual_pair(model, z_up, z_low)  # rail flexibility between the shoes
    # left rail: Delta = w = -G F, F = f0 + k_e Delta (rollers in their linear range)
    k_e = model.k_e
    delta = np.linalg.solve(np.eye(2) + k_e * G, -G @ np.full(2, model.f0))
    if np.any(delta < -model.delta0 - 1e-15):
        from .parameters import ParameterError

        raise ParameterError(f"f0 = {model.f0} N: the preload alone would lift a roller off its rail "
                             "(the rail is too soft for it); lower f0 or stiffen the rail")
    F = model.f0 + k_e * delta
    eta_left = -(ph.T @ F) / model.omega2
    X[lay.rail_left] = eta_left
    X[lay.rail_right] = -eta_left
    return X


def energy(X, V, inp, model: Model) -> dict[str, float]:
    """Mechanical energy of the undamped conservative part [J] (rope, car, rails, shoes).

    Meaningful for a parked car (v = a = 0) without sway; used to test that the
    discrete system is conservative (rope links, shoe laws with residual
    flexibility, car, modal rails).
    """
    N, nm = model.n_seg, model.n_modes
    lay = layout(N, nm)
    Y, _, l, v, a = inp[:5]
    h = 1.0 / N
    q = np.concatenate([[model.sheave_psi * Y], X[lay.rope], [X[lay.car_y] + model.h_T * X[lay.car_theta]]])
    qd = V[lay.rope]
    xi_mid = (np.arange(N) + 0.5) * h
    T_link = (model.m_car + model.rho * l * (1 - xi_mid)) * (model.g - a)
    e_rope = 0.5 * model.rho * l * h * np.sum(qd**2) + 0.5 * np.sum(T_link * np.diff(q) ** 2) / (l * h)
    e_car = 0.5 * model.m_car * V[lay.car_y] ** 2 + 0.5 * model.J_car * V[lay.car_theta] ** 2
    if model.hitch_moment:
        e_car += 0.5 * model.m_car * (model.g - a) * model.h_T * X[lay.car_theta] ** 2
    e_rail = 0.5 * np.sum(V[lay.rail_left] ** 2 + model.omega2 * X[lay.rail_left] ** 2)
    e_rail += 0.5 * np.sum(V[lay.rail_right] ** 2 + model.omega2 * X[lay.rail_right] ** 2)
    A = np.empty(lay.size)
    shoes = np.empty((4, len(SHOE_FIELDS)))
    accelerations(X, V, np.asarray(inp, dtype=float), model, *new_scratch(nm), shoes, A)
    e_shoe = sum(shoe.shoe_potential(s[S_DELTA], s[S_FORCE], s[S_R], model.k_e, model.k_cr, model.delta0, model.d0)
                 for s in shoes)
    # cross term 1/2 F^T R F of the two shoes on each rail: pairs (UL, LL) and (UR, LR)
    e_shoe += sum(shoes[a, S_RC] * shoes[a, S_FORCE] * shoes[b, S_FORCE] for a, b in ((0, 2), (1, 3)))
    return {"rope": float(e_rope), "car": float(e_car), "rail": float(e_rail), "shoe": float(e_shoe),
            "total": float(e_rope + e_car + e_rail + e_shoe)}
