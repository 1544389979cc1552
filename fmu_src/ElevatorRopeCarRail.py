"""ElevatorRopeCarRail FMU: traction rope, car, roller guide shoes and guide rails (MODEL.md §3-§7, §9).

A thin adapter: every equation lives in ``elevator_sway`` (shipped in the FMU's resources); the component is
:class:`elevator_sway.fmu.components.ElevatorComponent`. Inputs: the roof sway (building.y_roof,
building.v_roof), the car's motion (drive.l, drive.v, drive.a) and an active guide force and moment
(actuator.F, actuator.M). Left unset, the inputs are the default experiment, stationary-bottom, for the parameters
set: no sway, no force, and the car parked at the bottom landing (drive.l follows the parameters that place the
landings: H, h_T, h_B, storey_height, n_landings; its declared start is that length for the defaults).

Parameters are tunable between communication points (a change acts from the next step on and the run continues
from its state: a new N re-samples the rope, a new rail or mode count projects the rails' motion onto the new
modes), except the building height H, which is fixed. On Linux the C shim runs doStep and the exchange of inputs and
outputs on the compiled fast path, without Python; fmu.python_steps counts the steps that went through Python.
"""
import elevator_sway_fmu_boot

elevator_sway_fmu_boot.prepare()

import dataclasses  # noqa: E402

from pythonfmu import DefaultExperiment  # noqa: E402

from elevator_sway.fmu.components import ELEVATOR_OUTPUTS, FIXED_PARAMETERS, ElevatorComponent  # noqa: E402
from elevator_sway.fmu.slave import SafeSlave  # noqa: E402
from elevator_sway.parameters import Parameters  # noqa: E402
from elevator_sway.solver import COLUMNS, K_DT, UNITS  # noqa: E402
from elevator_sway.system import INPUTS  # noqa: E402

_DEFAULTS = Parameters()
_COLUMN = {c: i for i, c in enumerate(COLUMNS)}
_HOISTWAY = ("H", "h_T", "h_B", "storey_height", "n_landings")  # the parameters that place the landings
_INPUTS = {  # name: (start, unit, description[, min, max])
    "building.y_roof": (0.0, "m", "roof sway displacement Y (the sheave moves psi(H) Y, bracket j psi(z_j) Y); "
                        "beyond 10 m no building sways", -10.0, 10.0),
    "building.v_roof": (0.0, "m/s", "roof sway velocity dY/dt (carries building.y_roof forward within a step)",
                        -50.0, 50.0),
    "drive.l": (_DEFAULTS.rope_length_at_landing(1), "m",
                "rope length from the sheave to the car hitch; must lie in the hoistway "
                "[rope_length_min, rope_length_max] of the parameters (5.4 ... 167.4 m by default). Not set, it is "
                "the rope length at the bottom landing for the parameters set (H - z_c(1) - h_T; the start value "
                "is that for the defaults)"),
    "drive.v": (0.0, "m/s", "car speed dl/dt, > 0 going down (carries drive.l forward within a step)"),
    "drive.a": (0.0, "m/s2", "car acceleration dv/dt, |a| < g (carries drive.l and drive.v forward)"),
    "actuator.F": (0.0, "N", "active guide force on the car at its centre, +y (held over a step)"),
    "actuator.M": (0.0, "N.m", "active guide moment on the car, positive turning the top to +y (held over a step)"),
}
_OUTPUT_TEXT = {
    "rope.y_mid": "rope lateral displacement at its midpoint", "car.y": "car centre lateral displacement",
    "car.theta": "car rotation, positive with the top to +y", "car.a_y": "car centre lateral acceleration",
    "rope.T_top": "rope tension at the sheave", "rope.F_car": "lateral pull of the rope on the car",
    "solver.splits": "breakpoint splits of Zhai steps so far (lift-off and plate crossings)",
    "rope.y_max": "largest |lateral displacement| of the rope relative to the hoistway (the building at that "
                  "height) over its length",
    "rope.x_at_max": "distance from the sheave at which rope.y_max occurs",
    "rope.exceed_time": "time so far with rope.y_max above the clearance parameter (judged at the communication "
                        "points)",
    "rope.exceedances": "episodes so far with rope.y_max above the clearance parameter (judged at the communication "
                        "points)",
}
_SHOE_TEXT = {"shoe.F": "roller guide contact force of shoe {s} (compression > 0)",
              "plate.P": "retainer plate contact force of shoe {s}",
              "plate.gap": "retainer plate clearance of shoe {s} (0 = plate on the rail)",
              "shoe.J": "cumulative impulse of the contact force of shoe {s}",
              "plate.J": "cumulative impulse of the plate force of shoe {s}"}
_SHOE_NAMES = {"UL": "upper left", "UR": "upper right", "LL": "lower left", "LR": "lower right"}


def _output_description(name: str) -> str:
    if name in _OUTPUT_TEXT:
        return _OUTPUT_TEXT[name]
    base, shoe = name.rsplit("_", 1)
    return _SHOE_TEXT[base].format(s=f"{shoe} ({_SHOE_NAMES[shoe]})")


class ElevatorRopeCarRail(SafeSlave):
    """Coupled rope-car-shoe-rail model of a high-speed elevator under building sway (Zhai sub-steps)."""

    author = "elevator-sway"
    description = ("Horizontal vibration of a high-speed elevator: variable-length traction rope, rigid car, four "
                   "roller guide shoes with pre-load, lift-off and retainer plates, two multi-span guide rails on "
                   "elastic brackets, driven by building sway (modified Zhai method, MODEL.md §3-§9)")
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=120.0, step_size=0.01)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for f in dataclasses.fields(Parameters):
            m = f.metadata
            kind = bool if f.type in (bool, "bool") else int if f.type in (int, "int") else float
            structural = f.name in FIXED_PARAMETERS
            text = m["description"] + (" (fixed during a run)" if structural else "")
            if f.name in ("T1", "A_roof", "zeta_building", "participation", "modal_mass"):
                text += " (not used by this FMU: the sway is the input building.y_roof)"
            if m["min_open"] or m["max_open"]:  # modelDescription's min/max cannot say that a bound is excluded
                lo = ("(" if m["min_open"] else "[") + f"{m['min']:g}"
                hi = f"{m['max']:g}" + (")" if m["max_open"] else "]")
                text += f" (allowed {lo}, {hi}: an excluded bound is refused)"
            if f.name == "output_interval":
                text += (" (in this FMU the outputs are at the communication points; the automatic dt is the "
                         "largest output_interval / k under the stability bound)")
            self.declare(f.name, "parameter", f.default, m["unit"], text, m["min"], m["max"], kind=kind,
                         lo_open=m["min_open"], hi_open=m["max_open"], tunable=not structural)
        for name in INPUTS:
            start, unit, text, *bounds = _INPUTS[name]
            self.declare(name, "input", start, unit, text, *bounds)
        units = dict(zip(COLUMNS, UNITS))
        for name in ELEVATOR_OUTPUTS:
            self.declare(name, "output", 0.0, units[name], _output_description(name))
        self.declare("solver.dt", "output", 0.0, "s", "Zhai step taken in the last communication step")
        self.component = None

    def initialise(self) -> None:
        params = Parameters(**self.parameter_values())
        if "drive.l" not in self.host_set and "drive.l" not in self.start_values:
            self.values["drive.l"] = params.rope_length_at_landing(1)  # parked at the bottom of this hoistway
        try:
            component = ElevatorComponent(params, [self.values[n] for n in INPUTS], t0=self.time)
        except ValueError as e:  # (InputError, or the component's own check of the start)
            if not str(e).startswith("drive.l "):
                raise
            moved = [f"{n} = {getattr(params, n):g}" for n in _HOISTWAY if getattr(params, n) != getattr(_DEFAULTS, n)]
            raise type(e)(f"{e}; {' and '.join(moved) or 'the parameters'} place the landings there: set drive.l "
                             f"(or the drive's l_start) inside, e.g. {params.rope_length_at_landing(1):.6g} m at the "
                             "bottom landing") from None
        self._adopt(component)

    def retune(self) -> None:
        """Tunable parameters changed: continue the state with the new parameters (ElevatorComponent.continued)."""
        self._adopt(self.component.continued(Parameters(**self.parameter_values())))

    def _adopt(self, component: ElevatorComponent) -> None:
        self.component = component
        # the variables live in the component's arrays (its compiled step and the shim's fast path use them)
        for j, name in enumerate(INPUTS):
            self.bind(name, component.u, j)
        for name in ELEVATOR_OUTPUTS:
            self.bind(name, component.row, _COLUMN[name])
        self.bind("solver.dt", component.solver.carry, K_DT)
