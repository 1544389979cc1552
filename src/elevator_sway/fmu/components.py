"""Co-simulation components: the models behind the three FMUs, free of any FMI code.

Each component is initialised once, then advanced one communication step at a
time from the inputs at the step's start, and reports its outputs at the
step's end. The FMU adapters in ``fmu_src/`` only map FMI variables onto these.

- :class:`ElevatorComponent`  rope, car, shoes and rails (MODEL.md §3-§7, §9), driven by the roof sway and the
  car's motion. Inside a communication step it takes its own Zhai steps and carries the inputs forward with
  their rates (drive.l with drive.v and drive.a, building.y_roof with building.v_roof) instead of holding them.
- :class:`BuildingComponent`  the roof motion: the paper's sine (MODEL.md §7), or the building's fundamental
  mode as a damped oscillator driven by a ground acceleration (earthquake) and a modal wind force.
- :class:`DriveComponent`     the seven-stage run (MODEL.md §8).
"""
from __future__ import annotations

import math
import numbers

import numpy as np

from .. import rail, system
from ..building import CUBIC_PARTICIPATION, DEFAULT_MODAL_MASS, MAX_GROUND_ACCELERATION, sine_phase_refusal
from ..experiments import ParkedDrive
from ..inputs import INPUT_OK, N_INPUTS, input_error, input_limits, input_rule_broken
from ..parameters import ParameterError, Parameters
from ..profile import (
    A_MAX_LIMIT,
    PROFILE_OK,
    PROFILE_TABLE_SIZE,
    Profile,
    profile_error,
    stage_times_code,
)
from ..slots import indices
from ..solver import (
    COLUMNS,
    K_CLEARANCE,
    K_DMOLD,
    K_DT,
    K_FPREV,
    K_PPREV,
    STATUS_NONFINITE,
    DivergenceError,
    InputError,
    Solver,
    choose_dt,
    stability_bound,
)
from . import kernels
from .fastpath import DECLINED, DIVERGED, DONE, IN_PROGRESS, NEED_SETUP, PLANNED, ArrayTable, pack_model
from .kernels import dt_key

__all__ = ["check_step", "FIXED_PARAMETERS", "RAIL_PARAMETERS", "ElevatorComponent", "BuildingComponent",
           "DriveComponent", "ELEVATOR_OUTPUTS", "CUBIC_PARTICIPATION"]

_L, _V, _A = indices(system.INPUTS, "drive.l", "drive.v", "drive.a")

ELEVATOR_OUTPUTS = [c for c in COLUMNS if c not in ("time", "drive.l", "drive.v", "drive.a", "building.y_roof")]
"""Output columns of the elevator component (the recorded columns less time and the echoed inputs)."""


class ElevatorComponent:
    """Rope, car, roller guide shoes and guide rails as a co-simulation component.

    Parameters
    ----------
    params : Parameters
        Physical and numerical parameters (``dt = 0``: the step is chosen afresh every communication step from
        the stability bound of the rope lengths that step visits, at most ``dt_cap``).
    inputs : array (7,)
        Inputs at the start time in the order of :data:`elevator_sway.system.INPUTS`:
        building.y_roof [m], building.v_roof [m/s], drive.l [m], drive.v [m/s], drive.a [m/s2],
        actuator.F [N], actuator.M [N.m]. The car starts parked and preloaded at rope length drive.l.
    t0 : float
        Start time [s].

    Inside a communication step [t, t + h] the inputs given at t are carried forward as
    y_roof + v_roof tau, l + v tau + a tau^2 / 2, v + a tau (the actuator is held), and blended from the values
    the component had reached at t, so that no input jumps between steps (the blend vanishes at t + h).

    Every value a step touches lives in the arrays of :attr:`table` (the inputs :attr:`u`, the output row
    :attr:`row` over :data:`~elevator_sway.solver.COLUMNS`, the solver's state), and the step itself is the
    compiled :func:`elevator_sway.fmu.kernels.elevator_step`, which the FMU's C shim can call without Python.
    """

    DT_CAPACITY = 4096
    """Cached Zhai steps (one per range of rope lengths on the 0.5 m grid) before the cache starts afresh."""

    def __init__(self, params: Parameters, inputs, t0: float = 0.0) -> None:
        u = np.array(inputs, dtype=float).reshape(N_INPUTS)
        self.params = params
        # the stability bound is checked step by step for the rope lengths each step visits
        self.solver = Solver(params.replace(dt=0.0), float(u[_L]), l_range=(u[_L], u[_L]), t0=t0, inputs0=u)
        self._l_bounds = (params.rope_length_min, params.rope_length_max)
        self.u = u  # inputs given at the start of the next step
        self.reached = u.copy()  # input values at the current time, as the component used them
        self.row = self.solver.initial_record.copy()
        l_lo, l_hi, g, rho, m_car = input_limits(params)
        cfg = {"psi": params.zhai_psi, "phi": params.zhai_phi, "split_min": params.zhai_split_min,
               "ratio_power": params.zhai_ratio_power, "l_lo": l_lo, "l_hi": l_hi, "g": g, "rho": rho, "m_car": m_car}
        self.cfg = np.array([cfg[name] for name in kernels.ELEVATOR_CFG])
        self.work = np.zeros(kernels.W_SIZE)
        self.work[kernels.W_MIN_DT] = math.inf
        self.dt_table = np.zeros((self.DT_CAPACITY, 4))
        table = ArrayTable()
        pack_model(table, self.solver.model)
        s = self.solver
        arrays = {"X": s.X, "V": s.V, "A": s.A, "A_prev": s.A_prev, "carry": s.carry, "shoes": s.shoes, "u": self.u,
                  "reached": self.reached, "row": self.row, "cfg": self.cfg, "work": self.work,
                  "dt_table": self.dt_table, **kernels.elevator_scratch(s.X.size, s.model.n_modes)}
        for name in kernels.ELEVATOR_ARRAYS:
            table.add(arrays[name])
        self.table = table.packed()
        self._arrays = table  # keeps the arrays behind the addresses referenced
        # a fixed dt too large for the start is refused here
        self._add_dt(*dt_key(u[_L], u[_L], u[_A], *self._l_bounds, u[_V] == 0.0 and u[_A] == 0.0))

    fast_step = kernels.ELEVATOR_FAST
    """Address of the compiled step (C signature :data:`~elevator_sway.fmu.fastpath.STEP_SIGNATURE`) on :attr:`table`."""

    @property
    def time(self) -> float:
        """Current time [s]."""
        return self.solver.time

    @property
    def outputs(self) -> dict[str, float]:
        """The outputs at the current time over :data:`~elevator_sway.solver.COLUMNS` (SI units)."""
        return dict(zip(COLUMNS, self.row.tolist()))

    def _add_dt(self, lo: float, hi: float, a_min: float) -> float:
        """Compute and cache the Zhai step [s] for rope lengths in [lo, hi] at accelerations down to ``a_min``.

        The same rule as the library's runs: output_interval / k, the largest not above dt (dt > 0) or
        min(dt_cap, 0.9 x the stability bound) (dt = 0), so that a communication step that is a multiple of
        the output interval takes the monolithic run's steps. A fixed dt above the bound raises ParameterError.
        """
        bound, limiter = stability_bound(self.params, self.solver.model, lo, hi, a_min)
        step = choose_dt(self.params, bound, limiter, f"at rope lengths [{lo:g}, {hi:g}] m")
        n = int(self.work[kernels.W_N_DT])
        if n >= self.DT_CAPACITY:
            n = 0
        self.dt_table[n] = (lo, hi, a_min, step)
        self.work[kernels.W_N_DT] = n + 1
        return step

    def check_inputs(self, u) -> None:
        """Raise :class:`~elevator_sway.solver.InputError` naming the first input (7,) the model cannot take (the
        compiled rule of :mod:`elevator_sway.inputs`, which the compiled step applies too)."""
        u = np.asarray(u, dtype=float).reshape(N_INPUTS)
        rule, column = input_rule_broken(u, *input_limits(self.params))
        if rule != INPUT_OK:
            raise input_error(rule, column, u, self.params)

    def _raise_pending(self) -> None:
        status = self.work[kernels.W_STATUS]
        if status == 0.0:
            return
        if status == IN_PROGRESS:
            what = "the compiled step stopped part way (a division by zero: the state or inputs left the model)"
        else:
            what = "non-finite state" if status == STATUS_NONFINITE else "state beyond physical bounds"
        s = self.solver
        raise DivergenceError(f"the integration diverged ({what}) near t = {s.time:.4f} s with dt = "
                              f"{s.carry[K_DT]:g} s (stability bound {s.dt_max:.4g} s, set by the {s.dt_limiter}); "
                              "reduce dt or check the inputs")

    def step(self, t: float, h: float, inputs=None) -> dict[str, float]:
        """Advance from ``t`` to ``t + h`` [s] with the inputs ``inputs`` (7,) given at ``t`` (None: :attr:`u`).

        Returns the outputs at t + h (a dict over :data:`elevator_sway.solver.COLUMNS`, SI units).
        Raises :class:`~elevator_sway.solver.InputError` (names the input) or
        :class:`~elevator_sway.solver.DivergenceError`.
        """
        if inputs is not None:
            self.u[:] = np.asarray(inputs, dtype=float).reshape(N_INPUTS)
        self._raise_pending()
        check_step(t, h, self.time)
        self.check_inputs(self.u)
        for _ in range(3):
            try:
                code = kernels.elevator_step(self.table, float(t), float(h))
            except ZeroDivisionError:
                self.work[kernels.W_STATUS] = IN_PROGRESS
                code = DIVERGED
            if code == DONE:
                return self.outputs
            if code == NEED_SETUP:
                self._add_dt(*self.work[kernels.W_KEY:kernels.W_KEY + 3].tolist())
            elif code == DECLINED:
                self.check_inputs(self.work[kernels.W_END:kernels.W_END + N_INPUTS])
                raise InputError("the inputs carried forward over the step leave the model's range")
            else:
                self._raise_pending()
        raise RuntimeError("the elevator step found no cached stability bound after computing it")

    def continued(self, params: Parameters) -> ElevatorComponent:
        """A component with the parameters ``params`` that continues from this one's current state.

        For a parameter change between communication points (FMI tunable parameters); only the building height
        ``H`` must stay (:data:`FIXED_PARAMETERS`). With the same rope segments and rails the state carries over
        unchanged and the new parameters act from the next step on, as an input jump would. A new N
        (``n_rope_segments``) re-samples the rope's displacement and velocity on the new grid (linear between
        the nodes; the ends are the sheave and the hitch). A new rail (``n_rail_modes``, ``E_rail``, ``I_rail``,
        ``rho_rail``, ``k_b``, ``l_span``, ``rail_elements_per_span``) keeps the rails' displacement and
        velocity: their DOF motion u (the kept modes plus the dropped modes' static response to the sway and the
        shoe forces), Hermite-interpolated onto the new mesh if it differs, is projected onto the new
        mass-normalised modes, q = Phi_new^T M_new u. The accelerations are then those of the new model at that
        state. Raises ParameterError for a change of ``H``, a dt the new model cannot take, or a car outside
        the new hoistway.
        """
        old, p0 = self.solver, self.params
        for name in FIXED_PARAMETERS:
            if getattr(params, name) != getattr(p0, name):
                raise ParameterError(f"{name} cannot change during a run: it is the building's height, which fixes "
                                     "the rails' length and the sheave from which drive.l is measured (set it "
                                     "before initialisation, or use fmi2Reset)")
        l, lo, hi = float(self.reached[_L]), params.rope_length_min, params.rope_length_max
        if not lo - 1e-9 <= l <= hi + 1e-9:
            changed = [n for n in ("n_landings", "storey_height", "h_T", "h_B") if getattr(params, n) != getattr(p0, n)]
            what = " and ".join(f"{n} = {getattr(params, n):g}" for n in changed) or "these parameters"
            raise ParameterError(f"with {what} the hoistway's rope lengths are [{lo:g}, {hi:g}] m: the car, at "
                                 f"drive.l = {l:.6g} m, would be outside it")
        new = ElevatorComponent(params, self.reached, t0=self.time)
        s = new.solver
        s.carry[:] = old.carry
        s.carry[K_CLEARANCE] = params.clearance  # (the exceedances so far carry over)
        new.u[:], new.row[:] = self.u, self.row
        new.work[kernels.W_MIN_DT] = self.work[kernels.W_MIN_DT]
        same_rail = all(getattr(params, n) == getattr(p0, n) for n in RAIL_PARAMETERS)
        if params.n_rope_segments == p0.n_rope_segments and same_rail:
            for name in ("X", "V", "A", "A_prev", "shoes"):
                getattr(s, name)[...] = getattr(old, name)
            return new
        s.X[:] = _mapped_state(old.X, self, new, velocity=False)
        s.V[:] = _mapped_state(old.V, self, new, velocity=True)
        system.accelerations(s.X, s.V, self.reached, s.model, *system.new_scratch(s.model.n_modes), s.shoes, s.A)
        s.A_prev[:] = s.A  # one-step restart, as at the start of a run
        s.carry[K_FPREV:K_FPREV + 4] = s.shoes[:, system.S_FORCE]
        s.carry[K_PPREV:K_PPREV + 4] = s.shoes[:, system.S_P]
        s.carry[K_DMOLD:K_DMOLD + 4] = s.shoes[:, system.S_MODAL]
        return new

    def get_state(self) -> dict[str, np.ndarray]:
        """An independent copy of the complete internal state (arrays) for FMU state save/restore."""
        state = self.solver.get_state()
        state.update(u=self.u.copy(), reached=self.reached.copy(), row=self.row.copy(),
                     status=self.work[[kernels.W_STATUS, kernels.W_MIN_DT]].copy())
        return state

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        """Restore a state from :meth:`get_state` (the same parameters), in place."""
        state = {k: np.asarray(v, dtype=float) for k, v in state.items()}
        self.u[:], self.reached[:], self.row[:] = state.pop("u"), state.pop("reached"), state.pop("row")
        self.work[[kernels.W_STATUS, kernels.W_MIN_DT]] = state.pop("status")
        self.solver.set_state(state)

    @property
    def dt(self) -> float:
        """Smallest Zhai step taken so far [s] (inf before the first step)."""
        return float(self.work[kernels.W_MIN_DT])

    @property
    def last_dt(self) -> float:
        """Zhai step of the last communication step [s]."""
        return float(self.solver.carry[K_DT])


def check_step(t: float, h: float, now: float) -> None:
    """Raise :class:`~elevator_sway.solver.InputError` unless a component at time ``now`` [s] can step from
    ``t`` over ``h`` [s] (the rule of :func:`elevator_sway.fmu.kernels.step_ok`)."""
    if kernels.step_ok(float(t), float(h), float(now)):
        return
    if not (math.isfinite(h) and h > 0):
        raise InputError(f"communication step size = {h!r} s must be > 0")
    raise InputError(f"communication point t = {t!r} s does not match the component's time {now:.12g} s "
                     "(steps must follow each other without gaps)")


FIXED_PARAMETERS = ("H",)
"""Parameters that cannot change during a run (:meth:`ElevatorComponent.continued`): the building's height."""
RAIL_PARAMETERS = ("l_span", "rail_elements_per_span", "E_rail", "I_rail", "rho_rail", "k_b", "n_rail_modes")
"""Parameters that define the rails' modal model: a change projects the rails' motion onto the new modes."""


def _mapped_state(vec: np.ndarray, old: ElevatorComponent, new: ElevatorComponent, velocity: bool) -> np.ndarray:
    """The displacements (or velocities) ``vec`` of ``old``'s state vector on ``new``'s rope grid and rail modes."""
    lo, ln = old.solver.layout, new.solver.layout
    mo, mn = old.solver.model, new.solver.model
    out = np.zeros(ln.size)
    y, vy, *_ = old.reached
    out[ln.car_y], out[ln.car_theta] = vec[lo.car_y], vec[lo.car_theta]
    # the rope: nodes xi = i / N with the sheave (psi(H) Y) and the hitch (upper shoe level) at the ends
    sheave = mo.sheave_psi * (vy if velocity else y)
    hitch = vec[lo.car_y] + mo.h_T * vec[lo.car_theta]
    nodes = np.concatenate([[sheave], vec[lo.rope], [hitch]])
    out[ln.rope] = np.interp(np.arange(1, mn.n_seg) / mn.n_seg, np.arange(mo.n_seg + 1) / mo.n_seg, nodes)
    # the rails: their DOF motion (on the new mesh if it differs) projected onto the new mass-normalised modes;
    # all modes are M-orthogonal, so the new model's own residual part (of the modes it drops) is not counted twice
    r_new = rail.rail_model(new.params)
    for block, u in zip((ln.rail_left, ln.rail_right), _rail_motion(vec, old, velocity)):
        out[block] = rail.project_onto_modes(u, mo.node_z, r_new)
    return out


def _rail_motion(vec: np.ndarray, comp: ElevatorComponent, velocity: bool) -> tuple[np.ndarray, np.ndarray]:
    """The motion of the left and right rails' FE DOFs [m, rad] (or their rates) in ``comp``'s state ``vec``:
    the kept modes plus the static response of the dropped ones (residual flexibility, MODEL.md §6) to the roof
    sway and to the shoe forces. For the rates the shoe forces' own rate is left out (its residual response is
    quasi-static and small)."""
    m, lay = comp.solver.model, comp.solver.layout
    y, vy, l = comp.reached[0], comp.reached[1], comp.reached[2]
    left = m.phi @ vec[lay.rail_left] + m.residual_bracket * (vy if velocity else y)
    right = m.phi @ vec[lay.rail_right] + m.residual_bracket * (vy if velocity else y)
    if not velocity:
        z_up = m.H - l
        up = rail.point_load_dofs(m.node_z, m.elem_lookup, m.lookup_step, z_up)
        low = rail.point_load_dofs(m.node_z, m.elem_lookup, m.lookup_step, z_up - m.h_T - m.h_B)
        F = comp.solver.shoes[:, system.S_TOTAL]  # UL, UR, LL, LR; a left shoe loads its rail by -F
        left += m.residual @ (-F[0] * up - F[2] * low)
        right += m.residual @ (F[1] * up + F[3] * low)
    return left, right


class BuildingComponent:
    """Roof motion of the building: y_roof [m], v_roof [m/s], a_roof [m/s2].

    ``excitation = "sine"``: the paper's Y = A_roof sin(2 pi (t - t_start) / T1) from t_start on (MODEL.md §7).

    ``excitation = "modal"``: the fundamental mode as a damped oscillator in the roof displacement q relative to
    the ground, q'' + 2 zeta w q' + w^2 q = -participation a_g + F_wind / modal_mass, w = 2 pi / T1, with the
    ground acceleration a_g [m/s2] (an accelerogram) and a modal wind force F_wind [N] held over each
    communication step and the step solved exactly (the matrix exponential of the oscillator). ``record`` (an
    object with ``t`` [s] and ``a`` [m/s2], e.g. :class:`elevator_sway.ground_motion.GroundMotion`) is a ground
    acceleration record the component holds itself, added to ``ground.a``: held over each of its sample
    intervals and the step cut at its samples, as :class:`elevator_sway.building.ModalSway` takes it (on the
    record's grid the two agree bit for bit). The elevator
    model is written in the frame of the ground, so y_roof is the motion relative to the ground; the
    pseudo-inertia of the ground motion acting on the car and rope themselves is not part of MODEL.md.
    """

    def __init__(self, excitation: str = "sine", T1: float = 4.0, A_roof: float = 0.1, t_start: float = 0.0,
                 zeta: float = 0.02, participation: float = CUBIC_PARTICIPATION, modal_mass: float = DEFAULT_MODAL_MASS,
                 t0: float = 0.0, record=None) -> None:
        checks = {"T1": (T1, 0.2, 30.0), "A_roof": (A_roof, 0.0, 5.0), "t_start": (t_start, 0.0, 1e9),
                  "zeta": (zeta, 0.0, 0.99), "participation": (participation, 0.0, 10.0),
                  "modal_mass": (modal_mass, 1.0, 1e12)}
        for name, (value, lo, hi) in checks.items():
            if not (isinstance(value, (int, float)) and math.isfinite(value) and lo <= value <= hi):
                raise ParameterError(f"{name} = {value!r} is outside its range [{lo:g}, {hi:g}]")
        if excitation not in ("sine", "modal"):
            raise ParameterError(f"excitation = {excitation!r}: must be 'sine' or 'modal'")
        if record is not None and excitation != "modal":
            raise ParameterError("a ground record drives the modal building only: set excitation = 'modal' (the "
                                 "BuildingSway FMU: excitation = 2)")
        self.record = record
        self.excitation = excitation
        self.T1, self.A_roof, self.t_start, self.zeta = float(T1), float(A_roof), float(t_start), float(zeta)
        self.participation, self.modal_mass = float(participation), float(modal_mass)
        # the arrays of the compiled step (kernels.BUILDING_ARRAYS and their fields); t_ref, the time at which the
        # sine's phase is zero, is t_start, moved by a change of T1 (kernels.building_continue)
        self.cfg = np.zeros(len(kernels.BUILDING_CFG))
        kernels.building_configure(self.cfg, excitation == "modal", self.T1, self.A_roof, self.t_start, self.zeta,
                                   self.participation, self.modal_mass)
        self.cfg[kernels.BC_N_RECORD] = 0.0 if record is None else float(np.size(record.t))
        self.omega = float(self.cfg[kernels.BC_OMEGA])
        self.state = np.zeros(len(kernels.BUILDING_STATE))
        self.prop = np.zeros(kernels.BP_SIZE)
        kernels.building_start_state(self.state, self.prop, t0)
        self.inputs = np.zeros(len(kernels.BUILDING_IN))
        self.out = np.zeros(len(kernels.BUILDING_OUT))
        # the ground record (times [s], accelerations [m/s2]; one unused sample without a record)
        self.record_t = np.zeros(1) if record is None else np.array(record.t, dtype=np.float64)
        self.record_a = np.zeros(1) if record is None else np.array(record.a, dtype=np.float64)
        table = ArrayTable()
        arrays = {"cfg": self.cfg, "state": self.state, "in": self.inputs, "out": self.out, "prop": self.prop,
                  "record_t": self.record_t, "record_a": self.record_a}
        for name in kernels.BUILDING_ARRAYS:
            table.add(arrays[name])
        self.table = table.packed()
        self._arrays = table
        kernels.building_outputs(self.cfg, self.state, self.out)

    fast_step = kernels.BUILDING_FAST
    """Address of the compiled step on :attr:`table` (for the FMU's C shim)."""

    @property
    def time(self) -> float:
        """Current time [s]."""
        return float(self.state[kernels.BS_T])

    @property
    def q(self) -> np.ndarray:
        """(roof displacement [m], velocity [m/s]) relative to the ground (modal excitation)."""
        return self.state[[kernels.BS_Q, kernels.BS_Q_DOT]].copy()

    @property
    def outputs(self) -> dict[str, float]:
        """y_roof [m], v_roof [m/s], a_roof [m/s2] at the current time."""
        return dict(zip(kernels.BUILDING_OUT, self.out.tolist()))

    def _set_propagator(self, h: float) -> None:
        """The exact step of the oscillator over h (:func:`elevator_sway.building.oscillator_propagator`)."""
        kernels.building_set_propagator(self.cfg, self.prop, h)

    def step(self, t: float, h: float, ground_a: float | None = None, wind_force: float | None = None):
        """Advance from ``t`` to ``t + h`` [s]; ``ground_a`` [m/s2] and ``wind_force`` [N] are held over the step
        (None: the values in :attr:`inputs`).

        Returns the outputs y_roof [m], v_roof [m/s], a_roof [m/s2] at t + h.
        """
        if ground_a is not None:
            self.inputs[kernels.BI_GROUND_A] = ground_a
        if wind_force is not None:
            self.inputs[kernels.BI_WIND] = wind_force
        check_step(t, h, self.time)
        ground_a, wind_force = self.inputs.tolist()
        for name, value in (("ground.a", ground_a), ("wind.F", wind_force)):
            if not math.isfinite(value):
                raise ValueError(f"{name} = {value!r} is not finite")
        if abs(ground_a) > MAX_GROUND_ACCELERATION:
            raise ValueError(f"ground.a = {ground_a!r} m/s2 is outside [-{MAX_GROUND_ACCELERATION:g}, "
                             f"{MAX_GROUND_ACCELERATION:g}] m/s2 (10 g)")
        code = kernels.building_step(self.table, float(t), float(h))
        if code == NEED_SETUP:
            self._set_propagator(float(h))
            code = kernels.building_step(self.table, float(t), float(h))
        if code == DIVERGED:
            raise ValueError(f"the building model diverged at t = {t + h:.6g} s")
        if code == DECLINED and self.excitation == "sine":  # step and inputs checked above: the sine's phase
            raise ValueError(self._phase_refused(t + h))
        if code != DONE:
            raise ValueError(f"the building step from t = {t!r} s over h = {h!r} s was refused")
        return self.outputs

    def _phase_refused(self, t: float) -> str:
        """The message for a time t [s] at which the sine's phase w (t - t_ref) lies beyond elementary.TRIG_MAX
        (kernels.building_step declines it; the native FMU logs the same text): the phase, the limit, and the
        last time the sine building can reach at this T1."""
        return sine_phase_refusal(t, float(self.cfg[kernels.BC_T_REF]), float(self.cfg[kernels.BC_OMEGA]), self.T1)

    def continued(self, T1: float, A_roof: float, t_start: float, zeta: float, participation: float,
                  modal_mass: float) -> BuildingComponent:
        """A component with new parameters that continues from this one's current time and state (FMI tunable
        parameters; the excitation stays). Raises ParameterError for a value outside its range.

        Sine: a new period keeps the phase the sine has reached (the frequency changes, the roof does not jump),
        a new amplitude acts at once, and a new ``t_start`` restarts the sine there (zero before it). Modal: the
        roof's displacement and velocity carry over; the new period, damping, participation and modal mass act
        from the next step on.
        """
        new = BuildingComponent(self.excitation, T1, A_roof, t_start, zeta, participation, modal_mass, t0=self.time,
                                record=self.record)
        new.state[:], new.inputs[:], new.cfg[:] = self.state, self.inputs, self.cfg
        kernels.building_continue(new.cfg, new.state, new.prop, new.out, new.T1, new.A_roof, new.t_start, new.zeta,
                                  new.participation, new.modal_mass)
        return new

    def get_state(self) -> dict[str, np.ndarray]:
        return {"state": self.state.copy(), "inputs": self.inputs.copy(),
                "t_ref": self.cfg[kernels.BC_T_REF:kernels.BC_T_REF + 1].copy()}

    def set_state(self, state) -> None:
        saved = np.asarray(state["state"], dtype=float)
        self.state[:saved.size] = saved  # (a state saved before the record existed has no cursor)
        self.inputs[:] = np.asarray(state["inputs"], dtype=float)
        self.cfg[kernels.BC_T_REF] = float(np.asarray(state["t_ref"], dtype=float)[0]) if "t_ref" in state \
            else self.t_start
        kernels.building_outputs(self.cfg, self.state, self.out)


def _number(value, kinds=numbers.Real) -> float:
    """``value`` as a float for the compiled checks, NaN (refused there) if it is not one of ``kinds``."""
    return float(value) if isinstance(value, kinds) else math.nan


class DriveComponent:
    """The seven-stage run (MODEL.md §8): outputs l [m], v [m/s], a [m/s2], jerk [m/s3] at the current time,
    l_stop [m], the rope length at which the car will next be at rest, and l_brake [m], the nearest rope length
    at which it can come to rest within its limits (:func:`elevator_sway.fmu.kernels.drive_brake_point`).

    Parameters as :class:`elevator_sway.profile.Profile` (``direction`` "up" or "down"; the car stands at
    ``l_start`` until ``t_start`` and at the end of the run after it); ``parked``: the car stands at ``l_start``.
    A drive knows no building: the rope length must stay > 0, and the elevator refuses a length outside its own
    hoistway when it gets one.

    Its input ``command.l`` (:meth:`step`'s ``command``) is a target rope length [m] from the sway-control
    operation (:class:`elevator_sway.operation.SwayOperation`), 0 for none. The drive acts on a new command
    (:meth:`plan`): at rest with a run of its own (a run not yet started is cancelled); in flight it re-plans the
    run to stop there if the target lies at or beyond l_brake in the direction of travel (the run's own
    acceleration, deceleration and jerk; only its cruise is shortened or lengthened), else it finishes the run
    and then goes there. :attr:`history` lists every run it has followed.
    """

    def __init__(self, l_start: float = 167.4, l_total: float = 150.0, t_total: float = 36.0, v_max: float = 5.0,
                 a_max: float = 1.0, direction: str = "up", t_start: float = 5.0, t0: float = 0.0,
                 parked: bool = False) -> None:
        self.profile = ParkedDrive(l_start) if parked else Profile(l_start, l_total, t_total, v_max, a_max, direction,
                                                                    t_start)
        self.cfg = np.zeros(len(kernels.DRIVE_CFG))
        self.profile_table = np.zeros(PROFILE_TABLE_SIZE)
        self.state = np.zeros(len(kernels.DRIVE_STATE))
        self.out = np.zeros(len(kernels.DRIVE_OUT))
        self.inputs = np.zeros(len(kernels.DRIVE_IN))
        table = ArrayTable()
        arrays = {"cfg": self.cfg, "profile": self.profile_table, "state": self.state, "out": self.out,
                  "in": self.inputs}
        for name in kernels.DRIVE_ARRAYS:
            table.add(arrays[name])
        self.table = table.packed()
        self._arrays = table
        # (the profile is checked above, with the library's messages; the compiled setup constructs it again)
        code = kernels.drive_configure(self.table, bool(parked), float(l_start), _number(l_total), _number(t_total),
                                       _number(v_max, (int, float)), _number(a_max, (int, float)),
                                       -1.0 if direction == "up" else 1.0, _number(t_start), float(t0))
        if code == kernels.DE_ROPE_LENGTH:
            raise ParameterError(f"l_start = {l_start:g} m with l_total = {l_total:g} m ({direction}) runs from a rope "
                                 f"length of {self.profile.l_start:g} m to {self.profile.l_end:g} m: it must stay > 0")
        if code in (kernels.DE_V_MAX, kernels.DE_A_MAX):
            name, value, hi = (("v_max", v_max, kernels.V_MAX_LIMIT) if code == kernels.DE_V_MAX else
                               ("a_max", a_max, A_MAX_LIMIT))
            raise ParameterError(f"{name} = {value!r} must lie in (0, {hi:g}]")
        if code != PROFILE_OK:
            raise profile_error(code, l_total, t_total, v_max, a_max, direction, t_start)
        self.history = [(float(t0), bool(parked), float(self.cfg[kernels.DC_L_PARKED]), self.profile_table.copy())]
        """The runs followed: (from time [s], parked, l_parked [m], profile table (:func:`profile_at`)), as stepped
        here (a pythonfmu FMU stepped by its compiled fast path, which plans there, records none of its own)."""

    fast_step = kernels.DRIVE_FAST
    """Address of the compiled step on :attr:`table` (for the FMU's C shim)."""

    @property
    def time(self) -> float:
        """Current time [s]."""
        return float(self.state[kernels.DS_T])

    @property
    def outputs(self) -> dict[str, float]:
        """l [m], v [m/s], a [m/s2], jerk [m/s3], l_stop [m], l_brake [m] at the current time."""
        return dict(zip(kernels.DRIVE_OUT, self.out.tolist()))

    def _record(self, t: float) -> None:
        """Add the run followed from time t [s] to :attr:`history`."""
        self.history.append((float(t), bool(self.cfg[kernels.DC_PARKED]), float(self.cfg[kernels.DC_L_PARKED]),
                             self.profile_table.copy()))

    def plan(self, t: float, l_target: float) -> None:
        """Act on the command ``l_target`` [m] (> 0) at time ``t`` [s] (:func:`kernels.drive_plan`, the step's own).

        At rest: start the run to it, the seven-stage profile with the drive's a_max and the top speed
        min(v_max, sqrt(a_max d / 1.5)) over the distance d, its jerk stages as long as its constant-acceleration
        stages (t_j = t_a = v / (2 a_max)), so t_total = d / v + 1.5 v / a_max. A target within 1 mm of the car
        parks it where it is.

        In flight (accelerating or cruising, :meth:`replan`): stop at the target instead if it lies at or beyond
        l_brake in the direction of travel; else defer the command until the car stands still.

        Raises InputError for a target that is not a rope length > 0, ProfileError (the library's message, nothing
        changed) for a run to it that cannot exist.
        """
        if not (math.isfinite(l_target) and l_target > 0):
            raise InputError(f"command.l = {l_target!r} m must be a rope length > 0 (or 0: no command)")
        code = kernels.drive_plan(self.table, float(t), float(l_target))
        if code == kernels.DRIVE_PLANNED:
            self._record(t)
        elif code != kernels.DRIVE_DEFERRED:
            v_max, a_max = float(self.cfg[kernels.DC_V_MAX]), float(self.cfg[kernels.DC_A_MAX])
            d, t_total, v, _ = kernels.drive_run_to(float(self.out[0]), float(l_target), v_max, a_max)
            raise profile_error(code, d, t_total, v, a_max, t_start=float(t),
                                stage=stage_times_code(d, t_total, v, a_max)[1:])

    def replan(self, t: float, l_target: float) -> bool:
        """Re-plan the run in flight at time ``t`` [s] so that the car comes to rest at ``l_target`` [m]; returns
        False (and changes nothing) if it cannot (:func:`kernels.drive_replan`).

        It can if the target lies at or beyond the brake point l_brake (:func:`kernels.drive_brake_point`) in the
        direction of travel: the run then keeps its start, its acceleration (stages 1-3), its cruise speed and
        its deceleration (stages 5-7, a_max and jerk unchanged); only the cruise (stage 4) is shortened or
        lengthened by the difference in distance over the cruise speed. Its motion up to t is unchanged.
        """
        if not kernels.drive_replan(self.table, float(t), float(l_target)):
            return False
        self._record(t)
        return True

    def step(self, t: float, h: float, command: float | None = None) -> dict[str, float]:
        """Advance from ``t`` (the current time) to ``t + h`` [s] with the command ``command`` [m] given at t (None:
        the value in :attr:`inputs`); returns l [m], v [m/s], a [m/s2], jerk [m/s3], l_stop [m], l_brake [m] there.
        Raises InputError for a step that does not follow on or a command that is not a rope length >= 0, and
        ProfileError for a run to the command that cannot exist (:meth:`plan`)."""
        if command is not None:
            self.inputs[kernels.DI_COMMAND] = command
        check_step(t, h, self.time)
        c = float(self.inputs[kernels.DI_COMMAND])
        if not (math.isfinite(c) and c >= 0):
            raise InputError(f"command.l = {c!r} m must be a rope length > 0, or 0 for no command")
        code = kernels.drive_step(self.table, float(t), float(h))
        if code == PLANNED:
            self._record(t)
        elif code == DECLINED:
            self.plan(float(t), c)  # the run it could not plan: raises ProfileError with the message
        if code not in (DONE, PLANNED):
            raise InputError(f"the drive step from t = {t!r} s over h = {h!r} s was refused")
        return self.outputs

    def get_state(self) -> dict[str, np.ndarray]:
        return {"state": self.state.copy(), "cfg": self.cfg.copy(), "profile": self.profile_table.copy(),
                "inputs": self.inputs.copy()}

    def set_state(self, state) -> None:
        state = {k: np.asarray(v, dtype=float) for k, v in state.items()}
        s = state["state"]
        self.state[:] = 0.0
        self.state[:s.size] = s  # (a state saved before the command existed has the time only)
        for name, array in (("cfg", self.cfg), ("profile", self.profile_table), ("inputs", self.inputs)):
            if name in state:
                array[:] = state[name]
        kernels.drive_outputs(self.table)
