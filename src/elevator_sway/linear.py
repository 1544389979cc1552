"""Linearised state-space models of the coupled system, from the same assembly the solver uses.

The system is frozen at rope length l (speed v and acceleration a held), the
shoes in their linear range around the preloaded static equilibrium. The
Jacobians of :func:`elevator_sway.system.accelerations` are taken by central
differences inside a compiled loop; the force law is piecewise linear and the
equilibrium lies inside a branch, so they are exact to round-off, and nothing
of the physics is written twice.

Second-order form: X'' = K X + C X' + F u + G u', with u = (Y_roof, F_act, M_act)
and G the dependence on the roof *velocity* (the roller dashpots see the
rails' quasi-static motion, and a moving rope sees the sheave velocity). With
the state (X, W = X' - G u) this is exactly

    d/dt [X; W] = [[0, I], [K, C]] [X; W] + [[G], [F + C G]] u

Outputs are deviations from the static equilibrium. ``car.a_y`` omits the
term G_y u' (a roof-velocity feedthrough into the car acceleration through the
roller dashpots), which no proper state-space model can hold;
:func:`linearize` reports its size relative to the rest in ``info``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from . import system
from .parameters import Parameters
from .system import S_FORCE

__all__ = ["linearize", "LinearModel", "SecondOrderModel", "linear_model", "second_order_model", "reduced_model",
           "modal_analysis", "Mode", "single_blas_thread", "control_name", "signal_index", "INPUT_SIGNALS",
           "OUTPUT_SIGNALS", "INPUT_NAMES", "OUTPUT_NAMES", "INPUT_UNITS", "OUTPUT_UNITS", "linearize_family"]


def control_name(signal: str) -> str:
    """The python-control spelling of a CSV/FMU signal name: ``'rope.y_mid'`` -> ``'rope_y_mid'``.

    python-control reserves '.' for ``system.signal`` references (``elevator.rope_y_mid`` in
    ``control.interconnect``), so the linear models and plants carry '_' where the CSV columns and
    FMU variables carry '.'. This is the one mapping between the two spellings.
    """
    return signal.replace(".", "_")


def signal_index(names, name: str) -> int:
    """Position of signal ``name`` (either spelling) in ``names`` (python-control spelling)."""
    key = control_name(name)
    try:
        return list(names).index(key)
    except ValueError:
        raise ValueError(f"unknown signal {name!r}: the model has {', '.join(names)}") from None


INPUT_SIGNALS = ("building.y_roof", "actuator.F", "actuator.M")
"""The linear model's inputs in the CSV/FMU spelling: roof sway [m], actuator force [N] and moment [N.m]."""
OUTPUT_SIGNALS = ("rope.y_mid", "car.y", "car.theta", "car.a_y", "shoe.F_UL", "shoe.F_UR", "shoe.F_LL", "shoe.F_LR",
                  "rope.F_car")
"""The linear model's outputs in the CSV/FMU spelling (deviations from the preloaded static equilibrium)."""
INPUT_UNITS = ("m", "N", "N.m")
OUTPUT_UNITS = ("m", "m", "rad", "m/s2", "N", "N", "N", "N", "N")
_INPUT_SLOTS = tuple(system.INPUTS.index(s) for s in INPUT_SIGNALS)  # their places in the kernel's input vector
_ROOF_RATE_SLOT = system.INPUTS.index("building.v_roof")  # the roof velocity: the G u' term
INPUT_NAMES = tuple(control_name(s) for s in INPUT_SIGNALS)
"""The inputs as python-control names them: building_y_roof, actuator_F, actuator_M."""
OUTPUT_NAMES = tuple(control_name(s) for s in OUTPUT_SIGNALS)
"""The outputs as python-control names them: rope_y_mid, car_y, car_theta, car_a_y, shoe_F_UL ..., rope_F_car."""


@njit(cache=True)
def _jacobians(X0, inp0, model, eps):
    """Central-difference Jacobians of the accelerations and shoe forces at (X0, V = 0, inp0).

    Returns (JX, JV, JU, JYd, FX, FV, FU, RX, RU): dA/dX, dA/dV, dA/du (u = Y, F, M), dA/dYdot,
    the same for the four elastic shoe forces, and for the rope pull on the car.
    """
    n = X0.size
    V0 = np.zeros(n)
    A_p = np.empty(n)
    A_m = np.empty(n)
    phi_up, phi_low, z_cache = system.new_scratch(model.n_modes)
    shoes_p = np.empty((4, len(system.SHOE_FIELDS)))
    shoes_m = np.empty((4, len(system.SHOE_FIELDS)))
    JX = np.empty((n, n))
    JV = np.empty((n, n))
    FX = np.empty((4, n))
    FV = np.empty((4, n))
    RX = np.empty(n)
    JU = np.empty((n, 3))
    FU = np.empty((4, 3))
    RU = np.empty(3)
    JYd = np.empty(n)
    inp = inp0.copy()
    for j in range(n):
        for which in range(2):
            Xp, Xm = X0.copy(), X0.copy()
            Vp, Vm = V0.copy(), V0.copy()
            if which == 0:
                Xp[j] += eps
                Xm[j] -= eps
            else:
                Vp[j] += eps
                Vm[j] -= eps
            rp = system.accelerations(Xp, Vp, inp, model, phi_up, phi_low, z_cache, shoes_p, A_p)
            rm = system.accelerations(Xm, Vm, inp, model, phi_up, phi_low, z_cache, shoes_m, A_m)
            col = (A_p - A_m) / (2 * eps)
            if which == 0:
                JX[:, j] = col
                RX[j] = (rp - rm) / (2 * eps)
                for s in range(4):
                    FX[s, j] = (shoes_p[s, S_FORCE] - shoes_m[s, S_FORCE]) / (2 * eps)
            else:
                JV[:, j] = col
                for s in range(4):
                    FV[s, j] = (shoes_p[s, S_FORCE] - shoes_m[s, S_FORCE]) / (2 * eps)
    slots = _INPUT_SLOTS
    for k in range(4):
        inp_p, inp_m = inp0.copy(), inp0.copy()
        slot = slots[k] if k < 3 else _ROOF_RATE_SLOT
        inp_p[slot] += eps
        inp_m[slot] -= eps
        rp = system.accelerations(X0, V0, inp_p, model, phi_up, phi_low, z_cache, shoes_p, A_p)
        rm = system.accelerations(X0, V0, inp_m, model, phi_up, phi_low, z_cache, shoes_m, A_m)
        col = (A_p - A_m) / (2 * eps)
        if k < 3:
            JU[:, k] = col
            RU[k] = (rp - rm) / (2 * eps)
            for s in range(4):
                FU[s, k] = (shoes_p[s, S_FORCE] - shoes_m[s, S_FORCE]) / (2 * eps)
        else:
            JYd[:] = col
    return JX, JV, JU, JYd, FX, FV, FU, RX, RU


@dataclass
class LinearModel:
    """The linear model as plain arrays (SI): dx/dt = A x + B u, y = C x + D u.

    States: X (rope nodes [m], car y [m], theta [rad], rail modal coordinates
    [m sqrt(kg)]) then W = X' - G u (their rates, [m/s] ...). Inputs
    :data:`INPUT_NAMES`, outputs :data:`OUTPUT_NAMES` (python-control spelling). ``info`` holds the
    operating point and the size of the omitted roof-velocity feedthrough.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    state_names: list[str]
    input_names: list[str]
    output_names: list[str]
    info: dict

    def to_statespace(self, name: str = "elevator"):
        """The model as a :class:`control.StateSpace` named ``name``, with named states, inputs and outputs.

        Signal names are the CSV/FMU names in python-control's spelling (:func:`control_name`:
        ``building_y_roof``, ``car_a_y``, ...), so the system indexes by name
        (``sys[['rope_y_mid'], ['building_y_roof']]``) and interconnects (``elevator.car_a_y``).
        """
        import control

        return control.StateSpace(self.A, self.B, self.C, self.D, inputs=self.input_names, outputs=self.output_names,
                                  states=self.state_names, name=name)

    def _export(self) -> dict:
        """The arrays, names (both spellings), units and operating point that the .npz and .mat files hold."""
        signal = {control_name(s): s for s in INPUT_SIGNALS + OUTPUT_SIGNALS}
        units = dict(zip(INPUT_NAMES + OUTPUT_NAMES, INPUT_UNITS + OUTPUT_UNITS))
        return {"A": self.A, "B": self.B, "C": self.C, "D": self.D, "states": np.array(self.state_names),
                "inputs": np.array(self.input_names), "outputs": np.array(self.output_names),
                "input_signals": np.array([signal[n] for n in self.input_names]),
                "output_signals": np.array([signal[n] for n in self.output_names]),
                "input_units": np.array([units[n] for n in self.input_names]),
                "output_units": np.array([units[n] for n in self.output_names]),
                "l": float(self.info["l"]), "v": float(self.info["v"]), "a": float(self.info["a"])}

    def save_npz(self, path) -> None:
        """Write the model to ``path`` (.npz, readable without pickle).

        Keys: A, B, C, D; ``states``, ``inputs``, ``outputs`` (python-control names);
        ``input_signals``, ``output_signals`` (the CSV/FMU names); ``input_units``, ``output_units``;
        and the operating point ``l`` [m], ``v`` [m/s], ``a`` [m/s2].
        """
        np.savez(path, **self._export())

    def save_mat(self, path) -> None:
        """Write the same content as :meth:`save_npz` to a MATLAB .mat file (names as cell arrays of char)."""
        from scipy.io import savemat

        data = self._export()
        for key, value in data.items():
            if isinstance(value, np.ndarray) and value.dtype.kind == "U":
                data[key] = np.array(list(value), dtype=object).reshape(-1, 1)  # a column cell array in MATLAB
        savemat(path, data, oned_as="column")


def _state_names(model: system.Model) -> list[str]:
    N, nm = model.n_seg, model.n_modes
    pos = ([f"rope_q{i}" for i in range(1, N)] + ["car_y", "car_theta"]
           + [f"rail_L_eta{n}" for n in range(nm)] + [f"rail_R_eta{n}" for n in range(nm)])
    return pos + [f"{p}_dot" for p in pos]


@dataclass
class SecondOrderModel:
    """X'' = K X + C X' + F u + G u';  y = Cx X + Cv X' + D u  (SI; X as in :mod:`elevator_sway.system`).

    ``dofs`` are the indices of the full state vector that X holds (all of them
    unless reduced); ``info`` holds the operating point, layout and model.
    """

    K: np.ndarray
    C: np.ndarray
    F: np.ndarray
    G: np.ndarray
    Cx: np.ndarray
    Cv: np.ndarray
    D: np.ndarray
    dofs: np.ndarray
    info: dict

    def first_order(self) -> LinearModel:
        """The exact first-order form with state (X, W = X' - G u)."""
        n = self.K.shape[0]
        A = np.block([[np.zeros((n, n)), np.eye(n)], [self.K, self.C]])
        B = np.vstack([self.G, self.F + self.C @ self.G])
        C = np.hstack([self.Cx, self.Cv])
        D = self.D + self.Cv @ self.G
        names = [self.info["state_names"][i] for i in self.dofs]
        states = names + [f"{name}_dot" for name in names]
        return LinearModel(A, B, C, D, states, list(INPUT_NAMES), list(OUTPUT_NAMES), dict(self.info))


def second_order_model(params: Parameters, l: float, v: float = 0.0, a: float = 0.0,
                       eps: float = 1e-7) -> SecondOrderModel:
    """Jacobians of the coupled system at rope length ``l`` [m], frozen speed ``v`` and acceleration ``a``."""
    from .rope import rope_length_bounds_check
    from .solver import check_input_row

    rope_length_bounds_check(l, params)
    inp0 = np.zeros(len(system.INPUTS))  # the frozen drive, no sway, no actuator
    inp0[[system.INPUTS.index(n) for n in ("drive.l", "drive.v", "drive.a")]] = l, v, a
    check_input_row(inp0, params)  # the time-domain solver's rules on the frozen drive
    model = system.build_model(params)
    X0 = system.static_equilibrium(params, model, l)
    JX, JV, JU, JYd, FX, FV, FU, RX, RU = _jacobians(X0, inp0, model, eps)
    n = X0.size
    G = np.zeros((n, 3))
    G[:, 0] = JYd
    lay = system.layout(model.n_seg, model.n_modes)
    N = model.n_seg
    mid = np.zeros(n)
    if N % 2 == 0:
        mid[N // 2 - 1] = 1.0
    else:
        mid[N // 2 - 1] = mid[N // 2] = 0.5
    eye = np.eye(n)
    zero = np.zeros(n)
    i = lay.car_y  # car.a_y = K x + C x' + F u  (its G_y u' feedthrough is omitted, see the module docstring)
    Cx = np.array([mid, eye[lay.car_y], eye[lay.car_theta], JX[i], *FX, RX])
    Cv = np.array([zero, zero, zero, JV[i], *FV, zero])
    D = np.vstack([np.zeros((3, 3)), JU[i], FU, RU])
    info = {"l": l, "v": v, "a": a, "params": params, "layout": lay, "model": model, "equilibrium": X0,
            "state_names": _state_names(model)[:n], "roof_velocity_feedthrough_car_a_y": float(JYd[i])}
    return SecondOrderModel(JX, JV, JU, G, Cx, Cv, D, np.arange(n), info)


def linear_model(params: Parameters, l: float, v: float = 0.0, a: float = 0.0, eps: float = 1e-7) -> LinearModel:
    """The coupled system linearised at a frozen operating point.

    Parameters
    ----------
    params : Parameters
        The model's parameters.
    l : float
        Rope length [m].
    v : float
        Frozen speed dl/dt [m/s] (> 0 down).
    a : float
        Frozen acceleration [m/s2].
    eps : float
        Relative step of the finite-difference Jacobians [-].

    Returns
    -------
    LinearModel
        A, B, C, D with names, SI units and the operating point; see the module docstring for the form.
    """
    return second_order_model(params, l, v, a, eps).first_order()


def linearize(params: Parameters, l: float, v: float = 0.0, a: float = 0.0):
    """The coupled system frozen at an operating point, as a python-control model (needs the [control] extra).

    Parameters
    ----------
    params : Parameters
        The model's parameters.
    l : float
        Rope length [m].
    v : float
        Frozen speed dl/dt [m/s] (> 0 down).
    a : float
        Frozen acceleration [m/s2].

    Returns
    -------
    control.StateSpace
        Named ``elevator``, with inputs ``building_y_roof`` [m], ``actuator_F`` [N], ``actuator_M`` [N.m] and
        outputs ``rope_y_mid`` [m], ``car_y`` [m], ``car_theta`` [rad], ``car_a_y`` [m/s2], ``shoe_F_UL`` ...
        ``shoe_F_LR`` [N] (deviations from the preload equilibrium), ``rope_F_car`` [N]: the CSV/FMU
        names with '.' -> '_' (:func:`control_name`). States are named (``rope_q1`` ..., ``car_y``,
        ``car_theta``, ``rail_L_eta0`` ..., and ``*_dot``).
    """
    return linear_model(params, l, v, a).to_statespace(name="elevator")


def linearize_family(params: Parameters, rope_lengths=None, landings=None, v: float = 0.0, a: float = 0.0,
                     condense_rails: bool = False) -> list:
    """Linear models along the hoistway with one state ordering, for gain-scheduled or robust design.

    Parameters
    ----------
    params : Parameters
        The model's parameters.
    rope_lengths : sequence of float, optional
        Rope lengths [m] at which to linearise; or
    landings : sequence of int, optional
        the landings (1 ... params.n_landings) at which the car is parked.
    v, a : float
        Frozen speed [m/s] (> 0 down) and acceleration [m/s2] of every member.
    condense_rails : bool
        Condense the rails statically (:func:`reduced_model`): 2 (N + 1) physical states (rope nodes and the
        car, with rates) instead of the 954 of the full model; valid below the rails' lowest mode (26 Hz).

    Returns
    -------
    list of control.StateSpace
        One model per position, all named ``elevator`` with the same states (physical coordinates, so the
        ordering and the names agree member by member), inputs and outputs; each carries its operating
        point as the attributes ``l`` [m], ``v`` [m/s], ``a`` [m/s2].
    """
    if (rope_lengths is None) == (landings is None):
        raise ValueError("give exactly one of rope_lengths or landings")
    if landings is not None:
        bad = [k for k in landings if not 1 <= int(k) <= params.n_landings]
        if bad:
            raise ValueError(f"landings {bad}: the landings are 1 ... {params.n_landings}")
        rope_lengths = [params.rope_length_at_landing(int(k)) for k in landings]
    family = []
    for l in rope_lengths:
        som = second_order_model(params, float(l), v, a)
        lin = (reduced_model(som) if condense_rails else som).first_order()
        sys = lin.to_statespace(name="elevator")
        sys.l, sys.v, sys.a = float(l), float(v), float(a)
        family.append(sys)
    return family


@dataclass(frozen=True)
class Mode:
    """One vibration mode: frequency [Hz], damping ratio, and where its kinetic energy sits (fractions)."""

    frequency: float
    damping: float
    rope: float
    car_y: float
    car_theta: float
    rail: float

    @property
    def dominant(self) -> str:
        """The part that carries most of the mode's kinetic energy."""
        parts = {"rope": self.rope, "car translation": self.car_y, "car rotation": self.car_theta, "rail": self.rail}
        return max(parts, key=parts.get)


def single_blas_thread():
    """A context with one BLAS thread: dense eigenproblems of this size gain little from threads and lose many
    times over when they contend for a busy machine's cores (2-core machines)."""
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=1, user_api="blas")


def modal_analysis(lin: LinearModel) -> list[Mode]:
    """Natural frequencies, damping ratios and kinetic-energy shares of the modes, sorted by frequency.

    Parameters
    ----------
    lin : LinearModel
        A model from :func:`linear_model`.

    Returns
    -------
    list of Mode
        One entry per complex-conjugate pair (overdamped real modes are left out): ``frequency`` [Hz],
        ``damping`` [-] and the shares [-] of rope, car y, car theta and rails in the mode's kinetic energy.
    """
    with single_blas_thread():
        lam, vecs = np.linalg.eig(lin.A)
    model, lay = lin.info["model"], lin.info["layout"]
    n = lin.A.shape[0] // 2
    h = 1.0 / model.n_seg
    l = lin.info["l"]
    mass = np.ones(n)
    mass[lay.rope] = model.rho * l * h
    mass[lay.car_y] = model.m_car
    mass[lay.car_theta] = model.J_car
    modes = []
    for k in np.flatnonzero(lam.imag > 1e-9):
        vel = lam[k] * vecs[:n, k]
        ke = mass * np.abs(vel) ** 2
        total = ke.sum()
        wn = abs(lam[k])
        modes.append(Mode(wn / (2 * np.pi), -lam[k].real / wn, ke[lay.rope].sum() / total, ke[lay.car_y] / total,
                          ke[lay.car_theta] / total, (ke[lay.rail_left].sum() + ke[lay.rail_right].sum()) / total))
    return sorted(modes, key=lambda m: m.frequency)


def reduced_model(som: SecondOrderModel) -> SecondOrderModel:
    """The rope-and-car model with the rails condensed statically (Guyan), for fast maps below ~10 Hz.

    The rails' lowest mode is 26 Hz, far above the rope and car modes (0.2-8 Hz),
    so at those frequencies the rails act as their static flexibility in
    series with the rollers: X_rail = T X_a + S u with T = -K_rr^-1 K_ra.
    The rails' inertia and damping are dropped (the roller dashpots on the car
    side are kept). Same inputs and outputs.
    """
    lay = som.info["layout"]
    a = np.r_[np.arange(lay.rope.start, lay.rope.stop), lay.car_y, lay.car_theta]
    r = np.setdiff1d(np.arange(som.K.shape[0]), a)
    K_rr_inv = np.linalg.inv(som.K[np.ix_(r, r)])
    T = -K_rr_inv @ som.K[np.ix_(r, a)]
    S = -K_rr_inv @ som.F[r]
    K_ar = som.K[np.ix_(a, r)]
    return SecondOrderModel(
        K=som.K[np.ix_(a, a)] + K_ar @ T, C=som.C[np.ix_(a, a)], F=som.F[a] + K_ar @ S, G=som.G[a],
        Cx=som.Cx[:, a] + som.Cx[:, r] @ T, Cv=som.Cv[:, a], D=som.D + som.Cx[:, r] @ S, dofs=som.dofs[a],
        info=dict(som.info, reduced=True))
