"""The same planar rope-car-shoe-rail system as an OpenSees finite-element model (an independent cross-check).

The paper checked its method against ANSYS (348 LINK8 rope elements, BEAM3
rails, COMBIN40 gaps; 6 min against 21 min). This module does the same with
OpenSees (``pip install openseespy``; on Debian it needs ``apt-get install
libblas3 liblapack3``), built from the parameters alone, not from the
library's matrices:

- rope (MODEL.md §3): ``corotTruss`` elements between lumped rope masses, each
  pre-tensioned (``InitStressMaterial``) to its own link tension
  T = [m_car + rho l (1 - xi)] g; the car is parked, so l is constant. The
  nodes move laterally only (their vertical DOF is fixed) and the truss
  modulus is tiny, so the tension stays the car's weight plus the rope's own
  as in the library's string: with the real EA and the car held vertically the
  bottom landing's 0.78 m rope amplitude would stretch the rope and raise its
  tension by some 5 %;
- car (§5): a node with m_car and J_car, held vertically; two very stiff
  ``elasticBeamColumn`` arms with the corotational transformation reach the
  upper shoes / rope hitch (h_T above) and the lower shoes (h_B below). The
  rope's vertical pull on the upper arm then yields the restoring moment
  -T h_T theta by geometry, not by an added term;
- shoes (§4): one ``zeroLength`` element per shoe whose material is
  ``Parallel(InitStrainMaterial(Elastic(k_e, Eneg=0), delta0), ElasticPPGap(k_cr, d0))``:
  a one-sided roller spring pre-compressed by delta0 = f0 / k_e (so it lifts
  off at Delta = -delta0) plus the retainer plate after the clearance d0. The
  roller dashpot c_sr is a second ``zeroLength`` (viscous ``Elastic`` with
  E = 0), switched off while the roller is lifted off;
- rails (§6): ``elasticBeamColumn`` elements (consistent mass) on ``zeroLength``
  bracket springs k_b at the 69 bracket heights, free ends, nodes at every
  bracket, at every shoe and ``rail_elements_per_span`` per span;
- sway (§7): a ``MultipleSupport`` pattern: imposed displacement
  psi(z) Y(t) at the sheave and at the ground end of every bracket spring.

Damping: the rope's c_r (on the absolute lateral velocity) is exactly a
mass-proportional Rayleigh term alpha = c_r / rho on the rope nodes. The
library's 2 % modal rail damping becomes Rayleigh damping of the rails and
their brackets, 2 % at the lowest and at the highest kept library rail mode
(less in between, more above; OpenSees has no per-part modal damping).

Time integration: Newmark, average acceleration (implicit, unconditionally
stable), Newton iterations, fixed step.

The public entry point is :func:`crosscheck`; :func:`build_model`,
:func:`run_fe`, :func:`shoe_curve`, :func:`rail_static_deflection` and
:func:`eigen_frequencies` are the pieces the tests check one by one.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ..building import SineSway, mode_shape
from ..parameters import Parameters

__all__ = ["crosscheck", "build_model", "run_fe", "FEModel", "shoe_material", "shoe_curve", "rail_static_deflection",
           "rail_frequencies", "eigen_frequencies", "compare", "opensees", "SIGNALS", "DEFAULT_CASES"]

DEFAULT_CASES = ("stationary-bottom", "stationary-middle")
SIGNALS = ("rope.y_mid", "car.y", "car.theta", "shoe.F_UL", "shoe.F_UL lowpass", "shoe.F_LL", "plate.P_UL", "plate.J_UL")
"""Compared signals: raw columns (``plate.P_UL`` is the paper's Figure 8b), the low-passed upper-left force (the
converging impact measure of MODEL.md §9, :func:`elevator_sway.measures.low_passed`) and the cumulative
upper-left plate impulse."""

_INSTALL_HINT = ("the OpenSees cross-check needs openseespy: `pip install openseespy` (on Debian/Ubuntu it also needs "
                 "the system packages libblas3 and liblapack3: `apt-get install -y libblas3 liblapack3`)")

_RIGID_EA = 1.0e12   # car arms: E [Pa] with A = 1 m2, I = 1 m4; their flexibility is 1e-4 of the plate contact's
_ROPE_EA = 1.0       # rope truss modulus x area [N]: the tension is the pre-stress, the stretch adds nothing
_RAIL_AREA = 1.0e-2  # rail cross-section for the (fixed) axial DOF [m2]; enters nothing lateral


def opensees():
    """The ``openseespy.opensees`` module, imported on first use (ImportError naming the packages if missing)."""
    try:
        import openseespy.opensees as ops
    except (ImportError, OSError) as e:  # OSError: the shared library loads but libblas/liblapack are missing
        raise ImportError(f"{_INSTALL_HINT} ({e})") from e
    return ops


@dataclass
class FEModel:
    """Tags and geometry of the OpenSees model that :func:`build_model` built (SI units).

    Node heights are z [m]; all nodes sit at lateral coordinate 0 (OpenSees X = the model's y).
    """

    params: Parameters
    rope_length: float
    z_upper: float
    z_lower: float
    rope_nodes: list[int]              # sheave (0) ... hitch (N), top down
    car_node: int
    hitch_node: int                    # upper shoe level (rope hitch)
    lower_node: int                    # lower shoe level
    rail_nodes: dict[str, list[int]]   # "L", "R": rail nodes, ascending z
    rail_z: np.ndarray                 # their heights [m]
    bracket_ground: list[int]          # ground end of each bracket spring (imposed sway), top first
    bracket_z: np.ndarray              # bracket heights [m], top first
    shoe_elements: dict[str, int]      # "UL", "UR", "LL", "LR": force-law zeroLength elements
    dashpot_elements: dict[str, int]   # the roller dashpots beside them
    dashpot_parameters: dict[str, int]  # OpenSees parameter tags of the dashpots' eta
    rayleigh_rail: tuple[float, float]  # (alpha [1/s], beta [s]) of the rails and brackets
    rayleigh_rope: float               # alpha [1/s] of the rope nodes
    n_dof: int = 0                     # equations of the transient analysis (set by run_fe)


def shoe_material(ops, tag: int, params: Parameters) -> int:
    """Define the MODEL.md §4 force law as a composed uniaxial material with tag ``tag`` (uses tag+1 ... tag+3).

    Strain = approach Delta [m], stress = compressive force F [N]:
    F = k_e max(Delta + delta0, 0) + k_cr max(Delta - d0, 0), i.e. f0 + k_e Delta
    while the roller touches, 0 after lift-off, plus the plate beyond d0.
    """
    ops.uniaxialMaterial("Elastic", tag + 1, params.k_e, 0.0, 0.0)  # roller: one-sided (Eneg = 0)
    ops.uniaxialMaterial("InitStrainMaterial", tag + 2, tag + 1, params.delta0)  # pre-compressed by delta0
    ops.uniaxialMaterial("ElasticPPGap", tag + 3, params.k_cr, 1.0e30, params.d0)  # retainer plate after d0
    ops.uniaxialMaterial("Parallel", tag, tag + 2, tag + 3)
    return tag


def _rail_heights(params: Parameters, extra: tuple[float, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Rail node heights (ascending) and bracket heights (top first) [m]: every bracket, rail end and ``extra``."""
    n_b = int(math.floor(params.H / params.l_span + 1e-9)) + 1
    bracket_z = params.H - params.l_span * np.arange(n_b)
    keys = np.unique(np.round(np.concatenate([[0.0, params.H], bracket_z, np.asarray(extra, dtype=float)]), 9))
    keys = keys[(keys >= 0.0) & (keys <= params.H)]
    target = params.l_span / params.rail_elements_per_span
    nodes = [keys[0]]
    for a, b in zip(keys[:-1], keys[1:]):
        n = max(1, int(math.ceil((b - a) / target - 1e-9)))
        nodes.extend(np.linspace(a, b, n + 1)[1:])
    return np.array(nodes), bracket_z


def _build_rail(ops, node_z: np.ndarray, bracket_z: np.ndarray, bracket_ground: list[int], params: Parameters,
                next_node: int, next_element: int, transf: int) -> tuple[list[int], list[int], int, int]:
    """One rail (beam elements, consistent mass, fixed axially) on its bracket springs; returns the tags."""
    nodes = []
    for z in node_z:
        ops.node(next_node, 0.0, float(z))
        ops.fix(next_node, 0, 1, 0)
        nodes.append(next_node)
        next_node += 1
    elements = []
    for a, b in zip(nodes[:-1], nodes[1:]):
        ops.element("elasticBeamColumn", next_element, a, b, _RAIL_AREA, params.E_rail, params.I_rail, transf,
                    "-mass", params.rho_rail, "-cMass")
        elements.append(next_element)
        next_element += 1
    bracket_mat = 7
    for zb, ground in zip(bracket_z, bracket_ground):
        k = int(np.argmin(np.abs(node_z - zb)))
        ops.element("zeroLength", next_element, ground, nodes[k], "-mat", bracket_mat, "-dir", 1, "-doRayleigh", 1)
        elements.append(next_element)
        next_element += 1
    return nodes, elements, next_node, next_element


def _rail_rayleigh(params: Parameters) -> tuple[float, float]:
    """Rayleigh (alpha, beta) giving zeta_rail at the lowest and highest rail mode the library keeps."""
    from ..rail import rail_model

    omega = rail_model(params).omega
    w1, w2 = float(omega[0]), float(omega[-1])
    zeta = params.zeta_rail
    return 2.0 * zeta * w1 * w2 / (w1 + w2), 2.0 * zeta / (w1 + w2)


def _start(ops) -> None:
    ops.wipe()
    ops.model("basic", "-ndm", 2, "-ndf", 3)
    ops.geomTransf("Linear", 1)
    ops.geomTransf("Corotational", 2)


def build_model(params: Parameters | None = None, landing: int = 1, *, rayleigh: bool = True) -> FEModel:
    """Build the parked-car FE model in the (global) OpenSees domain, wiping what was there.

    Parameters
    ----------
    params : Parameters, optional
        Model parameters (default Table 1); uses ``n_rope_segments`` rope elements.
    landing : int
        Landing the car is parked at (1 = bottom).
    rayleigh : bool
        Apply the rope and rail damping (off for eigenvalue checks).

    Returns
    -------
    FEModel
        The tags and geometry; the domain is ready for :func:`run_fe`.
    """
    ops = opensees()
    params = params or Parameters()
    _start(ops)
    l = params.rope_length_at_landing(landing)
    z_c = params.car_centre_height(landing)
    z_up, z_low = z_c + params.h_T, z_c - params.h_B
    N = params.n_rope_segments
    rho, g = params.rho, params.g

    # materials: 7 bracket spring, 8 dashpot (per shoe, below), 10.. shoe law, 100+ rope links
    ops.uniaxialMaterial("Elastic", 7, params.k_b)
    shoe_material(ops, 10, params)

    # car: centre node (held vertically) and two stiff corotational arms to the shoe levels (MODEL.md §1, §5)
    car, hitch, lower = 1, 2, 3
    ops.node(car, 0.0, z_c)
    ops.node(hitch, 0.0, z_up)
    ops.node(lower, 0.0, z_low)
    ops.fix(car, 0, 1, 0)
    ops.mass(car, params.m_car, params.m_car, params.J_car)
    ops.element("elasticBeamColumn", 1, car, hitch, 1.0, _RIGID_EA, 1.0, 2)  # A = 1 m2, E, I = 1 m4
    ops.element("elasticBeamColumn", 2, car, lower, 1.0, _RIGID_EA, 1.0, 2)

    # rope: sheave (node 1000) down to the hitch, pre-tensioned corotational trusses (MODEL.md §3)
    h = 1.0 / N
    rope_nodes = [1000 + i for i in range(N)] + [hitch]
    for i in range(N):
        ops.node(rope_nodes[i], 0.0, params.H - i * h * l)
        ops.fix(rope_nodes[i], 0, 1, 1)  # lateral motion only; the sheave's (i = 0) is imposed by the sway
        if i > 0:
            ops.mass(rope_nodes[i], rho * l * h, 0.0, 0.0)
    for i in range(N):
        tension = (params.m_car + rho * l * (1.0 - (i + 0.5) * h)) * g
        ops.uniaxialMaterial("Elastic", 100 + 2 * i, _ROPE_EA)
        ops.uniaxialMaterial("InitStressMaterial", 101 + 2 * i, 100 + 2 * i, tension)
        ops.element("corotTruss", 1000 + i, rope_nodes[i], rope_nodes[i + 1], 1.0, 101 + 2 * i)

    # rails on brackets (MODEL.md §6); the bracket ground nodes carry the sway
    node_z, bracket_z = _rail_heights(params, (z_up, z_low))
    bracket_ground = []
    for j, zb in enumerate(bracket_z):
        tag = 5000 + j
        ops.node(tag, 0.0, float(zb))
        ops.fix(tag, 0, 1, 1)
        bracket_ground.append(tag)
    rail_nodes, rail_elements = {}, []
    next_node, next_element = 10000, 10000
    for side in ("L", "R"):
        nodes, elements, next_node, next_element = _build_rail(ops, node_z, bracket_z, bracket_ground, params,
                                                               next_node, next_element, 1)
        rail_nodes[side] = nodes
        rail_elements += elements

    # shoes (MODEL.md §4): element deformation u_j - u_i is the approach Delta, its force F pushes node i by +F
    def rail_node(side, z):
        return rail_nodes[side][int(np.argmin(np.abs(node_z - z)))]

    shoe_elements, dashpots, dash_params = {}, {}, {}
    level = {"U": (hitch, z_up), "L": (lower, z_low)}
    for k, name in enumerate(("UL", "UR", "LL", "LR")):
        car_point, z = level[name[0]]
        pair = (car_point, rail_node("L", z)) if name[1] == "L" else (rail_node("R", z), car_point)
        ops.element("zeroLength", 20 + k, *pair, "-mat", 10, "-dir", 1)
        ops.uniaxialMaterial("Elastic", 30 + k, 0.0, params.c_sr)
        ops.element("zeroLength", 30 + k, *pair, "-mat", 30 + k, "-dir", 1)
        ops.parameter(1 + k, "element", 30 + k, "material", 1, "eta")
        shoe_elements[name], dashpots[name], dash_params[name] = 20 + k, 30 + k, 1 + k

    alpha_rope = params.c_rope / rho
    alpha_rail, beta_rail = _rail_rayleigh(params)
    if rayleigh:
        ops.region(1, "-node", *rope_nodes[1:N], "-rayleigh", alpha_rope, 0.0, 0.0, 0.0)
        ops.region(2, "-ele", *rail_elements, "-rayleigh", alpha_rail, beta_rail, 0.0, 0.0)
    model = FEModel(params, l, z_up, z_low, rope_nodes, car, hitch, lower, rail_nodes, node_z, bracket_ground,
                    bracket_z, shoe_elements, dashpots, dash_params, (alpha_rail, beta_rail), alpha_rope)
    return model


def _static_equilibrium(ops) -> None:
    """Equilibrate the preloads (rails deflect outward a little, the car stays centred; MODEL.md §9)."""
    ops.constraints("Transformation")
    ops.numberer("RCM")
    ops.system("BandGeneral")
    ops.test("NormDispIncr", 1.0e-12, 50)
    ops.algorithm("Newton")
    ops.integrator("LoadControl", 0.0)
    ops.analysis("Static")
    if ops.analyze(1) != 0:
        raise RuntimeError("OpenSees: the static preload equilibrium did not converge")
    ops.setTime(0.0)
    ops.wipeAnalysis()


def _sway_pattern(ops, model: FEModel, sway, duration: float) -> None:
    """Imposed lateral displacements psi(z) Y(t) at the sheave and every bracket ground node (MODEL.md §7)."""
    p = model.params
    if isinstance(sway, SineSway):
        w = 2.0 * math.pi / sway.period
        t_end = sway.t_start + duration + 1.0
        ops.timeSeries("Trig", 1, sway.t_start, t_end, sway.period, "-factor", sway.amplitude)
        ops.timeSeries("Trig", 2, sway.t_start, t_end, sway.period, "-factor", sway.amplitude * w, "-shift", math.pi / 2)
        ops.timeSeries("Trig", 3, sway.t_start, t_end, sway.period, "-factor", sway.amplitude * w * w, "-shift", math.pi)
    else:  # any other signal: sampled finely, displacement and velocity from it, acceleration by differences
        t = np.arange(0.0, duration + 1.0, 1.0e-3)
        y, v = sway.evaluate(t)
        a = np.gradient(v, t)
        for tag, values in ((1, y), (2, v), (3, a)):
            ops.timeSeries("Path", tag, "-time", *t.tolist(), "-values", *np.asarray(values).tolist())
    ops.pattern("MultipleSupport", 1)
    heights = [p.H] + list(model.bracket_z)
    nodes = [model.rope_nodes[0]] + list(model.bracket_ground)
    for k, (z, node) in enumerate(zip(heights, nodes)):
        factor = float(mode_shape(z, p.H))
        ops.groundMotion(k + 1, "Plain", "-disp", 1, "-vel", 2, "-accel", 3, "-fact", factor)
        ops.imposedMotion(node, 1, k + 1)


def _hold_supports(ops, model: FEModel) -> None:
    """Fix the sheave's and the bracket ground nodes' lateral DOF (no sway: eigenvalue problems)."""
    for node in [model.rope_nodes[0], *model.bracket_ground]:
        ops.fix(node, 1, 0, 0)


def run_fe(params: Parameters | None = None, case: str = "stationary-bottom", duration: float = 30.0,
           dt: float | None = None, gate_dashpot: bool = True) -> dict:
    """Run the FE model of a parked-car experiment; returns sampled signals (SI) and the wall time.

    Parameters
    ----------
    params : Parameters, optional
        Model parameters (default Table 1). The output interval is ``params.output_interval``.
    case : str
        A parked named experiment (``stationary-bottom``, ``-middle``, ``-top``).
    duration : float
        Simulated time [s].
    dt : float, optional
        Newmark step [s]; default the output interval / 5 (1e-3 s). Measured at the bottom landing (30 s):
        halving it to 5e-4 s moves the rope midpoint by 0.01 %, the low-passed upper-left force peak by
        0.8 % and the plate impulse by 0.3 %, each toward the Zhai run (the raw impact peak by 1.5 %: it does
        not converge, MODEL.md §9), and doubles the cost.
    gate_dashpot : bool
        Switch each roller dashpot off while its roller is lifted off (MODEL.md §4), checked once per step.

    Returns
    -------
    dict
        ``time`` [s] and the columns ``rope.y_mid`` [m], ``car.y`` [m], ``car.theta`` [rad], ``car.a_y`` [m/s2],
        ``shoe.F_*`` and ``plate.P_*`` [N], ``shoe.J_*`` and ``plate.J_*`` (cumulative impulse [N.s]),
        plus ``wall_time`` [s], ``dt`` [s] and ``steps``.
    """
    from ..experiments import experiment

    ops = opensees()
    params = params or Parameters()
    scenario = experiment(case, params, duration=duration)
    l0 = float(scenario.inputs(np.array([0.0]))[0, 2])
    if not hasattr(scenario.drive, "l_start") or scenario.drive.l_start != scenario.drive.l_end:
        raise ValueError(f"run_fe: {case!r} is not a parked-car experiment (the FE rope has a constant length)")
    landing = int(round((params.H - l0 - params.h_T - params.h_B) / params.storey_height)) + 1
    start = time.perf_counter()
    model = build_model(params, landing)
    if abs(model.rope_length - l0) > 1e-9:
        raise ValueError(f"run_fe: rope length {l0} m of {case!r} is not a landing's")
    _sway_pattern(ops, model, scenario.sway, duration)  # first: it holds the bracket ground nodes at t = 0
    _static_equilibrium(ops)
    interval = params.output_interval
    dt = interval / 5 if dt is None else float(dt)
    per_sample = max(1, int(round(interval / dt)))
    dt = interval / per_sample
    ops.constraints("Transformation")
    ops.numberer("RCM")
    ops.system("ProfileSPD")
    # residual norm [N]: its round-off floor is ~1e-4 N (the stiff car arms), contact forces are 1e2-1e4 N
    ops.test("NormUnbalance", 1.0e-2, 30)
    ops.algorithm("Newton")
    ops.integrator("Newmark", 0.5, 0.25)
    ops.analysis("Transient")

    n_samples = int(round(duration / interval)) + 1
    names = ("UL", "UR", "LL", "LR")
    mid = model.rope_nodes[params.n_rope_segments // 2]
    out = {key: np.zeros(n_samples) for key in ["time", "rope.y_mid", "car.y", "car.theta", "car.a_y"]
           + [f"{c}_{s}" for c in ("shoe.F", "plate.P", "shoe.J", "plate.J") for s in names]}
    touching = dict.fromkeys(names, True)
    impulse_F, impulse_P = np.zeros(4), np.zeros(4)

    def shoe_state():
        delta = np.array([ops.eleResponse(model.shoe_elements[s], "deformation")[0] for s in names])
        force = np.array([ops.eleResponse(model.shoe_elements[s], "basicForce")[0] for s in names])
        return delta, force, params.k_cr * np.maximum(delta - params.d0, 0.0)

    def sample(k, F, P):
        out["time"][k] = ops.getTime()
        out["rope.y_mid"][k] = ops.nodeDisp(mid, 1)
        out["car.y"][k] = ops.nodeDisp(model.car_node, 1)
        out["car.theta"][k] = -ops.nodeDisp(model.car_node, 3)  # theta > 0: top to +y, i.e. clockwise in (X, Z)
        out["car.a_y"][k] = ops.nodeAccel(model.car_node, 1)
        for j, s in enumerate(names):
            out[f"shoe.F_{s}"][k], out[f"plate.P_{s}"][k] = F[j], P[j]
            out[f"shoe.J_{s}"][k], out[f"plate.J_{s}"][k] = impulse_F[j], impulse_P[j]

    delta, F, P = shoe_state()
    sample(0, F, P)
    steps = 0
    for k in range(1, n_samples):
        for _ in range(per_sample):
            _step(ops, dt)
            steps += 1
            delta_new, F_new, P_new = shoe_state()
            impulse_F += 0.5 * dt * (F + F_new)
            impulse_P += 0.5 * dt * (P + P_new)
            delta, F, P = delta_new, F_new, P_new
            if gate_dashpot:
                for j, s in enumerate(names):
                    now = bool(delta[j] > -params.delta0)
                    if now != touching[s]:
                        ops.updateParameter(model.dashpot_parameters[s], params.c_sr if now else 0.0)
                        touching[s] = now
        sample(k, F, P)
    out["wall_time"] = time.perf_counter() - start
    out["dt"] = dt
    out["steps"] = steps
    out["n_dof"] = model.n_dof = int(ops.systemSize())
    ops.wipe()
    return out


def _step(ops, dt: float, depth: int = 0) -> None:
    """One Newmark step; on a Newton failure retry with other algorithms, then in halves."""
    if ops.analyze(1, dt) == 0:
        return
    for algorithm in (("ModifiedNewton", "-initial"), ("KrylovNewton",), ("NewtonLineSearch",)):
        ops.algorithm(*algorithm)
        ok = ops.analyze(1, dt)
        ops.algorithm("Newton")
        if ok == 0:
            return
    if depth >= 4:
        raise RuntimeError(f"OpenSees: the Newmark step did not converge at t = {ops.getTime():.6f} s")
    _step(ops, dt / 2, depth + 1)
    _step(ops, dt / 2, depth + 1)


def shoe_curve(params: Parameters | None = None, delta=None) -> tuple[np.ndarray, np.ndarray]:
    """Drive one FE shoe element through the approaches ``delta`` [m]; returns (its deformation [m], its force [N]).

    The ``zeroLength`` shoe element sits between a fixed node and a node pulled
    through ``delta`` by a much stiffer spring (1e12 N/m) whose far end has the
    displacement imposed, so the system never turns singular at lift-off. The
    element's own deformation and force are returned, whatever path it takes
    (default: loading past the plate contact, unloading past lift-off and back).
    """
    ops = opensees()
    params = params or Parameters()
    if delta is None:
        delta = np.concatenate([np.linspace(0, 3 * params.d0, 61), np.linspace(3 * params.d0, -3 * params.delta0, 91),
                                np.linspace(-3 * params.delta0, 2 * params.d0, 71)])
    delta = np.asarray(delta, dtype=float)
    _start(ops)
    shoe_material(ops, 10, params)
    ops.uniaxialMaterial("Elastic", 2, 1.0e12)
    for tag in (1, 2, 3):
        ops.node(tag, 0.0, 0.0)
    ops.fix(1, 1, 1, 1)
    ops.fix(2, 0, 1, 1)
    ops.fix(3, 0, 1, 1)
    ops.element("zeroLength", 1, 1, 2, "-mat", 10, "-dir", 1)
    ops.element("zeroLength", 2, 2, 3, "-mat", 2, "-dir", 1)
    ops.timeSeries("Linear", 1)
    ops.pattern("Plain", 1, 1)
    ops.sp(3, 1, 1.0)  # node 3 moves with the load factor
    ops.constraints("Transformation")
    ops.numberer("Plain")
    ops.system("FullGeneral")
    ops.test("NormDispIncr", 1e-14, 10)
    ops.algorithm("Newton")
    ops.integrator("LoadControl", 0.0)
    ops.analysis("Static")
    deformation, force = np.empty(delta.size), np.empty(delta.size)
    previous = 0.0
    for i, d in enumerate(delta):
        ops.integrator("LoadControl", float(d - previous))
        if ops.analyze(1) != 0:
            raise RuntimeError(f"OpenSees: shoe element did not converge at Delta = {d}")
        previous = d
        deformation[i] = ops.eleResponse(1, "deformation")[0]
        force[i] = ops.eleResponse(1, "basicForce")[0]
    ops.wipe()
    return deformation, force


def rail_static_deflection(params: Parameters | None = None, load_z: float = 0.0, load: float = 1.0,
                           at=None) -> np.ndarray:
    """Static deflection [m] of one FE rail on its brackets under a lateral point ``load`` [N] at ``load_z`` [m].

    Returns w at the heights ``at`` (default: ``load_z``); every height asked for is a node of the FE mesh.
    """
    ops = opensees()
    params = params or Parameters()
    at = np.atleast_1d(np.asarray([load_z] if at is None else at, dtype=float))
    _start(ops)
    ops.uniaxialMaterial("Elastic", 7, params.k_b)
    node_z, bracket_z = _rail_heights(params, (load_z, *at))
    ground = []
    for j, zb in enumerate(bracket_z):
        ops.node(5000 + j, 0.0, float(zb))
        ops.fix(5000 + j, 1, 1, 1)
        ground.append(5000 + j)
    nodes, _, _, _ = _build_rail(ops, node_z, bracket_z, ground, params, 10000, 10000, 1)
    ops.timeSeries("Constant", 1)
    ops.pattern("Plain", 1, 1)
    ops.load(nodes[int(np.argmin(np.abs(node_z - load_z)))], float(load), 0.0, 0.0)
    _static_equilibrium(ops)
    w = np.array([ops.nodeDisp(nodes[int(np.argmin(np.abs(node_z - z)))], 1) for z in at])
    ops.wipe()
    return w


def rail_frequencies(params: Parameters | None = None, n: int = 10) -> np.ndarray:
    """Lowest ``n`` natural frequencies [Hz] of one FE rail on its (fixed) brackets."""
    ops = opensees()
    params = params or Parameters()
    _start(ops)
    ops.uniaxialMaterial("Elastic", 7, params.k_b)
    node_z, bracket_z = _rail_heights(params, ())
    ground = []
    for j, zb in enumerate(bracket_z):
        ops.node(5000 + j, 0.0, float(zb))
        ops.fix(5000 + j, 1, 1, 1)
        ground.append(5000 + j)
    _build_rail(ops, node_z, bracket_z, ground, params, 10000, 10000, 1)
    w2 = np.array(ops.eigen(n))
    ops.wipe()
    return np.sqrt(w2) / (2 * math.pi)


def eigen_frequencies(params: Parameters | None = None, landing: int = 1, n: int = 6) -> np.ndarray:
    """Lowest ``n`` undamped natural frequencies [Hz] of the whole parked FE system about its preloaded state."""
    ops = opensees()
    params = params or Parameters()
    model = build_model(params, landing, rayleigh=False)
    _hold_supports(ops, model)
    _static_equilibrium(ops)
    w2 = np.array(ops.eigen(n))
    ops.wipe()
    return np.sqrt(np.abs(w2)) / (2 * math.pi)


def _lowpass(series: dict, shoe_name: str) -> np.ndarray:
    """Low-passed contact force on the output grid (measures.low_passed of the cumulative impulse) [N]."""
    from .. import measures

    t_mid, f = measures.low_passed(series, f"shoe.J_{shoe_name}")
    return np.interp(series["time"], t_mid, f)


def _signal(series: dict, name: str) -> np.ndarray:
    if name == "shoe.F_UL lowpass":
        return _lowpass(series, "UL")
    return np.asarray(series[name], dtype=float)


def compare(zhai: dict, ref: dict, signals=SIGNALS) -> list[dict]:
    """Peak and RMS of each signal in both runs and their differences [%], on the common output grid.

    Displacements and rotations: peak = max |x|, RMS of x. Forces: peak = max F, RMS of F - F(0) (the
    fluctuation about the preloaded state; the plate force P(0) = 0). Impulses: peak = final cumulative value, RMS of the history.
    ``rms_of_difference_pct`` is the RMS of the pointwise difference over the RMS of the Zhai signal.
    """
    rows = []
    for name in signals:
        a, b = _signal(zhai, name), _signal(ref, name)
        n = min(a.size, b.size)
        a, b = a[:n], b[:n]
        if name.startswith(("shoe.F", "plate.P")):
            pa, pb = float(a.max()), float(b.max())
            fa, fb = a - a[0], b - b[0]
        elif name.startswith("plate.J"):
            pa, pb = float(a[-1]), float(b[-1])
            fa, fb = a, b
        else:
            pa, pb = float(np.abs(a).max()), float(np.abs(b).max())
            fa, fb = a, b
        ra, rb = float(np.sqrt(np.mean(fa**2))), float(np.sqrt(np.mean(fb**2)))
        rows.append({"signal": name, "peak_zhai": pa, "peak_ref": pb, "peak_diff_pct": _pct(pb, pa),
                     "rms_zhai": ra, "rms_ref": rb, "rms_diff_pct": _pct(rb, ra),
                     "rms_of_difference_pct": 100.0 * float(np.sqrt(np.mean((fb - fa) ** 2))) / ra if ra else math.nan})
    return rows


def _pct(value: float, reference: float) -> float:
    return 100.0 * (value - reference) / abs(reference) if reference else math.nan


NOTES = [
    "Rope: N pre-tensioned corotational trusses (same N as the library), lumped masses rho l h, lateral motion "
    "only; truss EA = 1 N so the tension stays the pre-stress (the library's string has no stretching term).",
    "Rope damping c_r is exact in both: mass-proportional Rayleigh alpha = c_r / rho on the rope nodes.",
    "Rail damping differs: modal in the library, Rayleigh on the FE rails and brackets (OpenSees has no modal "
    "damping of one part of a model); see the last note for the numbers.",
    "Rails: the FE keeps every beam mode; the library keeps n_rail_modes plus the static residual flexibility "
    "of the dropped ones; FE nodes at the shoes, the library interpolates its modes there.",
    "Car: rigid arms of very stiff corotational beams; the restoring moment -T h_T theta comes from geometry "
    "with the last link's tension (the library uses m_car g, 0.1 % apart).",
    "Shoes: Parallel(InitStrain(one-sided Elastic k_e, delta0), ElasticPPGap k_cr, d0); the roller dashpot is "
    "switched at step ends in the FE (one step late), inside the step in the library.",
    "Integration: FE implicit Newmark average acceleration with Newton, fixed step (1e-3 s by default); "
    "library explicit modified Zhai with breakpoint splitting.",
    "Plate impacts: raw peak forces do not converge (MODEL.md §9); compare the low-passed force "
    "(measures.low_passed, 20 Hz) and the cumulative plate impulse.",
]


def crosscheck(duration: float = 30.0, cases=DEFAULT_CASES, params: Parameters | None = None,
               dt: float | None = None) -> dict:
    """Run the library (modified Zhai) and the OpenSees FE model on parked-car cases and compare them.

    Parameters
    ----------
    duration : float
        Simulated time of each case [s].
    cases : sequence of str
        Parked named experiments (default the bottom landing, the paper's Figure 8, and the middle landing).
    params : Parameters, optional
        Model parameters shared by both (default Table 1).
    dt : float, optional
        FE time step [s] (default: :func:`run_fe`'s).

    Returns
    -------
    dict
        ``name``, ``rows`` (case, signal, peak_zhai, peak_ref, peak_diff_pct, rms_zhai, rms_ref,
        rms_diff_pct, rms_of_difference_pct), ``timing`` (case, zhai_s, ref_s wall times, and
        zhai_cpu_s, ref_cpu_s, zhai_dt, ref_dt, ref_equations, ref_steps), ``series``
        ({case: {time, zhai: {signal: array}, ref: {signal: array}}}) and ``notes``; SI units.
    """
    from ..simulate import simulate

    opensees()  # fail early and clearly if openseespy is missing
    params = params or Parameters()
    rows, timing, series = [], [], {}
    for case in cases:
        start, cpu = time.perf_counter(), time.process_time()
        res = simulate(case, params, duration=duration)
        zhai_s, zhai_cpu = time.perf_counter() - start, time.process_time() - cpu
        zhai = {name: res[name] for name in res.columns}
        cpu = time.process_time()
        ref = run_fe(params, case, duration, dt=dt)
        ref_cpu = time.process_time() - cpu
        for row in compare(zhai, ref):
            rows.append({"case": case, **row})
        timing.append({"case": case, "zhai_s": zhai_s, "ref_s": float(ref["wall_time"]), "zhai_cpu_s": zhai_cpu,
                       "ref_cpu_s": ref_cpu, "zhai_dt": float(res.dt), "ref_dt": float(ref["dt"]),
                       "ref_equations": int(ref["n_dof"]), "ref_steps": int(ref["steps"])})
        series[case] = {"time": np.asarray(zhai["time"]),
                        "zhai": {s: _signal(zhai, s) for s in SIGNALS},
                        "ref": {s: _signal(ref, s) for s in SIGNALS}}
    return {"name": "OpenSees FE", "rows": rows, "timing": timing, "series": series,
            "notes": list(NOTES) + [_damping_note(params)]}


def _damping_note(params: Parameters) -> str:
    """The rail Rayleigh coefficients and the damping ratio they give between the two matched modes."""
    from ..rail import rail_model

    omega = rail_model(params).omega
    alpha, beta = _rail_rayleigh(params)
    w_mid = math.sqrt(alpha / beta)
    return (f"Rail Rayleigh damping alpha = {alpha:.4g} 1/s, beta = {beta:.4g} s: {params.zeta_rail:.1%} at "
            f"{omega[0] / (2 * math.pi):.1f} and {omega[-1] / (2 * math.pi):.1f} Hz, {math.sqrt(alpha * beta):.2%} "
            f"at {w_mid / (2 * math.pi):.1f} Hz, growing with frequency above (the library: {params.zeta_rail:.1%} "
            f"on each of its {omega.size} kept modes; the dropped ones are static flexibility only).")
