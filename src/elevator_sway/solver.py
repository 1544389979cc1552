"""Time integration of the coupled system: Zhai steps, breakpoint splitting, recording, guards (MODEL.md §9).

:func:`advance` is the compiled inner loop: for each step it predicts the
state with :func:`elevator_sway.zhai.predict`, evaluates
:func:`elevator_sway.system.accelerations`, and, when a shoe's approach
crosses lift-off or plate contact inside the step, splits the step at the
interpolated crossing (variable-step Zhai, no restart). It records the output
columns :data:`COLUMNS` every ``record_every`` steps and stops with a status
code when the state stops being finite or grows beyond physical bounds.

:class:`Solver` drives it chunk by chunk from Python: it samples the inputs
(sway, drive, actuator) on the step grid, checks them, runs the kernel, and
turns a bad status into :class:`DivergenceError`.
"""
from __future__ import annotations

import math
import warnings
from collections.abc import Callable

import numpy as np
from numba import njit

from . import rope, system, zhai
from .building import mode_shape_at
from .inputs import INPUT_OK, InputError, first_broken_input, input_error, input_limits, input_rule_broken
from .parameters import ParameterError, Parameters
from .profile import A_MAX_LIMIT
from .slots import indices, offsets
from .system import S_DELTA, S_FORCE, S_LIFT, S_MODAL, S_P, S_PLATE, S_UNCONVERGED

__all__ = ["COLUMNS", "Solver", "rope_peak", "DivergenceError", "InputError", "check_input_row", "stability_bound",
           "automatic_dt", "choose_dt", "advance"]

COLUMNS = (["time", "rope.y_mid", "car.y", "car.theta", "car.a_y"]
           + [f"shoe.F_{s}" for s in system.SHOES] + [f"plate.P_{s}" for s in system.SHOES]
           + [f"plate.gap_{s}" for s in system.SHOES]
           + ["drive.l", "drive.v", "drive.a", "building.y_roof", "rope.T_top", "rope.F_car"]
           + [f"shoe.J_{s}" for s in system.SHOES] + [f"plate.J_{s}" for s in system.SHOES] + ["solver.splits"]
           + ["rope.y_max", "rope.x_at_max", "rope.exceed_time", "rope.exceedances"])
"""Recorded columns (SI): time [s], rope midpoint [m], car y [m], theta [rad], a_y [m/s2], shoe forces F [N],
plate forces P [N], plate gaps s [m], rope length l [m], v [m/s], a [m/s2], roof sway [m], rope tension at the
sheave [N], rope pull on the car [N], cumulative impulses of F and P [N.s], cumulative breakpoint splits; the
rope along its length (:func:`rope_peak`): the largest |lateral displacement| of a rope node relative to the
hoistway [m], its distance from the sheave [m], and, against ``Parameters.clearance``, the cumulative time [s]
and count of exceedances, judged at the recorded samples."""
UNITS = (["s", "m", "m", "rad", "m/s2"] + ["N"] * 8 + ["m"] * 4 + ["m", "m/s", "m/s2", "m", "N", "N"]
         + ["N.s"] * 8 + ["1"] + ["m", "m", "s", "1"])
N_COLS = len(COLUMNS)
# the columns by name; each per-shoe quantity is the first of four (UL, UR, LL, LR)
C_TIME, C_ROPE_MID, C_CAR_Y, C_THETA, C_CAR_A, C_L, C_V, C_A, C_Y_ROOF, C_T_TOP, C_F_ROPE, C_SPLITS = indices(
    COLUMNS, "time", "rope.y_mid", "car.y", "car.theta", "car.a_y", "drive.l", "drive.v", "drive.a",
    "building.y_roof", "rope.T_top", "rope.F_car", "solver.splits")
C_Y_MAX, C_X_AT_MAX, C_EXCEED_TIME, C_EXCEEDANCES = indices(
    COLUMNS, "rope.y_max", "rope.x_at_max", "rope.exceed_time", "rope.exceedances")
C_F, C_P, C_GAP, C_JF, C_JP = indices(COLUMNS, "shoe.F_UL", "plate.P_UL", "plate.gap_UL", "shoe.J_UL", "plate.J_UL")
I_Y_ROOF, I_L, I_V, I_A = indices(system.INPUTS, "building.y_roof", "drive.l", "drive.v", "drive.a")

CARRY_FIELDS = (
    ("t", 1),          # time: origin + steps * dt (an integer count: a run split into pieces is one run, bit for bit)
    ("dt_prev", 1),    # length of the last (sub)step [s]
    ("splits", 1),     # breakpoint splits so far
    ("steps", 1),      # full steps of the current block
    ("F_prev", 4),     # shoe forces after the last (sub)step [N]
    ("P_prev", 4),     # plate forces after the last (sub)step [N]
    ("J_F", 4),        # cumulative impulse of the shoe forces [N.s]
    ("J_P", 4),        # cumulative impulse of the plate forces [N.s]
    ("delta_modal_old", 4),  # the shoes' modal approach after the last (sub)step [m] (breakpoint crossings)
    ("t0", 1),         # time origin of the current block of equal steps [s]
    ("dt", 1),         # step of the current block [s]
    ("n_steps", 1),    # full steps taken since the start (all blocks)
    ("unconverged", 1),  # accepted (sub)steps in which a rail's coupled shoe solve stopped unconverged
    ("clearance", 1),  # Parameters.clearance [m]: the rope's free distance to the hoistway
    ("exceed_time", 1),  # cumulative time of the recorded intervals that end with rope.y_max > clearance [s]
    ("exceedances", 1),  # episodes of consecutive recorded samples with rope.y_max > clearance
    ("exceeding", 1),  # 1 while the last recorded sample exceeded the clearance
    ("t_record", 1),   # time of the last recorded sample [s]
)
"""The carry vector: values that live across steps besides X, V, A, A_prev (name, size), in this order."""
(K_T, K_DTPREV, K_SPLITS, K_STEPS, K_FPREV, K_PPREV, K_JF, K_JP, K_DMOLD, K_T0, K_DT, K_NSTEPS, K_UNCONVERGED,
 K_CLEARANCE, K_EXCEED_TIME, K_EXCEEDANCES, K_EXCEEDING, K_T_RECORD, CARRY_SIZE) = offsets(CARRY_FIELDS)

MIN_STABLE_DT = 1e-6
"""A stability bound below this [s] means parameters far outside any elevator: refused, not ground through."""

ADAPT_BLOCK = 2.0
"""With dt = 0 the step is chosen afresh for every block of this many seconds (aligned to the start time),
from the stability bound of the rope lengths that block visits [s]."""

STATUS_OK, STATUS_NONFINITE, STATUS_GROWTH = 0, 1, 2
# physical bounds beyond which a run has diverged, not merely shaken hard (beyond what the sway carries)
MAX_CAR_Y, MAX_THETA, MAX_ROPE_Q = 1.0, 0.5, 50.0


class DivergenceError(RuntimeError):
    """The integration became non-finite or left physical bounds (time step too large or unstable input)."""


def check_input_row(u, params: Parameters) -> None:
    """Raise :class:`InputError` naming the first of the inputs ``u`` (one row in the order of
    :data:`elevator_sway.system.INPUTS`) that the model cannot take (the rule of :mod:`elevator_sway.inputs`:
    not finite, a rope length outside the hoistway, |a| >= g, or |v| at the rope's critical speed), with the
    values in full. Returns None if the row is acceptable."""
    u = np.asarray(u, dtype=float).reshape(len(system.INPUTS))
    rule, column = input_rule_broken(u, *input_limits(params))
    if rule != INPUT_OK:
        raise input_error(rule, column, u, params)


@njit(cache=True)
def _input_at(inputs, k, frac, out):
    for j in range(out.size):
        out[j] = inputs[k, j] + frac * (inputs[k + 1, j] - inputs[k, j])


@njit(cache=True)
def rope_peak(X, n_seg, l, y_roof, H):
    """The rope's largest lateral excursion from the hoistway: (max |u_i - psi(H - x_i) Y| [m], x_i [m]) over the
    interior nodes i = 1 ... N-1 at x_i = i l / N from the sheave, with u_i = X[i - 1] the node's displacement
    (the frame of rope.y_mid), Y the roof sway [m] and psi the building's cubic mode shape (building.mode_shape):
    the hoistway wall at height z moves psi(z) Y. The first node of the largest value is returned."""
    best, at = -1.0, 0.0
    for i in range(1, n_seg):
        x = i * l / n_seg
        y = abs(X[i - 1] - mode_shape_at(H - x, H) * y_roof)
        if y > best:
            best, at = y, x
    return best, at


@njit(cache=True)
def _record(row, t, X, A, inp, shoes, F_rope, carry, model):
    N = model.n_seg
    row[C_TIME] = t
    if N % 2 == 0:
        row[C_ROPE_MID] = X[N // 2 - 1]
    else:
        row[C_ROPE_MID] = 0.5 * (X[N // 2 - 1] + X[N // 2])
    row[C_CAR_Y] = X[N - 1]
    row[C_THETA] = X[N]
    row[C_CAR_A] = A[N - 1]
    for k in range(4):
        row[C_F + k] = shoes[k, S_FORCE]
        row[C_P + k] = shoes[k, S_P]
        row[C_GAP + k] = model.d0 - shoes[k, S_DELTA]
        row[C_JF + k] = carry[K_JF + k]
        row[C_JP + k] = carry[K_JP + k]
    row[C_L] = inp[I_L]
    row[C_V] = inp[I_V]
    row[C_A] = inp[I_A]
    row[C_Y_ROOF] = inp[I_Y_ROOF]
    row[C_T_TOP] = (model.m_car + model.rho * inp[I_L]) * (model.g - inp[I_A])
    row[C_F_ROPE] = F_rope
    row[C_SPLITS] = carry[K_SPLITS]
    y_max, x_at = rope_peak(X, N, inp[I_L], inp[I_Y_ROOF], model.H)
    if y_max > carry[K_CLEARANCE]:
        carry[K_EXCEED_TIME] += t - carry[K_T_RECORD]
        if carry[K_EXCEEDING] == 0.0:
            carry[K_EXCEEDANCES] += 1.0
        carry[K_EXCEEDING] = 1.0
    else:
        carry[K_EXCEEDING] = 0.0
    carry[K_T_RECORD] = t
    row[C_Y_MAX] = y_max
    row[C_X_AT_MAX] = x_at
    row[C_EXCEED_TIME] = carry[K_EXCEED_TIME]
    row[C_EXCEEDANCES] = carry[K_EXCEEDANCES]


@njit(cache=True)
def _check(X, model, sway):
    """Non-finite state, or growth beyond physical bounds. The building may carry the car and rope by up to
    |sway| (psi <= 1), so the bounds are on the motion beyond that."""
    s = 0.0
    for i in range(X.size):
        s += X[i]
    if not np.isfinite(s):
        return STATUS_NONFINITE
    N = model.n_seg
    carried = abs(sway)
    if abs(X[N - 1]) > MAX_CAR_Y + carried or abs(X[N]) > MAX_THETA:
        return STATUS_GROWTH
    for i in range(N - 1):
        if abs(X[i]) > MAX_ROPE_Q + carried:
            return STATUS_GROWTH
    return STATUS_OK


ADVANCE_BUFFERS = 7
"""Rows of the state scratch of :func:`advance_in`: (ADVANCE_BUFFERS, n) for the swapped state buffers."""


@njit(cache=True)
def advance(X_io, V_io, A_io, A_prev_io, carry, shoes, n_steps, dt, inputs, record_every, model, psi, phi,
            split_min, ratio_power, records):
    """Take ``n_steps`` Zhai steps of length ``dt`` [s]; returns (status, records written).

    ``inputs`` holds the input vector at t + k dt, k = 0 ... n_steps (linear
    interpolation inside a step). State arrays, ``carry`` and ``shoes`` (the shoe data of the current state) are
    updated in place. :func:`advance_in` with new scratch arrays.
    """
    phi_up, phi_low, z_cache = system.new_scratch(model.n_modes)
    status, n_rec = advance_in(X_io, V_io, A_io, A_prev_io, carry, shoes, n_steps, dt, inputs, record_every, model,
                               psi, phi, split_min, ratio_power, records, np.empty((ADVANCE_BUFFERS, X_io.size)),
                               np.empty_like(shoes), phi_up, phi_low, z_cache, np.empty(inputs.shape[1]))
    return status, n_rec


@njit(cache=True)
def advance_in(X_io, V_io, A_io, A_prev_io, carry, shoes_io, n_steps, dt, inputs, record_every, model, psi, phi,
               split_min, ratio_power, records, buffers, shoes_buffer, phi_up, phi_low, z_cache, inp):
    """:func:`advance` on scratch arrays the caller passes (it allocates nothing, so that it compiles to code that
    needs no runtime): ``buffers`` (ADVANCE_BUFFERS, n), ``shoes_buffer`` like ``shoes_io``, ``phi_up`` and
    ``phi_low`` (n_modes,), ``z_cache`` (system.Z_CACHE_SIZE,), ``inp`` (7,). Returns (status, records written);
    the shoe data of the final state are in ``shoes_io``."""
    n = X_io.size
    # work on swapped buffers (no copies per step); copied back on exit
    X, V, A, A_prev, Xn, Vn, An = buffers[0], buffers[1], buffers[2], buffers[3], buffers[4], buffers[5], buffers[6]
    for i in range(n):
        X[i], V[i], A[i], A_prev[i] = X_io[i], V_io[i], A_io[i], A_prev_io[i]
    system.reset_z_cache(z_cache)
    shoes, shoes_new = shoes_io, shoes_buffer
    swapped = False
    n_rec = 0
    status = STATUS_OK
    F_rope = 0.0
    for k in range(n_steps):
        done = 0.0  # fraction of this step already taken
        n_split = 0
        while done < 1.0:
            h = (1.0 - done) * dt
            r = zhai.step_weight(h, carry[K_DTPREV], ratio_power)
            zhai.predict(X, V, A, A_prev, h, r, psi, phi, Xn, Vn)
            for j in range(inp.size):
                inp[j] = inputs[k + 1, j]
            F_rope = system.accelerations(Xn, Vn, inp, model, phi_up, phi_low, z_cache, shoes_new, An)
            # breakpoints (MODEL.md §9): split at the first lift-off / plate crossing inside the step
            alpha = 1.0
            for s in range(4):
                a1 = zhai.crossing_fraction(carry[K_DMOLD + s], shoes_new[s, S_MODAL], shoes_new[s, S_LIFT])
                a2 = zhai.crossing_fraction(carry[K_DMOLD + s], shoes_new[s, S_MODAL], shoes_new[s, S_PLATE])
                alpha = min(alpha, a1, a2)
            if zhai.accept_split(alpha, h, dt, n_split, split_min):
                h = alpha * h
                r = zhai.step_weight(h, carry[K_DTPREV], ratio_power)
                zhai.predict(X, V, A, A_prev, h, r, psi, phi, Xn, Vn)
                _input_at(inputs, k, done + h / dt, inp)
                F_rope = system.accelerations(Xn, Vn, inp, model, phi_up, phi_low, z_cache, shoes_new, An)
                n_split += 1
                carry[K_SPLITS] += 1.0
            # accept the (sub)step
            for s in range(4):
                carry[K_JF + s] += 0.5 * (carry[K_FPREV + s] + shoes_new[s, S_FORCE]) * h
                carry[K_JP + s] += 0.5 * (carry[K_PPREV + s] + shoes_new[s, S_P]) * h
                carry[K_FPREV + s] = shoes_new[s, S_FORCE]
                carry[K_PPREV + s] = shoes_new[s, S_P]
                carry[K_DMOLD + s] = shoes_new[s, S_MODAL]
            carry[K_UNCONVERGED] += max(shoes_new[0, S_UNCONVERGED], shoes_new[1, S_UNCONVERGED])  # UL, UR: both rails
            X, Xn = Xn, X
            V, Vn = Vn, V
            A_prev, A, An = A, An, A_prev
            shoes, shoes_new = shoes_new, shoes
            swapped = not swapped
            carry[K_DTPREV] = h
            done = zhai.fraction_done(done, h, dt)
        carry[K_STEPS] += 1.0
        carry[K_NSTEPS] += 1.0
        carry[K_T] = carry[K_T0] + carry[K_STEPS] * dt
        if (k + 1) % record_every == 0:
            status = _check(X, model, inputs[k + 1, I_Y_ROOF])
            if status != STATUS_OK:
                break
            _record(records[n_rec], carry[K_T], X, A, inputs[k + 1], shoes, F_rope, carry, model)
            n_rec += 1
    for i in range(n):
        X_io[i], V_io[i], A_io[i], A_prev_io[i] = X[i], V[i], A[i], A_prev[i]
    if swapped:  # after the swaps the shoe data are in the other buffer
        for i in range(shoes_io.shape[0]):
            for j in range(shoes_io.shape[1]):
                shoes_io[i, j] = shoes[i, j]
    return status, n_rec


@njit(cache=True)
def start_state(X, V, A, A_prev, shoes, carry, inp, model, t0, first_dt, t0_block, clearance, phi_up, phi_low, z_cache,
                row):
    """The start of a run at rest from the state X under the inputs ``inp`` (7,) at ``t0`` [s]: sets the
    velocities V to zero and fills the accelerations A and A_prev (a one-step start: psi = phi = 0 on the first
    step), the shoe data, ``carry`` (zeroed; the previous step ``first_dt`` [s], the block start ``t0_block``
    [s], Parameters.clearance ``clearance`` [m]) and the output row ``row`` (N_COLS,). Allocates nothing;
    scratch as :func:`advance_in`."""
    for i in range(carry.size):
        carry[i] = 0.0
    for i in range(X.size):
        V[i] = 0.0
    system.reset_z_cache(z_cache)
    F_rope = system.accelerations(X, V, inp, model, phi_up, phi_low, z_cache, shoes, A)
    for i in range(X.size):
        A_prev[i] = A[i]
    carry[K_T] = t0
    carry[K_T0] = t0_block
    carry[K_CLEARANCE] = clearance
    carry[K_T_RECORD] = t0
    carry[K_DTPREV] = first_dt
    carry[K_DT] = first_dt
    for s in range(4):
        carry[K_FPREV + s] = shoes[s, S_FORCE]
        carry[K_PPREV + s] = shoes[s, S_P]
        carry[K_DMOLD + s] = shoes[s, S_MODAL]
    _record(row, t0, X, A, inp, shoes, F_rope, carry, model)


InputFn = Callable[[np.ndarray], np.ndarray]
"""Maps an array of times [s] to an (n, 7) array of inputs in the order of :data:`system.INPUTS`."""


@njit(cache=True)
def _contact_omega(node_z, lookup, step, phi, residual, residual_bracket, heights, k_plate, inv_car):
    """Upper estimate of the plate-contact circular frequency over shoe ``heights`` [rad/s].

    The plate spring k_e + k_cr in series with the residual rail flexibility R,
    acting on the kept rail modes (inverse modal mass sum phi_n^2) and the car.
    """
    ph = np.empty(phi.shape[1])
    z_cache = np.full(1, system.Z_UNSET)
    omega = 0.0
    for z in heights:
        z_cache[0] = system.Z_UNSET
        e, n1, n2, n3, n4, _ = system._rail_point(node_z, lookup, step, phi, residual_bracket, z, ph, z_cache, 0)
        R = system._residual_between(residual, e, n1, n2, n3, n4, e, n1, n2, n3, n4)
        k = k_plate / (1.0 + R * k_plate)
        omega = max(omega, math.sqrt(k * (np.sum(ph * ph) + inv_car)))
    return omega


def stability_bound(params: Parameters, model: system.Model, l_min: float, l_max: float,
                    a_min: float = -A_MAX_LIMIT) -> tuple[float, str]:
    """Largest stable Zhai step [s] for rope lengths in [l_min, l_max], and what limits it.

    Bounds the highest circular frequency of the discrete system from above:
    the rope's tridiagonal stiffness by Gershgorin at the shortest rope (tension at the most
    negative drive acceleration ``a_min`` [m/s2], default the profile limit -1.5), the
    highest kept rail mode, and a shoe with its retainer plate on the rail (the
    series stiffness of k_e + k_cr and the residual rail flexibility, acting on
    the kept rail modes and the car) anywhere in the travelled range. With
    breakpoint splitting on, the limit is the split-safe one of
    :func:`elevator_sway.zhai.split_stability_limit` (about 1/w), else Zhai's 2/w.
    """
    h = 1.0 / model.n_seg
    seg = l_min * h
    T_max = (model.m_car + model.rho * l_min) * (model.g - min(a_min, 0.0))
    omega_rope = math.sqrt(4.0 * T_max / (model.rho * seg * seg))
    omega_rail = math.sqrt(float(model.omega2.max()))
    # the heights the shoes visit: upper shoes at H - l, lower shoes h_T + h_B below them
    upper = np.linspace(params.H - l_max, params.H - l_min, 200 if l_max > l_min else 1)
    heights = np.concatenate([upper, upper - params.h_T - params.h_B])
    inv_car = 1.0 / model.m_car + max(model.h_T, model.h_B) ** 2 / model.J_car
    omega_contact = _contact_omega(model.node_z, model.elem_lookup, model.lookup_step, model.phi, model.residual,
                                   model.residual_bracket, heights, model.k_e + model.k_cr, inv_car)
    candidates = {"rope segments": omega_rope, "highest rail mode": omega_rail,
                  "retainer-plate contact": omega_contact}
    limiter = max(candidates, key=candidates.get)
    omega_max = candidates[limiter]
    if params.zhai_split_min >= 0.5:  # no step is ever split: the uniform Zhai limit
        return zhai.stability_limit(omega_max, 0.0, params.zhai_psi, params.zhai_phi), limiter
    return zhai.split_stability_limit(omega_max, params.zhai_psi, params.zhai_phi, params.zhai_ratio_power), limiter


def automatic_dt(dt_max: float, output_interval: float, dt_cap: float, safety: float = 0.9) -> float:
    """The automatic step [s]: the largest output_interval / k (k = 1, 2, ...) not above min(dt_cap, safety dt_max)."""
    limit = min(dt_cap, safety * dt_max)
    k = max(1, math.ceil(output_interval / limit - 1e-9))
    return output_interval / k


def choose_dt(params: Parameters, bound: float, limiter: str, where: str = "of this run") -> float:
    """The Zhai step [s] under the stability bound ``bound`` [s] (set by ``limiter``): with ``params.dt`` > 0
    the largest output_interval / k not above dt, with dt = 0 :func:`automatic_dt`; the steps divide the output
    interval, so the records stay on their grid. Raises ParameterError if a fixed dt exceeds the bound
    (``where`` says for what, e.g. "at rope lengths [a, b] m")."""
    if params.dt <= 0:
        return automatic_dt(bound, params.output_interval, params.dt_cap)
    if params.dt > bound:
        raise ParameterError(
            f"dt = {params.dt:g} s exceeds the stability bound {bound:.4g} s {where} (set by the {limiter}; "
            f"MODEL.md §9): choose dt <= {bound:.4g} s, or dt = 0 (automatic)")
    return params.output_interval / math.ceil(params.output_interval / params.dt - 1e-9)


class Solver:
    """Integrates the coupled model from a parked, preloaded equilibrium at rope length ``l0`` [m].

    Parameters
    ----------
    params : Parameters
    l0 : float
        Rope length at t0 [m] (the car's starting position).
    l_range : (float, float), optional
        Range of rope lengths the run will visit [m], for the stability bound
        (default: the whole hoistway).
    t0 : float
        Start time [s].
    inputs0 : array (7,), optional
        Inputs at t0 (default: car at rest at l0, no sway, no actuator).
    feedback : (gain, reference), optional
        Active-guide state feedback (:func:`elevator_sway.system.with_feedback`).
    """

    def __init__(self, params: Parameters, l0: float, l_range: tuple[float, float] | None = None, t0: float = 0.0,
                 inputs0: np.ndarray | None = None, feedback=None) -> None:
        self.params = params
        rope.rope_length_bounds_check(l0, params)
        self.model = system.build_model(params)
        if feedback is not None:
            self.model = system.with_feedback(self.model, *feedback)
        self.layout = system.layout(self.model.n_seg, self.model.n_modes)
        lo, hi = l_range if l_range is not None else (params.rope_length_min, params.rope_length_max)
        self.dt_max, self.dt_limiter = stability_bound(params, self.model, min(lo, l0), max(hi, l0))
        if not self.dt_max >= MIN_STABLE_DT:
            raise ParameterError(
                f"the stability bound of these parameters is {self.dt_max:.3g} s (set by the {self.dt_limiter}), "
                f"below {MIN_STABLE_DT:g} s: the system is too stiff to integrate in reasonable time; check "
                "rho_rope, n_rope_segments, k_cr, the rail parameters and the rope lengths")
        self.dt = choose_dt(params, self.dt_max, self.dt_limiter)
        if params.dt > 0 and abs(self.dt - params.dt) > 1e-12 * params.dt:
            warnings.warn(f"dt = {params.dt:g} s does not divide output_interval = {params.output_interval:g} s; "
                          f"using dt = {self.dt:.6g} s (output_interval / {round(params.output_interval / self.dt)})",
                          stacklevel=2)
        self.adaptive = params.dt == 0
        self.t_start = t0
        first_dt = self.dt
        if self.adaptive:
            self.dt = math.inf  # becomes the smallest step the blocks have used
        self.X = system.static_equilibrium(params, self.model, l0)
        self.V = np.zeros_like(self.X)
        self.A = np.zeros_like(self.X)
        self.shoes = np.zeros((4, len(system.SHOE_FIELDS)))
        if inputs0 is None:
            inp = np.zeros(len(system.INPUTS))
            inp[I_L] = l0
        else:
            inp = np.asarray(inputs0, float)
        self._check_inputs(np.array([t0]), inp[None, :])
        self.A_prev = np.zeros_like(self.X)
        self.carry = np.zeros(CARRY_SIZE)
        self.initial_record = np.empty(N_COLS)
        try:
            start_state(self.X, self.V, self.A, self.A_prev, self.shoes, self.carry, inp, self.model, t0, first_dt,
                        t0 - ADAPT_BLOCK if self.adaptive else t0, params.clearance,
                        *system.new_scratch(self.model.n_modes),
                        self.initial_record)
        except ZeroDivisionError:
            raise ParameterError("the parameters give a degenerate system (a division by zero in the assembly); "
                                 "check the stiffnesses, masses and lengths") from None

    @property
    def time(self) -> float:
        """Current time [s]."""
        return float(self.carry[K_T])

    @property
    def unconverged_steps(self) -> int:
        """Accepted (sub)steps so far in which the coupled solve of a rail's two shoes
        (:func:`elevator_sway.shoe.solve_pair`) stopped before its branches were consistent."""
        return int(self.carry[K_UNCONVERGED])

    def _check_inputs(self, t: np.ndarray, inp: np.ndarray) -> None:
        """Raise :class:`InputError` for the first input of the rows ``inp`` (at times ``t`` [s]) that breaks
        the rule of :mod:`elevator_sway.inputs`."""
        i, rule, column = first_broken_input(inp, *input_limits(self.params))
        if rule != INPUT_OK:
            raise input_error(rule, column, inp[i], self.params, float(t[i]))

    def _block_step(self, t_from: float, t_to: float, input_fn: InputFn) -> float:
        """The automatic step [s] for the block [t_from, t_to]: from the bound of the rope lengths it visits."""
        p = self.params
        t = np.linspace(t_from, t_to, max(2, int(round((t_to - t_from) / p.output_interval)) + 1))
        inputs = np.asarray(input_fn(t), dtype=float)
        self._check_inputs(t, inputs)  # names a bad input before it can shape the step
        l, a = inputs[:, I_L], inputs[:, I_A]
        margin = 0.5 * p.output_interval * float(np.max(np.abs(np.diff(l)), initial=0.0)) / (t[1] - t[0])
        lo = max(p.rope_length_min, float(l.min()) - margin)
        hi = min(p.rope_length_max, float(l.max()) + margin)
        bound, limiter = stability_bound(p, self.model, lo, hi, min(float(a.min()), -A_MAX_LIMIT))
        return choose_dt(p, bound, limiter)  # (dt = 0 here: the automatic step)

    def run(self, t_end: float, input_fn: InputFn, chunk_steps: int = 4000, on_chunk=None) -> np.ndarray:
        """Advance to ``t_end`` [s]; returns the records (rows of :data:`COLUMNS`) after the current time.

        With the automatic step (dt = 0) each :data:`ADAPT_BLOCK` of time gets the largest safe step for
        the rope lengths it visits (the steps always divide the output interval, so the records stay on
        their grid). ``on_chunk(t)`` is called after every chunk (for progress bars).
        """
        out = []
        while True:
            time_now = self.time
            if self.adaptive:
                block = math.floor((time_now - self.t_start) / ADAPT_BLOCK + 1e-9)
                block_start = self.t_start + block * ADAPT_BLOCK
                block_end = block_start + ADAPT_BLOCK
                if abs(time_now - block_start) < 1e-9 * ADAPT_BLOCK and self.carry[K_T0] != block_start:
                    # a new block: new origin, new step
                    dt_new = self._block_step(block_start, block_end, input_fn)
                    self.carry[K_T0] = block_start
                    self.carry[K_STEPS] = 0.0
                    self.carry[K_DT] = dt_new
                    self.dt = min(self.dt, dt_new)
                segment_end = min(t_end, block_end)
            else:
                segment_end = t_end
            dt = float(self.carry[K_DT])
            n_total = int(round((segment_end - time_now) / dt))
            if n_total <= 0:
                break
            out.extend(self._run_steps(n_total, dt, input_fn, chunk_steps, on_chunk))
            if segment_end >= t_end - 0.5 * dt:
                break
        return np.concatenate(out) if out else np.empty((0, N_COLS))

    def _run_steps(self, n_total: int, dt: float, input_fn: InputFn, chunk_steps: int, on_chunk) -> list:
        p = self.params
        record_every = max(1, int(round(p.output_interval / dt)))
        chunk = max(record_every, (chunk_steps // record_every) * record_every)
        out = []
        done = 0
        while done < n_total:
            n = min(chunk, n_total - done)
            t = self.carry[K_T0] + dt * (self.carry[K_STEPS] + np.arange(n + 1))
            inputs = np.ascontiguousarray(input_fn(t), dtype=float)
            if inputs.shape != (n + 1, len(system.INPUTS)):
                raise InputError(f"input function returned shape {inputs.shape}, expected {(n + 1, 7)}")
            self._check_inputs(t, inputs)
            records = np.empty((n // record_every + 1, N_COLS))
            self._advance_chunk(n, dt, inputs, record_every, records, out)
            done += n
            if on_chunk is not None:
                on_chunk(self.time)
        return out

    def _advance_chunk(self, n: int, dt: float, inputs: np.ndarray, record_every: int, records: np.ndarray,
                       out: list | None = None) -> int:
        """Run the kernel for ``n`` steps; returns the rows recorded. Raises DivergenceError on a bad status
        (after appending the good rows to ``out``)."""
        p = self.params
        try:
            status, n_rec = advance(self.X, self.V, self.A, self.A_prev, self.carry, self.shoes, n, dt, inputs,
                                    record_every, self.model, p.zhai_psi, p.zhai_phi, p.zhai_split_min,
                                    p.zhai_ratio_power, records)  # (self.shoes in place)
        except ZeroDivisionError:
            raise DivergenceError(f"the integration met a division by zero near t = {self.time:.4f} s; "
                                  "the state or the inputs left the model's range") from None
        if out is not None:
            out.append(records[:n_rec])
        if status != STATUS_OK:
            what = "non-finite" if status == STATUS_NONFINITE else "beyond physical bounds"
            raise DivergenceError(
                f"the integration diverged ({what} state) near t = {self.time:.4f} s with dt = {dt:g} s "
                f"(stability bound {self.dt_max:.4g} s, set by the {self.dt_limiter}); reduce dt or check "
                "the inputs")
        return n_rec

    def get_state(self) -> dict[str, np.ndarray]:
        """A copy of the complete internal state (for checkpoints and FMU state)."""
        return {k: getattr(self, k).copy() for k in ("X", "V", "A", "A_prev", "carry", "shoes")}

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        """Restore a state returned by :meth:`get_state`."""
        for k, v in state.items():
            getattr(self, k)[...] = v
