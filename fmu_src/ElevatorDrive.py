"""ElevatorDrive FMU: the seven-stage run of the car (MODEL.md §8).

A thin adapter over :class:`elevator_sway.fmu.components.DriveComponent` (:class:`elevator_sway.profile.Profile`):
the rope length l, speed v = dl/dt (> 0 going down), acceleration a and jerk. Its start values are the default
experiment, stationary-bottom: the car parked at the bottom landing (parked = true, l_start = the rope length
there for the default Parameters). With parked = false the run parameters' start values are up-5's run.
"""
import elevator_sway_fmu_boot

elevator_sway_fmu_boot.prepare()

from pythonfmu import DefaultExperiment  # noqa: E402

from elevator_sway.experiments import ExperimentSettings  # noqa: E402
from elevator_sway.fmu.components import DriveComponent  # noqa: E402
from elevator_sway.fmu.kernels import DRIVE_OUT  # noqa: E402
from elevator_sway.fmu.slave import SafeSlave  # noqa: E402
from elevator_sway.parameters import Parameters  # noqa: E402
from elevator_sway.profile import A_MAX_LIMIT  # noqa: E402

DIRECTIONS = {1: "up", -1: "down"}


class ElevatorDrive(SafeSlave):
    """Seven-stage elevator run: jerk-limited acceleration, constant acceleration, cruise, and back to rest."""

    author = "elevator-sway"
    description = ("Seven-stage run of an elevator car (MODEL.md §8): rope length l, speed v = dl/dt (> 0 going "
                   "down), acceleration and jerk; the car stands still before t_start and after the run")
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=46.0, step_size=0.01)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        p, run = Parameters(), ExperimentSettings()  # the run's start values: up-5's (Table 2 case 5, up)
        l_bottom = p.rope_length_at_landing(1)
        self.declare("l_start", "parameter", l_bottom, "m", f"rope length at the start ({l_bottom:g} m = bottom "
                     "landing of the default building)", 0.0, 2000.0, lo_open=True)
        self.declare("l_total", "parameter", run.l_total, "m", "travel distance", 0.0, 2000.0, lo_open=True)
        self.declare("t_total", "parameter", run.t_total, "s", "run time", 0.0, 1e4, lo_open=True)
        self.declare("v_max", "parameter", run.v_max, "m/s", "top speed", 0.0, 20.0, lo_open=True)
        self.declare("a_max", "parameter", run.a_max, "m/s2", "top acceleration", 0.0, A_MAX_LIMIT, lo_open=True)
        self.declare("direction", "parameter", 1 if run.direction == "up" else -1, "1",
                     "1 = up (the rope shortens), -1 = down", -1, 1, kind=int)
        self.declare("t_start", "parameter", run.t_rest, "s", "time at which the car starts", 0.0, 1e9)
        self.declare("parked", "parameter", True, "1", "true (the default experiment, stationary-bottom): the car "
                     "stands at l_start and the run parameters are ignored; false: the run", kind=bool)
        self.declare("command.l", "input", 0.0, "m", "target rope length commanded by the sway-control operation "
                     "(SwayOperation command.l; 0 = none): in flight, a stop there if it lies at or beyond l_brake "
                     "in the direction of travel; else, once the car stands still, a run with v_max and a_max", 0.0, 2000.0)
        self.declare("l", "output", 0.0, "m", "rope length from the sheave to the car")
        self.declare("v", "output", 0.0, "m/s", "car speed dl/dt, > 0 going down")
        self.declare("a", "output", 0.0, "m/s2", "car acceleration dv/dt")
        self.declare("jerk", "output", 0.0, "m/s3", "car jerk da/dt")
        self.declare("l_stop", "output", 0.0, "m", "rope length at which the car will next stand still")
        self.declare("l_brake", "output", 0.0, "m", "nearest rope length at which the car can come to rest within "
                     "its limits (a command.l at or beyond it in the direction of travel re-plans the run in flight)")
        self.component = None

    def initialise(self) -> None:
        v = self.values
        if v["direction"] not in DIRECTIONS:
            raise ValueError(f"direction = {v['direction']} must be 1 (up) or -1 (down)")
        self.component = DriveComponent(v["l_start"], v["l_total"], v["t_total"], v["v_max"], v["a_max"],
                                        DIRECTIONS[v["direction"]], v["t_start"], t0=self.time, parked=v["parked"])
        self.component.inputs[0] = v["command.l"]
        for i, name in enumerate(DRIVE_OUT):
            self.bind(name, self.component.out, i)
        self.bind("command.l", self.component.inputs, 0)

    def preview(self):
        self.initialise()
