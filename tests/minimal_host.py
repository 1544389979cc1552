"""A host process for the three FMUs in which nothing but the FMUs' declared requirements can be imported.

``python minimal_host.py FMU_DIR PACKAGE ...``: the FMUs are unpacked and driven through their C API with ctypes
and the standard library alone (no fmpy, no numpy in this process before the FMUs load). Every import of a
package that is neither in the standard library nor one of PACKAGE (the FMUs' ``requirements.txt``; llvmlite
comes with numba) nor the FMUs' own code fails. The FMUs then run their first steps: the drive, the modal
building with a period change, the elevator with its rail's modes solved afresh and then changed. Prints what
was refused. Used by tests/test_fmu.py.
"""
import ctypes
import importlib.abc
import os
import sys
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

fmu_dir, requirements = Path(sys.argv[1]), sys.argv[2:]
NAMES = ("ElevatorDrive", "BuildingSway", "ElevatorRopeCarRail")
allowed = set(requirements) | {"llvmlite", "pythonfmu", "elevator_sway", "elevator_sway_fmu_boot", *NAMES}
allowed |= set(sys.stdlib_module_names)
assert not {"numpy", "scipy", "elevator_sway"} & set(sys.modules)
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

LOGGER = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p)
messages = []


@LOGGER
def _log(env, instance, status, category, message):  # (fmi2CallbackLogger; no printf arguments are used)
    messages.append((status, message.decode(errors="replace")))


class Callbacks(ctypes.Structure):
    _fields_ = [("logger", LOGGER), ("allocateMemory", ctypes.c_void_p), ("freeMemory", ctypes.c_void_p),
                ("stepFinished", ctypes.c_void_p), ("componentEnvironment", ctypes.c_void_p)]


libc = ctypes.CDLL(None)
callbacks = Callbacks(_log, ctypes.cast(libc.calloc, ctypes.c_void_p), ctypes.cast(libc.free, ctypes.c_void_p),
                      None, None)


def run(name, parameters, steps, change=None):
    folder = Path(tempfile.mkdtemp())
    with zipfile.ZipFile(fmu_dir / f"{name}.fmu") as z:
        z.extractall(folder)
    md = ET.parse(folder / "modelDescription.xml").getroot()
    kinds = {"Real": ctypes.c_double, "Integer": ctypes.c_int, "Boolean": ctypes.c_int}
    variables = {}
    for sv in md.iter("ScalarVariable"):
        kind = next(child.tag for child in sv if child.tag in kinds)
        variables[sv.get("name")] = (int(sv.get("valueReference")), kind)
    lib = ctypes.CDLL(str(folder / "binaries" / "linux64" / f"{name}.so"))
    lib.fmi2Instantiate.restype = ctypes.c_void_p
    lib.fmi2Instantiate.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p,
                                    ctypes.POINTER(Callbacks), ctypes.c_int, ctypes.c_int]
    lib.fmi2SetupExperiment.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_double, ctypes.c_double,
                                        ctypes.c_int, ctypes.c_double]
    lib.fmi2DoStep.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
    for f in ("fmi2EnterInitializationMode", "fmi2ExitInitializationMode", "fmi2Terminate", "fmi2FreeInstance"):
        getattr(lib, f).argtypes = [ctypes.c_void_p]
    c = lib.fmi2Instantiate(name.encode(), 1, md.get("guid").encode(), (folder / "resources").as_uri().encode(),
                            ctypes.byref(callbacks), 0, 1)
    assert c, f"{name}: fmi2Instantiate failed: {messages[-3:]}"

    def check(status, what):
        assert status == 0, f"{name}: {what} returned {status}: {messages[-3:]}"

    def put(values):
        for key, value in values.items():
            vr, kind = variables[key]
            setter = getattr(lib, "fmi2SetReal" if kind == "Real" else f"fmi2Set{kind}")
            check(setter(ctypes.c_void_p(c), (ctypes.c_uint * 1)(vr), ctypes.c_size_t(1), (kinds[kind] * 1)(value)),
                  f"setting {key}")

    check(lib.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), "fmi2SetupExperiment")
    check(lib.fmi2EnterInitializationMode(c), "fmi2EnterInitializationMode")
    put(parameters)
    check(lib.fmi2ExitInitializationMode(c), "fmi2ExitInitializationMode")
    for k in range(steps):
        if change and k == steps // 2:
            put(change)
        check(lib.fmi2DoStep(c, k * 0.01, 0.01, 1), f"fmi2DoStep at step {k}")
    check(lib.fmi2Terminate(c), "fmi2Terminate")
    lib.fmi2FreeInstance(c)


run("ElevatorDrive", {}, 20)
run("BuildingSway", {"excitation": 2, "ground.a": 1.0}, 20, {"T1": 3.0})
run("ElevatorRopeCarRail", {"building.v_roof": 0.05}, 20, {"E_rail": 4.2e11, "l_span": 2.0})
print("ran; refused:", ",".join(sorted(refused)) or "nothing", "; scipy loaded:", "scipy" in sys.modules)
sys.stdout.flush()
