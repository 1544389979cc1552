"""A host process for the three FMUs in which nothing but the FMUs' declared requirements can be imported anew.

``python minimal_host.py FMU_DIR PACKAGE ...``: the host's own tools (fmpy) load first; then every import of a
package that is not in the standard library, not already loaded and not one of PACKAGE (the FMUs'
``requirements.txt``; llvmlite comes with numba) fails. The FMUs then run their first steps: the modal building
with a period change, the elevator with its rail's modes solved afresh and then changed. Prints what was refused.
Used by tests/test_fmu.py.
"""
import importlib.abc
import os
import sys
import tempfile

import fmpy  # noqa: F401  (the host's own tools may import what they like)
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

fmu_dir, requirements = sys.argv[1], sys.argv[2:]
NAMES = ("ElevatorDrive", "BuildingSway", "ElevatorRopeCarRail")
# the host's tools do their own work before the FMUs load (fmpy imports lxml lazily)
unpacked = {n: (read_model_description(os.path.join(fmu_dir, f"{n}.fmu")), extract(os.path.join(fmu_dir, f"{n}.fmu")))
            for n in NAMES}
allowed = set(requirements) | {"llvmlite", "pythonfmu", "elevator_sway", "elevator_sway_fmu_boot",
                               "ElevatorRopeCarRail", "BuildingSway", "ElevatorDrive"}
allowed |= {m.partition(".")[0] for m in sys.modules} | set(sys.stdlib_module_names)
assert "elevator_sway" not in sys.modules and "scipy" not in sys.modules
refused = set()


class Refuse(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        top = name.partition(".")[0]
        if top not in allowed and not top.startswith("_"):
            refused.add(top)
            raise ImportError(f"{top} is not in the FMU's requirements")
        return None


sys.meta_path.insert(0, Refuse())
os.environ["ELEVATOR_SWAY_CACHE"] = tempfile.mkdtemp()  # the rail's modes are solved afresh


def run(name, parameters, steps, change=None):
    md, folder = unpacked[name]
    vr = {v.name: (v.valueReference, v.type) for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=folder, modelIdentifier=name, instanceName="x")
    fmu.instantiate(loggingOn=True)

    def put(values):
        for k, v in values.items():
            ref, kind = vr[k]
            {"Real": fmu.setReal, "Integer": fmu.setInteger}[kind]([ref], [v])

    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    put(parameters)
    fmu.exitInitializationMode()
    for k in range(steps):
        if change and k == steps // 2:
            put(change)
        fmu.doStep(currentCommunicationPoint=k * 0.01, communicationStepSize=0.01)  # raises on an error
    fmu.terminate()
    fmu.freeInstance()


run("ElevatorDrive", {}, 20)
run("BuildingSway", {"excitation": 2, "ground.a": 1.0}, 20, {"T1": 3.0})
run("ElevatorRopeCarRail", {"building.v_roof": 0.05}, 20, {"E_rail": 4.2e11, "l_span": 2.0})
print("ran; refused:", ",".join(sorted(refused)) or "nothing", "; scipy loaded:", "scipy" in sys.modules)
