"""ElevatorDrive FMU: the seven-stage run of the car (MODEL.md §8).

A thin adapter over :class:`elevator_sway.fmu.components.DriveComponent` (:class:`elevator_sway.profile.Profile`):
the rope length l, speed v = dl/dt (> 0 going down), acceleration a and jerk.
"""
import elevator_sway_fmu_boot

elevator_sway_fmu_boot.prepare()

from pythonfmu import DefaultExperiment  # noqa: E402

from elevator_sway.fmu.components import DriveComponent  # noqa: E402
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
        p = Parameters()
        self.declare("l_start", "parameter", p.rope_length_at_landing(1), "m", "rope length at the start "
                     "(167.4 m = bottom landing)", 0.0, 2000.0, lo_open=True)
        self.declare("l_total", "parameter", 150.0, "m", "travel distance", 0.0, 2000.0, lo_open=True)
        self.declare("t_total", "parameter", 36.0, "s", "run time", 0.0, 1e4, lo_open=True)
        self.declare("v_max", "parameter", 5.0, "m/s", "top speed", 0.0, 20.0, lo_open=True)
        self.declare("a_max", "parameter", 1.0, "m/s2", "top acceleration", 0.0, A_MAX_LIMIT, lo_open=True)
        self.declare("direction", "parameter", 1, "1", "1 = up (the rope shortens), -1 = down", -1, 1, kind=int)
        self.declare("t_start", "parameter", 5.0, "s", "time at which the car starts", 0.0, 1e9)
        self.declare("parked", "parameter", False, "1", "true: the car stands at l_start (the run parameters are "
                     "ignored)", kind=bool)
        self.declare("l", "output", 0.0, "m", "rope length from the sheave to the car")
        self.declare("v", "output", 0.0, "m/s", "car speed dl/dt, > 0 going down")
        self.declare("a", "output", 0.0, "m/s2", "car acceleration dv/dt")
        self.declare("jerk", "output", 0.0, "m/s3", "car jerk da/dt")
        self.component = None

    def initialise(self) -> None:
        v = self.values
        if v["direction"] not in DIRECTIONS:
            raise ValueError(f"direction = {v['direction']} must be 1 (up) or -1 (down)")
        self.component = DriveComponent(v["l_start"], v["l_total"], v["t_total"], v["v_max"], v["a_max"],
                                        DIRECTIONS[v["direction"]], v["t_start"], t0=self.time, parked=v["parked"])
        for i, name in enumerate(("l", "v", "a", "jerk")):
            self.bind(name, self.component.out, i)

    def preview(self):
        self.initialise()
