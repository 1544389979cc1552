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

import numpy as np

from ..experiments import ParkedDrive
from ..parameters import ParameterError, Parameters
from ..profile import A_MAX_LIMIT, Profile
from ..solver import COLUMNS, K_DT, InputError, Solver, automatic_dt, stability_bound
from ..system import INPUTS

__all__ = ["ElevatorComponent", "BuildingComponent", "DriveComponent", "ELEVATOR_OUTPUTS", "CUBIC_PARTICIPATION"]

# inputs in the order of system.INPUTS
_Y, _VY, _L, _V, _A, _F, _M = range(7)
_L_GRID = 0.5  # [m] grid of the rope-length ranges whose stability bounds are cached

ELEVATOR_OUTPUTS = [c for c in COLUMNS if c not in ("time", "drive.l", "drive.v", "drive.a", "building.y_roof")]
"""Output columns of the elevator component (the recorded columns less time and the echoed inputs)."""

CUBIC_PARTICIPATION = 0.375 / 0.2357142857142857
"""Participation factor of the cubic cantilever shape psi = 1.5 s^2 - 0.5 s^3 with uniform mass:
integral(psi) / integral(psi^2) over s = z / H in [0, 1] = 0.375 / 0.23571 = 1.591 (dimensionless)."""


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
    """

    def __init__(self, params: Parameters, inputs, t0: float = 0.0) -> None:
        u = np.asarray(inputs, dtype=float).reshape(7)
        self.params = params
        # the stability bound is checked step by step for the rope lengths each step visits
        self.solver = Solver(params.replace(dt=0.0), float(u[_L]), l_range=(u[_L], u[_L]), t0=t0, inputs0=u)
        self._dt_cache: dict[tuple[float, float, float], float] = {}
        self._l_bounds = (params.rope_length_min, params.rope_length_max)
        self._rho, self._m_car = params.rho, params.m_car
        self.reached = u.copy()  # input values at the current time, as the component used them
        self.outputs = dict(zip(COLUMNS, self.solver.initial_record.tolist()))
        self._dt_limit(u[_L], u[_L], min(u[_A], 0.0))  # a fixed dt too large for the start is refused here

    @property
    def time(self) -> float:
        """Current time [s]."""
        return self.solver.time

    def _dt_limit(self, l_from: float, l_to: float, a_min: float) -> float:
        """The Zhai step [s] for rope lengths in [l_from, l_to] at accelerations down to ``a_min`` [m/s2].

        The same rule as the library's runs: output_interval / k, the largest not above dt (dt > 0) or
        min(dt_cap, 0.9 x the stability bound) (dt = 0), so that a communication step that is a multiple of
        the output interval takes the monolithic run's steps. A fixed dt above the bound raises ParameterError.
        The range is widened to a 0.5 m grid so that a parked or slowly moving car reuses the bound.
        """
        p = self.params
        lo = max(self._l_bounds[0], math.floor(min(l_from, l_to) / _L_GRID) * _L_GRID)
        hi = min(self._l_bounds[1], math.ceil(max(l_from, l_to) / _L_GRID) * _L_GRID)
        a_min = min(a_min, -A_MAX_LIMIT)
        key = (lo, hi, a_min)
        cached = self._dt_cache.get(key)
        if cached is None:
            bound, limiter = stability_bound(p, self.solver.model, lo, hi, a_min)
            if p.dt > 0:
                if p.dt > bound:
                    raise ParameterError(
                        f"dt = {p.dt:g} s exceeds the stability bound {bound:.4g} s at rope lengths "
                        f"[{lo:g}, {hi:g}] m (set by the {limiter}; MODEL.md §9): choose dt <= {bound:.4g} s, "
                        "or dt = 0 (automatic)")
                step = p.output_interval / math.ceil(p.output_interval / p.dt - 1e-9)
            else:
                step = automatic_dt(bound, p.output_interval, p.dt_cap)
            if len(self._dt_cache) > 4096:
                self._dt_cache.clear()
            self._dt_cache[key] = cached = step
        return cached

    def check_inputs(self, u: np.ndarray) -> None:
        """Raise :class:`~elevator_sway.solver.InputError` naming the first input (7,) the model cannot take.

        The same rules as :meth:`elevator_sway.solver.Solver._check_inputs` (finite, inside the hoistway,
        |a| < g, below the rope's critical speed) on one row of Python floats: that one works on arrays and
        costs several times more, once per communication step.
        """
        p = self.params
        u = [float(x) for x in u]
        if not math.isfinite(sum(u)):
            for name, value in zip(INPUTS, u):
                if not math.isfinite(value):
                    raise InputError(f"{name} = {value!r} is not finite")
        l_lo, l_hi = self._l_bounds
        if not l_lo - 1e-9 <= u[_L] <= l_hi + 1e-9:
            raise InputError(f"drive.l = {u[_L]!r} m is outside the hoistway: the rope length must lie in "
                             f"[{l_lo:g}, {l_hi:g}] m (top landing to bottom landing)")
        if not abs(u[_A]) < p.g:
            raise InputError(f"drive.a = {u[_A]!r} m/s2 is outside (-g, g) = (-{p.g}, {p.g}) m/s2")
        if u[_V] * u[_V] * self._rho < (self._m_car + self._rho * u[_L]) * (p.g - u[_A]):
            return
        v_crit = math.sqrt((p.m_car + p.rho * u[_L]) * (p.g - u[_A]) / p.rho)
        if not abs(u[_V]) < v_crit:
            raise InputError(f"drive.v = {u[_V]!r} m/s reaches the rope's critical speed {v_crit:.4g} m/s "
                             "(MODEL.md §3 needs T - rho v^2 > 0)")

    def step(self, t: float, h: float, inputs) -> dict[str, float]:
        """Advance from ``t`` to ``t + h`` [s] with the inputs ``inputs`` (7,) given at ``t``.

        Returns the outputs at t + h (a dict over :data:`elevator_sway.solver.COLUMNS`, SI units).
        Raises :class:`~elevator_sway.solver.InputError` (names the input) or
        :class:`~elevator_sway.solver.DivergenceError`.
        """
        u = np.asarray(inputs, dtype=float).reshape(7)
        solver = self.solver
        if not (math.isfinite(h) and h > 0):
            raise InputError(f"communication step size = {h!r} s must be > 0")
        if abs(t - solver.time) > 1e-9 * max(1.0, abs(t)):
            raise InputError(f"communication point t = {t!r} s does not match the component's time "
                             f"{solver.time:.12g} s (steps must follow each other without gaps)")
        self.check_inputs(u)
        # inputs(t + tau) = c0 + c1 tau + c2 tau^2: the carried-forward inputs plus a blend from the reached values
        offset = self.reached - u
        offset[_F:] = 0.0  # the actuator is held, not blended
        c0 = u + offset
        c1 = np.array([u[_VY], 0.0, u[_V], u[_A], 0.0, 0.0, 0.0]) - offset / h
        c2 = np.array([0.0, 0.0, 0.5 * u[_A], 0.0, 0.0, 0.0, 0.0])
        l_lo, l_hi = self._l_bounds

        def input_fn(times: np.ndarray) -> np.ndarray:
            tau = (times - t)[:, None]
            out = c0 + tau * (c1 + tau * c2)
            np.clip(out[:, _L], l_lo, l_hi, out=out[:, _L])
            return out

        end = c0 + h * (c1 + h * c2)
        end[_L] = min(max(end[_L], l_lo), l_hi)
        self.check_inputs(end)  # the carried-forward inputs are monotone over the step: its ends bound them
        dt_limit = self._dt_limit(self.reached[_L], end[_L], min(u[_A], 0.0))
        row = solver.communication_step(t + h, dt_limit, input_fn, check_inputs=False)
        self.reached = end
        self.outputs = dict(zip(COLUMNS, row.tolist()))
        return self.outputs

    def get_state(self) -> dict[str, np.ndarray]:
        """An independent copy of the complete internal state (arrays) for FMU state save/restore."""
        state = self.solver.get_state()
        state["reached"] = self.reached.copy()
        state["outputs"] = np.array([self.outputs[c] for c in COLUMNS])
        state["solver_dt"] = np.array([self.solver.dt])
        return state

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        """Restore a state from :meth:`get_state` (the same parameters)."""
        state = dict(state)
        self.reached = np.array(state.pop("reached"), dtype=float)
        self.outputs = dict(zip(COLUMNS, np.asarray(state.pop("outputs"), dtype=float)))
        self.solver.dt = float(np.asarray(state.pop("solver_dt"))[0])
        self.solver.set_state({k: np.asarray(v) for k, v in state.items()})

    @property
    def dt(self) -> float:
        """Smallest Zhai step taken so far [s] (inf before the first step)."""
        return float(self.solver.dt)

    @property
    def last_dt(self) -> float:
        """Zhai step of the last communication step [s]."""
        return float(self.solver.carry[K_DT])


class BuildingComponent:
    """Roof motion of the building: y_roof [m], v_roof [m/s], a_roof [m/s2].

    ``excitation = "sine"``: the paper's Y = A_roof sin(2 pi (t - t_start) / T1) from t_start on (MODEL.md §7).

    ``excitation = "modal"``: the fundamental mode as a damped oscillator in the roof displacement q relative to
    the ground, q'' + 2 zeta w q' + w^2 q = -participation a_g + F_wind / modal_mass, w = 2 pi / T1, with the
    ground acceleration a_g [m/s2] (an accelerogram) and a modal wind force F_wind [N] held over each
    communication step and the step solved exactly (the matrix exponential of the oscillator). The elevator
    model is written in the frame of the ground, so y_roof is the motion relative to the ground; the
    pseudo-inertia of the ground motion acting on the car and rope themselves is not part of MODEL.md.
    """

    def __init__(self, excitation: str = "sine", T1: float = 4.0, A_roof: float = 0.1, t_start: float = 0.0,
                 zeta: float = 0.02, participation: float = CUBIC_PARTICIPATION, modal_mass: float = 2.0e7,
                 t0: float = 0.0) -> None:
        checks = {"T1": (T1, 0.2, 30.0), "A_roof": (A_roof, 0.0, 5.0), "t_start": (t_start, 0.0, 1e9),
                  "zeta": (zeta, 0.0, 0.99), "participation": (participation, 0.0, 10.0),
                  "modal_mass": (modal_mass, 1.0, 1e12)}
        for name, (value, lo, hi) in checks.items():
            if not (isinstance(value, (int, float)) and math.isfinite(value) and lo <= value <= hi):
                raise ParameterError(f"{name} = {value!r} is outside its range [{lo:g}, {hi:g}]")
        if excitation not in ("sine", "modal"):
            raise ParameterError(f"excitation = {excitation!r}: must be 'sine' or 'modal'")
        self.excitation = excitation
        self.T1, self.A_roof, self.t_start, self.zeta = float(T1), float(A_roof), float(t_start), float(zeta)
        self.participation, self.modal_mass = float(participation), float(modal_mass)
        self.omega = 2 * math.pi / T1
        self.t = float(t0)
        self.q = np.zeros(2)  # (roof displacement, velocity) relative to the ground
        self.forcing = 0.0
        self._propagators: dict[float, tuple[np.ndarray, np.ndarray]] = {}
        self.outputs = self._outputs()

    def _outputs(self) -> dict[str, float]:
        if self.excitation == "sine":
            w, tau = self.omega, self.t - self.t_start
            if tau < 0:
                return {"y_roof": 0.0, "v_roof": 0.0, "a_roof": 0.0}
            y = self.A_roof * math.sin(w * tau)
            return {"y_roof": y, "v_roof": self.A_roof * w * math.cos(w * tau), "a_roof": -w * w * y}
        w, z = self.omega, self.zeta
        a = -w * w * self.q[0] - 2 * z * w * self.q[1] + self.forcing
        return {"y_roof": float(self.q[0]), "v_roof": float(self.q[1]), "a_roof": float(a)}

    def _propagator(self, h: float) -> tuple[np.ndarray, np.ndarray]:
        """Exact step of the oscillator over h: x(t + h) = Phi x(t) + Gamma f for a force f held over h."""
        if h not in self._propagators:
            from scipy.linalg import expm

            w, z = self.omega, self.zeta
            aug = np.zeros((3, 3))
            aug[0, 1] = 1.0
            aug[1, 0], aug[1, 1], aug[1, 2] = -w * w, -2 * z * w, 1.0
            E = expm(aug * h)
            if len(self._propagators) > 16:
                self._propagators.clear()
            self._propagators[h] = (E[:2, :2].copy(), E[:2, 2].copy())
        return self._propagators[h]

    def step(self, t: float, h: float, ground_a: float = 0.0, wind_force: float = 0.0) -> dict[str, float]:
        """Advance from ``t`` to ``t + h`` [s]; ``ground_a`` [m/s2] and ``wind_force`` [N] are held over the step.

        Returns the outputs y_roof [m], v_roof [m/s], a_roof [m/s2] at t + h.
        """
        for name, value in (("ground.a", ground_a), ("wind.F", wind_force)):
            if not math.isfinite(value):
                raise ValueError(f"{name} = {value!r} is not finite")
        if abs(ground_a) > 100.0:
            raise ValueError(f"ground.a = {ground_a!r} m/s2 is outside [-100, 100] m/s2 (10 g)")
        if self.excitation == "modal":
            f = -self.participation * ground_a + wind_force / self.modal_mass
            Phi, Gam = self._propagator(h)
            self.q = Phi @ self.q + Gam * f
            self.forcing = f
            if not np.all(np.isfinite(self.q)):
                raise ValueError(f"the building model diverged at t = {t + h:.6g} s")
        self.t = t + h
        self.outputs = self._outputs()
        return self.outputs

    def get_state(self) -> dict[str, np.ndarray]:
        return {"t": np.array([self.t]), "q": self.q.copy(), "forcing": np.array([self.forcing])}

    def set_state(self, state) -> None:
        self.t = float(np.asarray(state["t"])[0])
        self.q = np.array(state["q"], dtype=float)
        self.forcing = float(np.asarray(state["forcing"])[0])
        self.outputs = self._outputs()


class DriveComponent:
    """The seven-stage run (MODEL.md §8): outputs l [m], v [m/s], a [m/s2], jerk [m/s3] at the current time.

    Parameters as :class:`elevator_sway.profile.Profile` (``direction`` "up" or "down"; the car stands at
    ``l_start`` until ``t_start`` and at the end of the run after it); ``parked``: the car stands at ``l_start``.
    """

    def __init__(self, l_start: float = 167.4, l_total: float = 150.0, t_total: float = 36.0, v_max: float = 5.0,
                 a_max: float = 1.0, direction: str = "up", t_start: float = 5.0, t0: float = 0.0,
                 params: Parameters | None = None, parked: bool = False) -> None:
        self.profile = ParkedDrive(l_start) if parked else Profile(l_start, l_total, t_total, v_max, a_max, direction,
                                                                    t_start)
        p = params or Parameters()
        lo, hi = sorted((self.profile.l_start, self.profile.l_end))
        if lo < p.rope_length_min - 1e-9 or hi > p.rope_length_max + 1e-9:
            raise ParameterError(f"l_start = {l_start} m with l_total = {l_total} m ({direction}) leaves the hoistway "
                                 f"[{p.rope_length_min:g}, {p.rope_length_max:g}] m of rope lengths")
        self.t = float(t0)
        self.outputs = self._outputs()

    def _outputs(self) -> dict[str, float]:
        l, v, a, j = (float(x[0]) for x in self.profile.evaluate(self.t))
        return {"l": l, "v": v, "a": a, "jerk": j}

    def step(self, t: float, h: float) -> dict[str, float]:
        """Advance to ``t + h`` [s]; returns l [m], v [m/s], a [m/s2], jerk [m/s3] there."""
        self.t = t + h
        self.outputs = self._outputs()
        return self.outputs

    def get_state(self) -> dict[str, np.ndarray]:
        return {"t": np.array([self.t])}

    def set_state(self, state) -> None:
        self.t = float(np.asarray(state["t"])[0])
        self.outputs = self._outputs()

