"""Compiled communication steps of the three co-simulation components (see :mod:`elevator_sway.fmu.fastpath`).

Each ``*_step(tab, t, h)`` advances one component from t to t + h [s] on the arrays of its
:class:`~elevator_sway.fmu.fastpath.ArrayTable` and returns a step result (``DONE`` ...). The components in
:mod:`elevator_sway.fmu.components` call them from Python (the slow path, which also names what is wrong when a
step declines), and the ``*_FAST`` cfuncs wrap them for the C shim, so both paths compute the same numbers.
The table layouts are the ``E_*``, ``B_*`` and ``D_*`` entry indices below.
"""
from __future__ import annotations

import math

import numpy as np
from numba import carray, cfunc, njit

from .. import elementary
from ..building import (
    MAX_GROUND_ACCELERATION,
    modal_acceleration,
    modal_forcing,
    modal_propagate,
    oscillator_propagator,
)
from ..inputs import INPUT_OK, INPUTS, N_INPUTS, input_rule_broken
from ..profile import (
    A_MAX_LIMIT,
    PROFILE_OK,
    TABLE_A_MAX,
    TABLE_L_START,
    TABLE_L_TOTAL,
    TABLE_S0,
    TABLE_SIGN,
    TABLE_STARTS,
    TABLE_T_START,
    TABLE_T_TOTAL,
    TABLE_V0,
    profile_at,
    profile_fill,
)
from ..slots import indices, offsets
from ..solver import (
    ADAPT_BLOCK,
    ADVANCE_BUFFERS,
    K_CLEARANCE,
    K_DT,
    K_STEPS,
    K_T,
    K_T0,
    N_COLS,
    STATUS_OK,
    advance_in,
    start_state,
)
from ..system import SHOE_FIELDS, Z_CACHE_SIZE
from .fastpath import (
    DECLINED,
    DIVERGED,
    DONE,
    IN_PROGRESS,
    MODEL_ENTRIES,
    NEED_SETUP,
    PLANNED,
    STEP_SIGNATURE,
    f64_1d,
    f64_2d,
    unpack_model,
)

__all__ = ["elevator_scratch", "step_ok", "dt_key", "elevator_step", "building_step", "drive_step", "drive_outputs",
           "drive_at_rest", "drive_configure", "drive_plan", "drive_replan", "drive_run_to", "elevator_inputs_ok",
           "building_outputs", "elevator_start", "elevator_input_rule", "ELEVATOR_FAST", "BUILDING_FAST",
           "DRIVE_FAST", "L_GRID"]

L_GRID = 0.5
"""Grid [m] of the rope-length ranges whose stability bounds are cached (a parked car reuses one)."""

# ---- elevator: the arrays of its table after the model's, and their fields -----------------------------------
ELEVATOR_ARRAYS = (
    "X", "V", "A", "A_prev", "carry", "shoes",  # the solver's state (solver.CARRY_FIELDS, system.SHOE_FIELDS)
    "u",         # (7,) inputs given at t, in the order of system.INPUTS
    "reached",   # (7,) input values the component had reached at its current time
    "row",       # (N_COLS,) output row at the current time
    "cfg",       # ELEVATOR_CFG
    "work",      # ELEVATOR_WORK
    "dt_table",  # (capacity, 4) cached steps: l_lo, l_hi, a_min, dt
    # scratch of the step (it allocates nothing, so that it also compiles to code without a runtime)
    "buffers",   # (solver.ADVANCE_BUFFERS, n) state buffers of solver.advance_in
    "shoes_buffer",  # like shoes
    "phi_up", "phi_low",  # (n_modes,)
    "z_cache",   # (system.Z_CACHE_SIZE,)
    "inp",       # (7,)
    "coef",      # (2, 7) the inputs' carry-forward coefficients c0, c1
    "inputs",    # (INPUT_ROWS, 7) inputs at the Zhai steps of one chunk
    "records",   # (1, N_COLS) the output row of a chunk
)
INPUT_ROWS = 1025
"""Rows of the elevator's input scratch: a communication step of more Zhai steps is taken in chunks of
INPUT_ROWS - 1 steps (the same steps; the state is checked for divergence at the end of each chunk)."""
E_MODEL = 0
(E_X, E_V, E_A, E_A_PREV, E_CARRY, E_SHOES, E_U, E_REACHED, E_ROW, E_CFG, E_WORK, E_DT, E_BUFFERS, E_SHOES_BUFFER,
 E_PHI_UP, E_PHI_LOW, E_Z_CACHE, E_INP, E_COEF, E_INPUTS,
 E_RECORDS) = range(MODEL_ENTRIES, MODEL_ENTRIES + len(ELEVATOR_ARRAYS))
E_ENTRIES = MODEL_ENTRIES + len(ELEVATOR_ARRAYS)
ELEVATOR_CFG = ("psi", "phi", "split_min", "ratio_power", "l_lo", "l_hi", "g", "rho", "m_car")
"""The elevator's configuration: Zhai's psi, phi, split_min, ratio_power; then the input rule's limits
(:func:`elevator_sway.inputs.input_limits`: l_lo [m], l_hi [m], g [m/s2], rho [kg/m], m_car [kg])."""
EC_PSI, EC_PHI, EC_SPLIT_MIN, EC_RATIO_POWER, EC_L_LO, EC_L_HI, EC_G, EC_RHO, EC_M_CAR = range(len(ELEVATOR_CFG))
ELEVATOR_WORK = (("status", 1), ("min_dt", 1), ("n_dt", 1), ("key", 3), ("end", N_INPUTS))
"""The elevator's work array: step status, smallest Zhai step [s], cached steps, the key (lo, hi, a_min) of a
missing step, the carried-forward inputs at the step's end."""
W_STATUS, W_MIN_DT, W_N_DT, W_KEY, W_END, W_SIZE = offsets(ELEVATOR_WORK)
_Y, _VY, _L, _V, _A, _F = indices(INPUTS, "building.y_roof", "building.v_roof", "drive.l", "drive.v", "drive.a",
                                  "actuator.F")

# ---- building ----------------------------------------------------------------------------------------------
BUILDING_ARRAYS = ("cfg", "state", "in", "out", "prop", "record_t", "record_a")
B_CFG, B_STATE, B_IN, B_OUT, B_PROP, B_RECORD_T, B_RECORD_A = range(len(BUILDING_ARRAYS))
B_ENTRIES = len(BUILDING_ARRAYS)
BUILDING_CFG = ("modal", "A_roof", "omega", "t_start", "zeta", "participation", "modal_mass", "t_ref", "n_record")
"""1 for the modal oscillator (0: sine), A_roof [m], omega [rad/s], t_start [s], zeta, participation,
modal mass [kg], t_ref [s] (the time at which the sine's phase is zero), the number of samples of the ground
record (0: none; its times [s] and accelerations [m/s2] are the entries record_t and record_a)."""
(BC_MODAL, BC_A_ROOF, BC_OMEGA, BC_T_START, BC_ZETA, BC_PARTICIPATION, BC_MASS, BC_T_REF,
 BC_N_RECORD) = range(len(BUILDING_CFG))
BUILDING_STATE = ("t", "q", "q_dot", "forcing", "cursor")
"""t [s], roof displacement q [m] and velocity [m/s] relative to the ground, modal forcing [m/s2], the index of
the ground record's last sample at or before t (-1 before the first)."""
BS_T, BS_Q, BS_Q_DOT, BS_FORCING, BS_CURSOR = range(len(BUILDING_STATE))
BUILDING_IN = ("ground.a", "wind.F")
BI_GROUND_A, BI_WIND = range(len(BUILDING_IN))
BUILDING_OUT = ("y_roof", "v_roof", "a_roof")
BO_Y, BO_V, BO_A = range(len(BUILDING_OUT))
BUILDING_PROP = (("h", 1), ("Phi", 4), ("Gamma", 2))
"""The step h [s] the propagator is for, Phi (2x2, row-major), Gamma (2)."""
BP_H, BP_PHI, BP_GAMMA, BP_SIZE = offsets(BUILDING_PROP)

# ---- drive -------------------------------------------------------------------------------------------------
DRIVE_ARRAYS = ("cfg", "profile", "state", "out", "in")
D_CFG, D_PROFILE, D_STATE, D_OUT, D_IN = range(len(DRIVE_ARRAYS))
D_ENTRIES = len(DRIVE_ARRAYS)
DRIVE_CFG = ("parked", "l_parked", "v_max", "a_max")
"""1 while the car stands at l_parked [m] (0: it follows the profile); the top speed [m/s] and acceleration
[m/s2] of the runs a command starts."""
DC_PARKED, DC_L_PARKED, DC_V_MAX, DC_A_MAX = range(len(DRIVE_CFG))
DRIVE_OUT = ("l", "v", "a", "jerk", "l_stop", "l_brake")
"""l [m], v [m/s], a [m/s2], jerk [m/s3], l_stop [m], where the car will next be at rest, and l_brake [m], the
nearest rope length at which it can come to rest (:func:`drive_brake_point`)."""
DRIVE_STATE = ("t", "handled", "deferred")
"""t [s], the command acted on [m], and a command deferred until the car stands still [m] (0: none)."""
DS_T, DS_HANDLED, DS_DEFERRED = range(len(DRIVE_STATE))
DRIVE_IN = ("command.l",)
"""The commanded target rope length [m] (the SwayOperation's command.l; 0 = no command)."""
DI_COMMAND = 0
V_MAX_LIMIT = 20.0
"""Largest top speed [m/s] a drive takes."""
DRIVE_DEFERRED, DRIVE_PLANNED = 0, 1
"""Results of :func:`drive_plan` (besides a :func:`elevator_sway.profile.profile_fill` code): the command waits
until the car stands still; the drive acted on it (a new run, a park, or the run re-planned)."""
DRIVE_ERRORS = ("rope_length", "v_max", "a_max")
"""What :func:`drive_configure` refuses besides the profile (:data:`elevator_sway.profile.PROFILE_ERRORS`): a run
(or a parked car) at a rope length <= 0, v_max outside (0, V_MAX_LIMIT], a_max outside (0, A_MAX_LIMIT]."""
DE_FIRST = 40
DE_ROPE_LENGTH, DE_V_MAX, DE_A_MAX = range(DE_FIRST, DE_FIRST + len(DRIVE_ERRORS))


def elevator_scratch(n: int, n_modes: int) -> dict[str, np.ndarray]:
    """New scratch arrays of :func:`elevator_step` for a state of ``n`` values and ``n_modes`` rail modes (the
    ELEVATOR_ARRAYS from "buffers" on)."""
    return {"buffers": np.zeros((ADVANCE_BUFFERS, n)), "shoes_buffer": np.zeros((4, len(SHOE_FIELDS))),
            "phi_up": np.zeros(n_modes), "phi_low": np.zeros(n_modes), "z_cache": np.zeros(Z_CACHE_SIZE),
            "inp": np.zeros(len(INPUTS)), "coef": np.zeros((2, len(INPUTS))), "inputs": np.zeros((INPUT_ROWS, N_INPUTS)),
            "records": np.zeros((1, N_COLS))}


@njit(cache=True)
def step_ok(t, h, now):
    """True for a communication step from t over h [s] that a component at time ``now`` [s] can take: h finite
    and > 0, t finite and equal to ``now`` to 1e-9 relative (steps follow each other without gaps)."""
    return math.isfinite(h) and h > 0 and math.isfinite(t) and abs(t - now) <= 1e-9 * max(1.0, abs(t))


@njit(cache=True)
def elevator_inputs_ok(u, cfg):
    """True when the inputs (7,) are ones the model takes (:func:`elevator_sway.inputs.input_rule_broken`)."""
    rule, _ = input_rule_broken(u, cfg[EC_L_LO], cfg[EC_L_HI], cfg[EC_G], cfg[EC_RHO], cfg[EC_M_CAR])
    return rule == INPUT_OK


@njit(cache=True)
def dt_key(l_from, l_to, a, l_lo, l_hi, still):
    """The cache key (lo [m], hi [m], a_min [m/s2]) of the Zhai step for a communication step from rope length
    l_from to l_to [m] at acceleration a [m/s2]: the range widened to the L_GRID grid, inside [l_lo, l_hi]
    (a car that stands ``still`` over the step: its own rope length, as in the library's runs), and the
    acceleration no higher than -A_MAX_LIMIT (the profile's limit)."""
    a_key = min(min(a, 0.0), -A_MAX_LIMIT)
    if still:
        l = min(max(l_from, l_lo), l_hi)
        return l, l, a_key
    lo = max(l_lo, math.floor(min(l_from, l_to) / L_GRID) * L_GRID)
    hi = min(l_hi, math.ceil(max(l_from, l_to) / L_GRID) * L_GRID)
    return lo, hi, a_key


@njit(cache=True)
def _cached_dt(table, n, lo, hi, a_min):
    for i in range(n - 1, -1, -1):
        if table[i, 0] == lo and table[i, 1] == hi and table[i, 2] == a_min:
            return table[i, 3]
    return 0.0


@njit(cache=True)
def elevator_step(tab, t, h):
    """One communication step of the elevator from t to t + h [s] with the inputs of entry E_U given at t.

    Inside the step the inputs are carried forward as y_roof + v_roof tau, l + v tau + a tau^2 / 2,
    v + a tau (the actuator held) and blended from the values reached at t; the Zhai step is the cached one
    for the rope lengths the step visits. Returns DONE, DECLINED (bad step or inputs; W_END holds the
    carried-forward inputs at t + h), NEED_SETUP (no cached step for the key in W_KEY) or DIVERGED.
    """
    work = f64_1d(tab, E_WORK)
    if work[W_STATUS] != 0.0:
        return DIVERGED
    carry = f64_1d(tab, E_CARRY)
    u, reached, cfg = f64_1d(tab, E_U), f64_1d(tab, E_REACHED), f64_1d(tab, E_CFG)
    if not step_ok(t, h, carry[K_T]):
        return DECLINED
    if not elevator_inputs_ok(u, cfg):
        return DECLINED
    l_lo, l_hi = cfg[EC_L_LO], cfg[EC_L_HI]
    coef = f64_2d(tab, E_COEF)
    c0, c1 = coef[0], coef[1]
    for j in range(N_INPUTS):
        offset = reached[j] - u[j] if j < _F else 0.0  # the actuator is held, not blended
        c0[j] = u[j] + offset
        c1[j] = -offset / h
    c1[_Y] += u[_VY]
    c1[_L] += u[_V]
    c1[_V] += u[_A]
    c2_l = 0.5 * u[_A]
    end = work[W_END:W_END + N_INPUTS]
    for j in range(N_INPUTS):
        end[j] = c0[j] + h * c1[j]
    end[_L] = min(max(c0[_L] + h * (c1[_L] + h * c2_l), l_lo), l_hi)
    if not elevator_inputs_ok(end, cfg):  # the carried-forward inputs are monotone over the step
        return DECLINED
    # over the step the acceleration runs from the value reached to the one given
    still = c1[_L] == 0.0 and c2_l == 0.0 and end[_L] == reached[_L]
    lo, hi, a_min = dt_key(reached[_L], end[_L], min(reached[_A], u[_A]), l_lo, l_hi, still)
    dt_limit = _cached_dt(f64_2d(tab, E_DT), int(work[W_N_DT]), lo, hi, a_min)
    if dt_limit == 0.0:
        work[W_KEY], work[W_KEY + 1], work[W_KEY + 2] = lo, hi, a_min
        return NEED_SETUP
    # equal Zhai steps of at most dt_limit to t + h
    t0 = carry[K_T]
    span = (t + h) - t0
    n = max(1, math.ceil(span / dt_limit - 1e-9))
    dt = span / n
    work[W_STATUS] = IN_PROGRESS
    work[W_MIN_DT] = min(work[W_MIN_DT], dt)
    carry[K_T0] = t0
    carry[K_STEPS] = 0.0
    carry[K_DT] = dt
    shoes = f64_2d(tab, E_SHOES)
    inputs, records = f64_2d(tab, E_INPUTS), f64_2d(tab, E_RECORDS)
    model = unpack_model(tab, E_MODEL)
    status = STATUS_OK
    k0 = 0
    while k0 < n:  # in chunks of at most INPUT_ROWS - 1 Zhai steps (one chunk for any usual step)
        m = min(n - k0, inputs.shape[0] - 1)
        for k in range(m + 1):
            tau = (t0 + dt * (k0 + k)) - t
            for j in range(N_INPUTS):
                inputs[k, j] = c0[j] + tau * c1[j]
            inputs[k, _L] = min(max(c0[_L] + tau * (c1[_L] + tau * c2_l), l_lo), l_hi)
        status, _ = advance_in(f64_1d(tab, E_X), f64_1d(tab, E_V), f64_1d(tab, E_A), f64_1d(tab, E_A_PREV), carry,
                               shoes, m, dt, inputs, m, model, cfg[EC_PSI], cfg[EC_PHI], cfg[EC_SPLIT_MIN],
                               cfg[EC_RATIO_POWER], records, f64_2d(tab, E_BUFFERS), f64_2d(tab, E_SHOES_BUFFER),
                               f64_1d(tab, E_PHI_UP), f64_1d(tab, E_PHI_LOW), f64_1d(tab, E_Z_CACHE),
                               f64_1d(tab, E_INP))
        if status != STATUS_OK:
            break
        k0 += m
    if status != STATUS_OK:
        work[W_STATUS] = float(status)
        return DIVERGED
    row = f64_1d(tab, E_ROW)
    for j in range(N_INPUTS):
        reached[j] = end[j]
    for j in range(row.size):
        row[j] = records[0, j]
    work[W_STATUS] = 0.0
    return DONE


@njit(cache=True)
def elevator_start(tab, t0, first_dt):
    """The elevator's start at rest from the state in its table (entry E_X) under the inputs of entry E_U at
    ``t0`` [s] (:func:`elevator_sway.solver.start_state`, the previous Zhai step ``first_dt`` [s]); the output
    row at t0 into entry E_ROW. Returns DONE. For the native FMU, whose start is not assembled in Python."""
    work, carry = f64_1d(tab, E_WORK), f64_1d(tab, E_CARRY)  # the carry holds the clearance [m] as set up
    start_state(f64_1d(tab, E_X), f64_1d(tab, E_V), f64_1d(tab, E_A), f64_1d(tab, E_A_PREV), f64_2d(tab, E_SHOES),
                carry, f64_1d(tab, E_U), unpack_model(tab, E_MODEL), t0, first_dt, t0 - ADAPT_BLOCK, carry[K_CLEARANCE],
                f64_1d(tab, E_PHI_UP), f64_1d(tab, E_PHI_LOW), f64_1d(tab, E_Z_CACHE), f64_1d(tab, E_ROW))
    reached = f64_1d(tab, E_REACHED)
    u = f64_1d(tab, E_U)
    for j in range(N_INPUTS):
        reached[j] = u[j]
    work[W_STATUS] = 0.0
    work[W_MIN_DT] = math.inf
    work[W_N_DT] = 0.0
    return DONE


@njit(cache=True)
def elevator_input_rule(tab, which):
    """16 rule + column (:func:`elevator_sway.inputs.input_rule_broken`) for the inputs of entry E_U (``which``
    0) or the carried-forward inputs at the step's end in the work array (1); 0 when every rule holds."""
    cfg = f64_1d(tab, E_CFG)
    u = f64_1d(tab, E_U) if which == 0 else f64_1d(tab, E_WORK)[W_END:W_END + N_INPUTS]
    rule, column = input_rule_broken(u, cfg[EC_L_LO], cfg[EC_L_HI], cfg[EC_G], cfg[EC_RHO], cfg[EC_M_CAR])
    return 0 if rule == INPUT_OK else 16 * rule + column


@njit(cache=True)
def building_outputs(cfg, state, out):
    """Roof y [m], v [m/s], a [m/s2] into ``out`` from the building's state (sine of t, or the oscillator)."""
    w = cfg[BC_OMEGA]
    if cfg[BC_MODAL] == 0.0:
        if state[BS_T] < cfg[BC_T_START]:
            out[BO_Y], out[BO_V], out[BO_A] = 0.0, 0.0, 0.0
            return
        tau = state[BS_T] - cfg[BC_T_REF]
        s, c = elementary.sincos(w * tau)  # SineSway's sine: the same bits in the library and every binary
        y = cfg[BC_A_ROOF] * s
        out[BO_Y], out[BO_V], out[BO_A] = y, cfg[BC_A_ROOF] * w * c, -w * w * y
        return
    out[BO_Y], out[BO_V] = state[BS_Q], state[BS_Q_DOT]
    out[BO_A] = modal_acceleration(w, cfg[BC_ZETA], state[BS_Q], state[BS_Q_DOT], state[BS_FORCING])


RECORD_SNAP = 1e-9
"""A record sample within this fraction of the communication step of a communication point counts as at it."""


@njit(cache=True)
def _building_record_step(tab, t, h, ga_input, wind):
    """The modal building's step from t to t + h [s] under its ground record (plus the input ground.a): the record
    is held over each of its sample intervals, as :class:`elevator_sway.building.ModalSway` holds it, and the
    step is cut at every sample inside it, each piece stepped exactly. A step that spans exactly one sample
    interval takes that interval's length (t[i+1] - t[i]), as ModalSway does, so that on the record's own grid
    the FMU and the library agree bit for bit. Before the first sample the record is 0, after the last its last
    value is held. Returns DONE or DIVERGED."""
    cfg, state, out = f64_1d(tab, B_CFG), f64_1d(tab, B_STATE), f64_1d(tab, B_OUT)
    prop, rt, ra = f64_1d(tab, B_PROP), f64_1d(tab, B_RECORD_T), f64_1d(tab, B_RECORD_A)
    n = int(cfg[BC_N_RECORD])
    eps = RECORD_SNAP * h
    i = int(state[BS_CURSOR])
    while i + 1 < n and rt[i + 1] <= t + eps:
        i += 1
    t_end = t + h
    q, q_dot, f = state[BS_Q], state[BS_Q_DOT], state[BS_FORCING]
    tau = t
    while True:
        ga = (ra[i] if i >= 0 else 0.0) + ga_input
        f = modal_forcing(ga, wind, cfg[BC_PARTICIPATION], cfg[BC_MASS])
        nxt = rt[i + 1] if i + 1 < n else math.inf
        last = nxt >= t_end - eps
        if last and tau == t and i >= 0 and i + 1 < n and abs(rt[i] - t) <= eps and abs(nxt - t_end) <= eps:
            length = nxt - rt[i]  # the sample interval itself, as ModalSway steps it
        else:
            length = (t_end if last else nxt) - tau
        if prop[BP_H] != length:
            building_set_propagator(cfg, prop, length)
        q, q_dot = modal_propagate(prop[BP_PHI:BP_SIZE], q, q_dot, f)
        if last:
            break
        tau = nxt
        i += 1
    if not (math.isfinite(q) and math.isfinite(q_dot)):
        return DIVERGED
    state[BS_Q], state[BS_Q_DOT], state[BS_FORCING], state[BS_CURSOR] = q, q_dot, f, i
    state[BS_T] = t_end
    building_outputs(cfg, state, out)
    return DONE


@njit(cache=True)
def building_configure(cfg, modal, T1, A_roof, t_start, zeta, participation, modal_mass):
    """The building's cfg (BUILDING_CFG) for these parameters (``modal`` True: the fundamental-mode oscillator,
    False: the sine; T1 [s], A_roof [m], t_start [s], zeta, participation, modal_mass [kg]): omega = 2 pi / T1
    [rad/s], and t_ref = t_start (the sine's phase is zero there)."""
    cfg[BC_MODAL] = 1.0 if modal else 0.0
    cfg[BC_A_ROOF] = A_roof
    cfg[BC_OMEGA] = 2 * math.pi / T1
    cfg[BC_T_START] = t_start
    cfg[BC_ZETA] = zeta
    cfg[BC_PARTICIPATION] = participation
    cfg[BC_MASS] = modal_mass
    cfg[BC_T_REF] = t_start


@njit(cache=True)
def building_start_state(state, prop, t0):
    """The building's state (BUILDING_STATE) at rest at t0 [s], before the ground record's first sample, and no
    propagator set up."""
    for i in range(state.size):
        state[i] = 0.0
    for i in range(prop.size):
        prop[i] = 0.0
    state[BS_T] = t0
    state[BS_CURSOR] = -1.0


@njit(cache=True)
def building_continue(cfg, state, prop, out, T1, A_roof, t_start, zeta, participation, modal_mass):
    """New tunable parameters from the building's current time and state, in place (the excitation stays; the
    outputs are recomputed into ``out``). Sine: a new period keeps the phase the sine has reached (t_ref moves;
    the roof does not jump), a new amplitude acts at once, a new ``t_start`` restarts the sine there. Modal: q
    and q' carry over; the new period and damping act from the next step (the propagator is set up afresh)."""
    t, t_ref, omega, old_start = state[BS_T], cfg[BC_T_REF], cfg[BC_OMEGA], cfg[BC_T_START]
    building_configure(cfg, cfg[BC_MODAL] != 0.0, T1, A_roof, t_start, zeta, participation, modal_mass)
    if t_start == old_start:
        cfg[BC_T_REF] = t - (t - t_ref) * omega / cfg[BC_OMEGA] if t > t_ref else t_ref
    prop[BP_H] = 0.0
    building_outputs(cfg, state, out)


@njit(cache=True)
def building_set_propagator(cfg, prop, h):
    """The modal building's exact step over h [s] into ``prop`` (BUILDING_PROP), for cfg's omega and zeta
    (:func:`elevator_sway.building.oscillator_propagator`)."""
    p11, p12, p21, p22, g1, g2 = oscillator_propagator(cfg[BC_OMEGA], cfg[BC_ZETA], h)
    prop[BP_H] = h
    prop[BP_PHI], prop[BP_PHI + 1], prop[BP_PHI + 2], prop[BP_PHI + 3] = p11, p12, p21, p22
    prop[BP_GAMMA], prop[BP_GAMMA + 1] = g1, g2


@njit(cache=True)
def building_step(tab, t, h):
    """One communication step of the building from t to t + h [s], ground.a and wind.F held over it.

    Returns DONE, DECLINED (an input not finite or |ground.a| > 100 m/s2, or the sine's phase 2 pi (t + h -
    t_start) / T1 beyond elementary.TRIG_MAX), NEED_SETUP (no propagator for this h) or DIVERGED (the oscillator
    left the floats; the state is kept).
    """
    cfg, state, inp, out = f64_1d(tab, B_CFG), f64_1d(tab, B_STATE), f64_1d(tab, B_IN), f64_1d(tab, B_OUT)
    ga, wind = inp[BI_GROUND_A], inp[BI_WIND]
    if (not step_ok(t, h, state[BS_T]) or not (math.isfinite(ga) and math.isfinite(wind))
            or abs(ga) > MAX_GROUND_ACCELERATION):
        return DECLINED
    if cfg[BC_MODAL] != 0.0:
        prop = f64_1d(tab, B_PROP)
        if cfg[BC_N_RECORD] > 0.0:
            return _building_record_step(tab, t, h, ga, wind)
        if prop[BP_H] != h:
            return NEED_SETUP
        f = modal_forcing(ga, wind, cfg[BC_PARTICIPATION], cfg[BC_MASS])
        # (building.py's exact step, as ModalSway takes it: prop holds Phi then Gamma)
        q0, q1 = modal_propagate(prop[BP_PHI:BP_SIZE], state[BS_Q], state[BS_Q_DOT], f)
        if not (math.isfinite(q0) and math.isfinite(q1)):
            return DIVERGED
        state[BS_Q], state[BS_Q_DOT], state[BS_FORCING] = q0, q1, f
    elif t + h >= cfg[BC_T_START] and not abs(cfg[BC_OMEGA] * (t + h - cfg[BC_T_REF])) <= elementary.TRIG_MAX:
        return DECLINED  # the sine's phase beyond elementary's range (SineSway refuses it too)
    state[BS_T] = t + h
    building_outputs(cfg, state, out)
    return DONE


@njit(cache=True)
def drive_brake_point(table, t):
    """The nearest rope length [m] at which the car of the seven-stage run ``table`` (:func:`profile_at`) can come
    to rest from time t [s] within its limits: where it stands when at rest; while it accelerates or cruises, the
    end of its own deceleration (stages 5-7, the run's a_max and jerk) begun at the later of t and the cruise's
    start; once it decelerates, the end of the run. Moving the stop there or beyond only shortens or lengthens the
    cruise (:func:`drive_replan`)."""
    l_start, sign, t_start = table[TABLE_L_START], table[TABLE_SIGN], table[TABLE_T_START]
    t_total, l_total = table[TABLE_T_TOTAL], table[TABLE_L_TOTAL]
    tl = t - t_start
    if tl <= 0.0:
        return l_start
    if tl >= t_total or tl >= table[TABLE_STARTS + 4]:
        return l_start + sign * l_total
    cruise = max(tl - table[TABLE_STARTS + 3], 0.0)  # time into the cruise (stage 4)
    s = table[TABLE_S0 + 3] + table[TABLE_V0 + 3] * cruise + (l_total - table[TABLE_S0 + 4])
    return l_start + sign * s


@njit(cache=True)
def drive_outputs(tab):
    """l [m], v [m/s], a [m/s2], jerk [m/s3], l_stop [m], l_brake [m] of the drive at its current time into its
    output entry."""
    cfg, state, out = f64_1d(tab, D_CFG), f64_1d(tab, D_STATE), f64_1d(tab, D_OUT)
    if cfg[DC_PARKED] != 0.0:
        out[0], out[1], out[2], out[3], out[4] = cfg[DC_L_PARKED], 0.0, 0.0, 0.0, cfg[DC_L_PARKED]
        out[5] = cfg[DC_L_PARKED]
    else:
        table = f64_1d(tab, D_PROFILE)
        out[0], out[1], out[2], out[3] = profile_at(table, state[DS_T])
        out[4] = table[TABLE_L_START] + table[TABLE_SIGN] * table[TABLE_L_TOTAL]  # the end of the run
        out[5] = drive_brake_point(table, state[DS_T])


@njit(cache=True)
def drive_at_rest(tab, t):
    """True when the car stands still at time t [s]: parked, or before or after its run."""
    cfg = f64_1d(tab, D_CFG)
    if cfg[DC_PARKED] != 0.0:
        return True
    table = f64_1d(tab, D_PROFILE)
    return t <= table[TABLE_T_START] or t >= table[TABLE_T_START] + table[TABLE_T_TOTAL]


@njit(cache=True)
def drive_configure(tab, parked, l_start, l_total, t_total, v_max, a_max, sign, t_start, t0):
    """Set up the drive's table for its parameters at time t0 [s] (the one setup of
    :class:`~elevator_sway.fmu.components.DriveComponent` and of the native ElevatorDrive): ``parked`` (the car
    stands at l_start [m]) or the seven-stage run (:func:`elevator_sway.profile.profile_fill`: l_start, l_total [m],
    t_total [s], v_max [m/s], a_max [m/s2], sign -1 up / +1 down, t_start [s]); v_max and a_max are also the
    limits of the runs a command starts. The outputs are those at t0; the input is left as it is.

    Returns PROFILE_OK (0), a profile code (:data:`elevator_sway.profile.PROFILE_ERRORS`, not parked), or
    DE_ROPE_LENGTH (the run reaches a rope length <= 0), DE_V_MAX, DE_A_MAX (:data:`DRIVE_ERRORS`), in that
    order."""
    cfg, table, state = f64_1d(tab, D_CFG), f64_1d(tab, D_PROFILE), f64_1d(tab, D_STATE)
    if parked:
        for i in range(table.size):
            table[i] = 0.0
        l_end = l_start
    else:
        code = profile_fill(table, l_start, l_total, t_total, v_max, a_max, sign, t_start)
        if code != PROFILE_OK:
            return code
        l_end = l_start + sign * l_total
    if min(l_start, l_end) <= 0.0:
        return DE_ROPE_LENGTH
    if not (0.0 < v_max <= V_MAX_LIMIT):
        return DE_V_MAX
    if not (0.0 < a_max <= A_MAX_LIMIT):
        return DE_A_MAX
    cfg[DC_PARKED], cfg[DC_L_PARKED] = (1.0, l_start) if parked else (0.0, 0.0)
    cfg[DC_V_MAX], cfg[DC_A_MAX] = v_max, a_max
    for i in range(state.size):
        state[i] = 0.0
    state[DS_T] = t0
    drive_outputs(tab)
    return PROFILE_OK


@njit(cache=True)
def drive_run_to(l_now, l_target, v_max, a_max):
    """The run from rest at rope length l_now [m] to l_target [m] within v_max [m/s] and a_max [m/s2]: the
    seven-stage profile with the top speed v = min(v_max, sqrt(a_max d / 1.5)) over the distance d and its jerk
    stages as long as its constant-acceleration stages (t_j = t_a = v / (2 a_max)), so t_total = d / v +
    1.5 v / a_max. Returns (d [m], t_total [s], v [m/s], sign: -1 up, +1 down)."""
    d = abs(l_target - l_now)
    v = min(v_max, math.sqrt(a_max * d / 1.5))
    return d, d / v + 1.5 * v / a_max, v, -1.0 if l_target < l_now else 1.0


@njit(cache=True)
def drive_replan(tab, t, l_target):
    """Re-plan the run in flight at time t [s] so that the car comes to rest at l_target [m]; returns False (and
    changes nothing) if it cannot.

    It can if the target lies at or beyond the brake point l_brake (:func:`drive_brake_point`) in the direction
    of travel, while the car accelerates or cruises: the run then keeps its start, its acceleration (stages 1-3),
    its cruise speed and its deceleration (stages 5-7, a_max and jerk unchanged); only the cruise (stage 4) is
    shortened or lengthened by the difference in distance over the cruise speed. Its motion up to t is
    unchanged. On success the command is marked handled and the outputs are those at the drive's time."""
    table, state = f64_1d(tab, D_PROFILE), f64_1d(tab, D_STATE)
    l_start, sign, a_max = table[TABLE_L_START], table[TABLE_SIGN], table[TABLE_A_MAX]
    t_start, t_total, l_total = table[TABLE_T_START], table[TABLE_T_TOTAL], table[TABLE_L_TOTAL]
    v = table[TABLE_V0 + 3]  # the cruise speed (the run's v_max)
    d = sign * (l_target - l_start)  # the target's distance along the run from its start
    brake = sign * (drive_brake_point(table, t) - l_start)
    if t - t_start >= table[TABLE_STARTS + 4] or d < brake - 1e-9 or v <= 0.0:
        return False
    delta = d - l_total
    # (a run the construction refuses, rounding at the edge of the cruise: finish the run instead)
    if profile_fill(table, l_start, l_total + delta, t_total + delta / v, v, a_max, sign, t_start) != PROFILE_OK:
        return False
    state[DS_HANDLED], state[DS_DEFERRED] = l_target, 0.0
    drive_outputs(tab)
    return True


@njit(cache=True)
def drive_plan(tab, t, l_target):
    """Act on the command l_target [m] (> 0) at time t [s].

    At rest (parked, or before or after its run: a run not yet started is cancelled): start the run to it
    (:func:`drive_run_to`), or park where the car is if the target lies within 1 mm. In flight: re-plan the run
    to stop there (:func:`drive_replan`) if the target lies at or beyond l_brake in the direction of travel, else
    defer the command (``deferred``) until the car stands still.

    Returns DRIVE_PLANNED (the command is handled), DRIVE_DEFERRED, or the
    :func:`elevator_sway.profile.profile_fill` code of a run it could not construct (nothing changed)."""
    cfg, table, state, out = f64_1d(tab, D_CFG), f64_1d(tab, D_PROFILE), f64_1d(tab, D_STATE), f64_1d(tab, D_OUT)
    if not drive_at_rest(tab, t):
        if drive_replan(tab, t, l_target):
            return DRIVE_PLANNED
        state[DS_DEFERRED] = l_target
        return DRIVE_DEFERRED
    l_now = out[0]
    if abs(l_target - l_now) < 1e-3:
        cfg[DC_PARKED], cfg[DC_L_PARKED] = 1.0, l_now
    else:
        d, t_total, v, sign = drive_run_to(l_now, l_target, cfg[DC_V_MAX], cfg[DC_A_MAX])
        code = profile_fill(table, l_now, d, t_total, v, cfg[DC_A_MAX], sign, t)
        if code != PROFILE_OK:
            return code
        cfg[DC_PARKED], cfg[DC_L_PARKED] = 0.0, 0.0
    state[DS_HANDLED], state[DS_DEFERRED] = l_target, 0.0
    return DRIVE_PLANNED


@njit(cache=True)
def drive_step(tab, t, h):
    """One communication step of the drive: l [m], v [m/s], a [m/s2], jerk [m/s3], l_stop [m], l_brake [m] at
    t + h.

    The command ``command.l`` given at t (a target rope length [m], 0 = none) is acted on once
    (:func:`drive_plan`): from rest, a run to it; in flight, a new stop there if it lies at or beyond the brake
    point (l_brake) in the direction of travel, else the command is deferred (``deferred``) until the car stands
    still. A withdrawn command (0) leaves the car where it is (a run in progress finishes). Returns DONE,
    PLANNED (advanced after it acted on the command: a new run, a park or a re-plan), or DECLINED (nothing
    changed) for a step that does not follow on (``step_ok``), a command that is not finite or negative, or a run
    to the command that cannot be constructed."""
    state, inp = f64_1d(tab, D_STATE), f64_1d(tab, D_IN)
    if not step_ok(t, h, state[DS_T]):
        return DECLINED
    command = inp[DI_COMMAND]
    if not (math.isfinite(command) and command >= 0.0):
        return DECLINED
    result = DONE
    if command != state[DS_HANDLED]:
        if command == 0.0:
            state[DS_HANDLED], state[DS_DEFERRED] = 0.0, 0.0
        elif drive_at_rest(tab, t) or command != state[DS_DEFERRED]:
            code = drive_plan(tab, t, command)
            if code == DRIVE_PLANNED:
                result = PLANNED
            elif code != DRIVE_DEFERRED:
                return DECLINED
    state[DS_T] = t + h
    drive_outputs(tab)
    return result


@cfunc(STEP_SIGNATURE, cache=True)
def _elevator_fast(tab, t, h):
    return elevator_step(carray(tab, (3 * E_ENTRIES,)), t, h)


@cfunc(STEP_SIGNATURE, cache=True)
def _building_fast(tab, t, h):
    return building_step(carray(tab, (3 * B_ENTRIES,)), t, h)


@cfunc(STEP_SIGNATURE, cache=True)
def _drive_fast(tab, t, h):
    return drive_step(carray(tab, (3 * D_ENTRIES,)), t, h)


ELEVATOR_FAST, BUILDING_FAST, DRIVE_FAST = _elevator_fast.address, _building_fast.address, _drive_fast.address
"""Addresses of the C step functions (STEP_SIGNATURE) for the shim."""
