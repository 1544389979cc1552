"""BuildingSway FMU: the roof motion that excites the elevator (MODEL.md §7).

A thin adapter over :class:`elevator_sway.fmu.components.BuildingComponent`: either the paper's sine
(excitation = 1), or the building's fundamental mode (excitation = 2) as a damped oscillator driven by a
ground acceleration ``ground.a`` (an accelerogram) and a modal wind force ``wind.F``. All parameters but the
excitation are tunable: a change between communication points continues the sway (a new period keeps the sine's
phase; see :meth:`BuildingComponent.continued`). Its start values are the default experiment's sway: the paper's
sine with the default Parameters' T1 and A_roof from t = 0.

A ground record can also come from a file, for a master or an SSP that has nothing to feed ``ground.a``: the String
parameter ``ground.file`` names a PEER ``.AT2`` or two-column CSV file (a relative name is looked up in the FMU's
resources folder, where an SSP's copy of the FMU ships its record; an absolute path is taken as it is), read with
``ground.units``, ``ground.scale`` and ``ground.baseline`` by :func:`elevator_sway.ground_motion.read_ground_motion`
and added to ``ground.a`` (:class:`BuildingComponent`'s ``record``). A missing or malformed file fails
initialisation (fmi2Error) with a logged message naming the file and its line.
"""
import elevator_sway_fmu_boot

elevator_sway_fmu_boot.prepare()

from pathlib import Path  # noqa: E402
from urllib.parse import urlparse  # noqa: E402
from urllib.request import url2pathname  # noqa: E402

from pythonfmu import DefaultExperiment  # noqa: E402
from pythonfmu.enums import Fmi2Status  # noqa: E402

from elevator_sway.fmu.components import BuildingComponent  # noqa: E402
from elevator_sway.fmu.slave import SafeSlave  # noqa: E402
from elevator_sway.ground_motion import read_ground_motion  # noqa: E402
from elevator_sway.parameters import Parameters  # noqa: E402

EXCITATIONS = {1: "sine", 2: "modal"}
TUNABLE = ("T1", "A_roof", "t_start", "zeta", "participation", "modal_mass")  # in BuildingComponent's order


class BuildingSway(SafeSlave):
    """Roof sway of a tall building: a sine, or the fundamental mode under ground motion and wind."""

    author = "elevator-sway"
    description = ("Roof sway of the building: the paper's sine Y = A_roof sin(2 pi (t - t_start) / T1), or the "
                   "fundamental mode (period T1, damping zeta) driven by a ground acceleration and a modal wind "
                   "force; y_roof is relative to the ground")
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=120.0, step_size=0.01)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.declare("excitation", "parameter", 1, "1", "1 = the paper's sine, 2 = fundamental-mode model driven by "
                     "ground.a and wind.F", 1, 2, kind=int)
        p = Parameters()  # the default experiment's sine; the modal building's defaults (zeta_building, ...)
        self.declare("T1", "parameter", p.T1, "s", "fundamental period of the building (tunable: a change keeps the "
                     "sine's phase)", 0.2, 30.0, tunable=True)
        self.declare("A_roof", "parameter", p.A_roof, "m", "roof amplitude of the sine (excitation = 1)", 0.0, 5.0,
                     tunable=True)
        self.declare("t_start", "parameter", 0.0, "s", "the sine starts at this time (zero before)", 0.0, 1e9,
                     tunable=True)
        self.declare("zeta", "parameter", p.zeta_building, "1", "damping ratio of the fundamental mode (excitation = 2)",
                     0.0, 0.99, tunable=True)
        self.declare("participation", "parameter", p.participation, "1",
                     "modal participation factor of the ground motion at the roof (1.591: cubic cantilever shape, "
                     "uniform mass)", 0.0, 10.0, tunable=True)
        self.declare("modal_mass", "parameter", p.modal_mass, "kg", "generalised mass of the fundamental mode for the wind "
                     "force (roof-normalised shape)", 1.0, 1e12, tunable=True)
        self.declare("ground.file", "parameter", "", "1", "ground acceleration record (excitation = 2): a PEER .AT2 "
                     "file, or a CSV of time [s], acceleration; a relative name is in the FMU's resources folder; "
                     "empty: none (the record is added to ground.a)", kind=str)
        self.declare("ground.units", "parameter", 1, "1", "units of a CSV record's acceleration: 1 = m/s2, 2 = g "
                     "(9.80665 m/s2); an .AT2 file is in g whatever this says", 1, 2, kind=int)
        self.declare("ground.scale", "parameter", 1.0, "1", "factor on the ground record", 0.0, 1e3, lo_open=True)
        self.declare("ground.baseline", "parameter", False, "1", "subtract the record's time-weighted mean "
                     "(baseline correction, after the scale)", kind=bool)
        self.declare("ground.a", "input", 0.0, "m/s2", "ground acceleration (excitation = 2; held over a step)")
        self.declare("wind.F", "input", 0.0, "N", "modal wind force on the fundamental mode (excitation = 2)")
        self.declare("y_roof", "output", 0.0, "m", "roof displacement relative to the ground")
        self.declare("v_roof", "output", 0.0, "m/s", "roof velocity relative to the ground")
        self.declare("a_roof", "output", 0.0, "m/s2", "roof acceleration relative to the ground")
        self.component = None

    def record(self):
        """The ground record named by ground.file (None for none), read as :func:`read_ground_motion` reads it."""
        name = self.values["ground.file"]
        if not name:
            return None
        if EXCITATIONS[self.values["excitation"]] != "modal":
            raise ValueError(f"ground.file = {name!r}: a ground record drives the modal building only (excitation "
                             "= 2)")
        path = Path(name)
        if not path.is_absolute():
            resources = self.resources or ""
            if resources.startswith("file:"):
                resources = url2pathname(urlparse(resources).path)
            path = Path(resources) / path
        if not path.is_file():
            raise FileNotFoundError(f"ground.file = {name!r}: no file {path}")
        units = {1: "m/s2", 2: "g"}[self.values["ground.units"]]
        key = (str(path), path.stat().st_mtime_ns, units, self.values["ground.scale"], self.values["ground.baseline"])
        if getattr(self, "_record", (None, None))[0] != key:  # (read once, not at every preview)
            self._record = key, read_ground_motion(path, units=None if path.suffix.lower() == ".at2" else units,
                                                   scale=key[3], baseline_correct=key[4])
        return self._record[1]

    def initialise(self) -> None:
        v = self.values
        record = self.record()
        if record is not None:
            self.log(f"ground record {v['ground.file']}: {record.t.size} samples over {record.t[-1]:g} s, peak "
                     f"{record.pga:.4g} m/s2", Fmi2Status.ok, "logAll")
        component = BuildingComponent(EXCITATIONS[v["excitation"]], *(v[n] for n in TUNABLE), t0=self.time,
                                      record=record)
        component.inputs[:] = v["ground.a"], v["wind.F"]
        self._adopt(component)

    def retune(self) -> None:
        """Tunable parameters changed: continue from the current state (BuildingComponent.continued)."""
        self._adopt(self.component.continued(*(self.values[n] for n in TUNABLE)))

    def _adopt(self, component: BuildingComponent) -> None:
        self.component = component
        # the variables live in the component's arrays (its compiled step and the shim's fast path use them)
        for i, name in enumerate(("ground.a", "wind.F")):
            self.bind(name, component.inputs, i)
        for i, name in enumerate(("y_roof", "v_roof", "a_roof")):
            self.bind(name, component.out, i)

    def preview(self):
        self.initialise()
