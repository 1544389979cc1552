"""SwayOperation FMU: the sway-control operation (issue 17) that parks the car at a safe landing after a large sway.

A thin adapter over :class:`elevator_sway.operation.SwayOperation`. Inputs: the roof motion (y_roof, a_roof, from
BuildingSway), where the car will next stand still (l_stop) and the nearest point at which it can (l_brake), both
from ElevatorDrive: the target is the nearest safe landing ahead (:meth:`SwayOperation.target`). Output: command.l, the rope
length of the landing the car is sent to (0 = normal service), which ElevatorDrive takes as its input command.l.
The safe landings are those the resonance map rates for the building period T1 at score <= max_score (0.3,
:func:`elevator_sway.operation.safe_landings`), computed at initialisation for the default Parameters' hoistway,
rope, car and rails with that T1; an empty table is refused there (fmi2Error with the reason logged).
"""
import elevator_sway_fmu_boot

elevator_sway_fmu_boot.prepare()

from pythonfmu import DefaultExperiment  # noqa: E402
from pythonfmu.enums import Fmi2Status  # noqa: E402

from elevator_sway.fmu.slave import SafeSlave  # noqa: E402
from elevator_sway.operation import DEFAULT_PARK_SCORE, OPERATION_DEFAULTS, SENSOR_CODES, safe_landings  # noqa: E402
from elevator_sway.operation import SwayOperation as OperationComponent  # noqa: E402
from elevator_sway.parameters import Parameters  # noqa: E402

SENSOR_NAMES = {code: name for name, code in SENSOR_CODES.items()}
OUTPUTS = ("command.l", "command.landing", "tripped", "trips")




class SwayOperation(SafeSlave):
    """Sway-control operation: trip on roof sway, send the car to the nearest safe landing, reset after calm."""

    author = "elevator-sway"
    description = ("Sway-control operation of a tall building's elevator: trips when the roof displacement (or "
                   "acceleration) level stays above trip_level for hold_time, commands the drive to the nearest "
                   "landing the resonance map rates safe for T1, and resumes normal service after the level stays "
                   "below reset_level for reset_time")
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=300.0, step_size=0.01)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        p = Parameters()
        self.declare("T1", "parameter", p.T1, "s", "building period: the resonance map rates the landings for it",
                     0.2, 30.0)
        self.declare("max_score", "parameter", DEFAULT_PARK_SCORE, "1", "the car is parked only at landings whose "
                     "rope and car responses are at most this fraction of their hoistway maxima (default 0.3: a "
                     "margin of 0.2 below the resonance map's safe limit 0.5)", 0.0, 1.0, lo_open=True)
        d = OPERATION_DEFAULTS
        self.declare("sensor", "parameter", SENSOR_CODES[d["sensor"]], "1",
                     ", ".join(f"{c} = roof {n}" for n, c in SENSOR_CODES.items()), min(SENSOR_NAMES),
                     max(SENSOR_NAMES), kind=int)
        self.declare("trip_level", "parameter", d["trip_level"], "1", "trip threshold of the sensor level, > 0 [m for the "
                     "displacement sensor, m/s2 for the acceleration sensor]", 0.0, 100.0, lo_open=True)
        self.declare("hold_time", "parameter", d["hold_time"], "s", "time the level must stay above trip_level", 0.0, 1e4)
        self.declare("reset_level", "parameter", d["reset_level"], "1", "reset threshold, > 0 and <= trip_level [m or m/s2, as "
                     "trip_level]", 0.0, 100.0, lo_open=True)
        self.declare("reset_time", "parameter", d["reset_time"], "s", "time the level must stay below reset_level before "
                     "normal service resumes", 0.0, 1e5)
        self.declare("window", "parameter", 0.0, "s", "peak-hold window of the sensor (0 = T1)", 0.0, 1e3)
        self.declare("y_roof", "input", 0.0, "m", "roof displacement relative to the ground (BuildingSway y_roof)")
        self.declare("a_roof", "input", 0.0, "m/s2", "roof acceleration relative to the ground (BuildingSway a_roof)")
        self.declare("l_stop", "input", p.rope_length_at_landing(1), "m", "rope length at which the car will next "
                     "stand still (ElevatorDrive l_stop)")
        self.declare("l_brake", "input", p.rope_length_at_landing(1), "m", "nearest rope length at which the car "
                     "can come to rest (ElevatorDrive l_brake): the target is the nearest safe landing at or beyond it "
                     "in the direction of travel")
        self.declare("command.l", "output", 0.0, "m", "rope length of the landing the car is sent to; 0 = none "
                     "(normal service)")
        self.declare("command.landing", "output", 0.0, "1", "the landing the car is sent to; 0 = none")
        self.declare("tripped", "output", 0.0, "1", "1 while the operation is tripped")
        self.declare("trips", "output", 0.0, "1", "how many times it has tripped")
        self.component = None

    def initialise(self) -> None:
        v = self.values
        if v["sensor"] not in SENSOR_NAMES:
            codes = " or ".join(f"{c} ({n})" for c, n in SENSOR_NAMES.items())
            raise ValueError(f"sensor = {v['sensor']} must be {codes}; {list(SENSOR_CODES)}")
        params = Parameters(T1=v["T1"])
        safe = safe_landings(params, max_score=v["max_score"])
        self.component = OperationComponent(params, safe, sensor=SENSOR_NAMES[v["sensor"]], trip_level=v["trip_level"],
                                       hold_time=v["hold_time"], reset_level=v["reset_level"],
                                       reset_time=v["reset_time"], window=v["window"] or None, t0=self.time)
        self.log(f"safe landings for T1 = {v['T1']:g} s: {safe}", Fmi2Status.ok, "logAll")

    def advance(self, t: float, h: float):
        v = self.values
        out = self.component.step(t, h, v["y_roof"], v["a_roof"], v["l_stop"], v["l_brake"])
        return {name: out[name] for name in OUTPUTS}

    def preview(self):
        self.initialise()
