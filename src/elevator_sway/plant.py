"""The nonlinear model as a discrete-time python-control system, for controllers in the loop.

:func:`plant` wraps :class:`elevator_sway.fmu.components.ElevatorComponent`, the component behind the
ElevatorRopeCarRail FMU, as a :class:`control.NonlinearIOSystem` with sampling time ``dt``: its update
is the compiled co-simulation step over ``dt`` (its own Zhai steps inside, lift-off, retainer plates, a
moving car), so ``control.interconnect`` and ``control.input_output_response`` run any python-control
controller, linear or not, against the nonlinear model. The named experiment supplies the roof sway and
the drive at each sample; the inputs are the actuator's force and moment (and, with
``external_sway=True``, the roof's displacement and velocity, e.g. from a building model of your own).

Signals carry the CSV/FMU names in python-control's spelling (:func:`elevator_sway.linear.control_name`):
inputs ``actuator_F`` [N], ``actuator_M`` [N.m] (``building_y_roof`` [m], ``building_v_roof`` [m/s]);
outputs ``rope_y_mid`` [m], ``car_y`` [m], ``car_theta`` [rad], ``car_a_y`` [m/s2], ``shoe_F_UL`` ... [N],
``plate_P_*`` [N], ``plate_gap_*`` [m], ``drive_l`` [m], ``building_y_roof`` [m], ... (all columns of
``elevator-sway run`` but time). Unlike the linear model's, these are absolute values (a shoe force
includes its preload), as in the CSV.

The system's state is the component's complete state, flattened (rope, car and rail coordinates with
their rates and accelerations, the solver's carried values, the inputs reached): the update and output
functions are pure functions of (t, x, u), as python-control requires, and ``plant.x0`` is the state at
rest at the experiment's start. Inputs act as in the FMU: given at a sample, carried over the step.
"""
from __future__ import annotations

import numpy as np

from .linear import control_name
from .parameters import Parameters
from .solver import COLUMNS

__all__ = ["plant", "PLANT_OUTPUTS"]

PLANT_OUTPUTS = tuple(control_name(c) for c in COLUMNS if c != "time")
"""Output names of :func:`plant` (the recorded columns but time, python-control spelling)."""

_STATE_KEYS = ("X", "V", "A", "A_prev", "carry", "shoes", "u", "reached", "row", "status")


def plant(params: Parameters | None = None, dt: float = 0.01, experiment: str = "stationary-bottom",
          external_sway: bool = False, name: str = "elevator", **settings):
    """The nonlinear elevator model as a discrete-time :class:`control.NonlinearIOSystem`.

    Parameters
    ----------
    params : Parameters, optional
        Physical and numerical parameters (default :class:`Parameters()`).
    dt : float
        Sampling time [s]: the communication step of the co-simulation component (its Zhai steps are
        chosen inside it, as in the FMU).
    experiment : str
        Named experiment (``elevator-sway experiments``) that supplies the drive and, unless
        ``external_sway``, the roof sway at each sample.
    external_sway : bool
        Take the roof's displacement and velocity as the inputs ``building_y_roof`` [m] and
        ``building_v_roof`` [m/s] instead of the experiment's sway.
    name : str
        The system's name in python-control (signals are addressed as ``elevator.car_a_y``).
    **settings
        Scenario settings of the experiment (``landing``, ``v_max``, ...).

    Returns
    -------
    control.NonlinearIOSystem
        Discrete-time (sampling time ``dt``), inputs ``[building_y_roof, building_v_roof,] actuator_F,
        actuator_M``, outputs :data:`PLANT_OUTPUTS`; its attribute ``x0`` is the initial state and
        ``scenario`` the experiment's :class:`~elevator_sway.experiments.Scenario`.
    """
    import control

    from .experiments import experiment as make_experiment
    from .fmu.components import ElevatorComponent

    params = Parameters() if params is None else params
    if not (isinstance(dt, (int, float)) and np.isfinite(dt) and 0 < dt <= 1.0):
        raise ValueError(f"dt = {dt!r} s: the sampling time must be in (0, 1] s")
    scenario = make_experiment(experiment, params, **settings)
    comp = ElevatorComponent(params, scenario.inputs([0.0])[0], t0=0.0)
    template = comp.get_state()
    if set(template) != set(_STATE_KEYS):
        raise RuntimeError(f"the component's state holds {sorted(template)}; plant.py expects {list(_STATE_KEYS)}")
    shapes = [template[k].shape for k in _STATE_KEYS]
    sizes = [int(np.prod(s)) for s in shapes]
    offsets = np.cumsum([0] + sizes)
    row_at = offsets[_STATE_KEYS.index("row")]
    out_cols = np.array([COLUMNS.index(c) for c in COLUMNS if c != "time"]) + row_at

    def load(x):
        comp.set_state({k: np.asarray(x[offsets[n]:offsets[n + 1]]).reshape(shapes[n])
                        for n, k in enumerate(_STATE_KEYS)})

    def dump():
        state = comp.get_state()
        return np.concatenate([np.ravel(state[k]) for k in _STATE_KEYS])

    n_ext = 2 if external_sway else 0

    def update(t, x, u, _params):
        load(x)
        row = scenario.inputs([t])[0]
        if external_sway:
            row[0], row[1] = u[0], u[1]
        row[5], row[6] = u[n_ext], u[n_ext + 1]
        # the sample times python-control passes are k dt; the component counts its own Zhai steps
        comp.step(comp.time if abs(t - comp.time) <= 1e-9 * max(1.0, abs(t)) else t, dt, row)
        return dump()

    def output(t, x, u, _params):
        return x[out_cols]

    inputs = (["building_y_roof", "building_v_roof"] if external_sway else []) + ["actuator_F", "actuator_M"]
    sys = control.NonlinearIOSystem(update, output, inputs=inputs, outputs=list(PLANT_OUTPUTS),
                                    states=offsets[-1], dt=dt, name=name)
    sys.x0 = dump()
    sys.scenario = scenario
    return sys
