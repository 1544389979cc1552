"""A host process for the three FMUs in which nothing but the FMUs' declared requirements can be imported.

``python minimal_host.py FMU_DIR PACKAGE ...``: the FMUs are unpacked and driven through their C API with ctypes
and the standard library alone (no fmpy, no numpy in this process before the FMUs load). Every import of a
package that is neither in the standard library nor one of PACKAGE (the FMUs' ``requirements.txt``; llvmlite
comes with numba) nor the FMUs' own code fails. The FMUs then run their first steps: the drive, the modal
building with a period change, the elevator with its rail's modes solved afresh and then changed. Prints what
was refused. Used by tests/test_fmu.py.

``python minimal_host.py --ssp SSP STOP CSV``: the fourth co-simulation master of tests/test_masters.py, the
FMUs through their C API alone. It unpacks the SSP, instantiates its three FMUs, applies each component's
ParameterBinding (one per component in this project's SSPs: the experiment is selected by the SSP file),
initialises the sources first and the elevator with their outputs, and takes Jacobi steps of 10 ms to STOP [s]
(every FMU from t with the others' outputs at t, as the fmpy master). Writes the fmpy master's columns with all
digits (repr) to CSV; prints the set it applied.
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
MASTER = sys.argv[1] == "--ssp"  # the co-simulation master (no import refused, the rail's modes cached)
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


if not MASTER:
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
    lib, c, variables = open_fmu(fmu_dir / f"{name}.fmu", name)
    kinds = {"Real": ctypes.c_double, "Integer": ctypes.c_int, "Boolean": ctypes.c_int}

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




def open_fmu(path: Path, instance: str):
    """(library, component, {name: (vr, kind)}) of a freshly instantiated FMU ``path`` (checks each status)."""
    folder = Path(tempfile.mkdtemp())
    with zipfile.ZipFile(path) as z:
        z.extractall(folder)
    md = ET.parse(folder / "modelDescription.xml").getroot()
    kinds = {"Real": ctypes.c_double, "Integer": ctypes.c_int, "Boolean": ctypes.c_int, "String": ctypes.c_char_p}
    variables = {sv.get("name"): (int(sv.get("valueReference")), next(ch.tag for ch in sv if ch.tag in kinds))
                 for sv in md.iter("ScalarVariable")}
    name = md.find("CoSimulation").get("modelIdentifier")
    lib = ctypes.CDLL(str(folder / "binaries" / "linux64" / f"{name}.so"))
    lib.fmi2Instantiate.restype = ctypes.c_void_p
    lib.fmi2Instantiate.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p,
                                    ctypes.POINTER(Callbacks), ctypes.c_int, ctypes.c_int]
    lib.fmi2SetupExperiment.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_double, ctypes.c_double,
                                        ctypes.c_int, ctypes.c_double]
    lib.fmi2DoStep.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
    for f in ("fmi2SetReal", "fmi2GetReal", "fmi2SetInteger", "fmi2SetBoolean", "fmi2SetString"):
        getattr(lib, f).argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p]
    for f in ("fmi2EnterInitializationMode", "fmi2ExitInitializationMode", "fmi2Terminate", "fmi2FreeInstance"):
        getattr(lib, f).argtypes = [ctypes.c_void_p]
    c = lib.fmi2Instantiate(instance.encode(), 1, md.get("guid").encode(), (folder / "resources").as_uri().encode(),
                            ctypes.byref(callbacks), 0, 1)
    assert c, f"{instance}: fmi2Instantiate failed: {messages[-3:]}"
    return lib, c, variables


def cosimulate_ssp(ssp: Path, stop: float, out: Path, h: float = 0.01) -> None:
    ssd_ns = "{http://ssp-standard.org/SSP1/SystemStructureDescription}"
    ssv_ns = "{http://ssp-standard.org/SSP1/SystemStructureParameterValues}"
    folder = Path(tempfile.mkdtemp())
    with zipfile.ZipFile(ssp) as z:
        z.extractall(folder)
    root = ET.parse(folder / "SystemStructure.ssd").getroot()
    fmus, applied = {}, set()
    for comp in root.iter(f"{ssd_ns}Component"):
        name = comp.get("name")
        lib, c, variables = fmus[name] = open_fmu(folder / comp.get("source"), name)

        def check(status, what, name=name):
            assert status <= 1, f"{name}: {what} returned {status}: {messages[-3:]}"

        check(lib.fmi2SetupExperiment(c, 0, 0.0, 0.0, 1, stop), "fmi2SetupExperiment")
        check(lib.fmi2EnterInitializationMode(c), "fmi2EnterInitializationMode")
        for binding in comp.iter(f"{ssd_ns}ParameterBinding"):  # every binding, in order
            pset = ET.parse(folder / binding.get("source")).getroot()
            applied.add(pset.get("name"))
            for p in pset.iter(f"{ssv_ns}Parameter"):
                vr, kind = variables[p.get("name")]
                text = p[0].get("value")
                value = (ctypes.c_double(float(text)) if kind == "Real" else
                         ctypes.c_char_p(text.encode()) if kind == "String" else
                         ctypes.c_int(text in ("true", "1")) if kind == "Boolean" else ctypes.c_int(int(text)))
                check(getattr(lib, f"fmi2Set{kind}")(c, ctypes.byref(ctypes.c_uint(vr)), 1, ctypes.byref(value)),
                      f"setting {p.get('name')}")
    connections = [(e.get("startElement"), e.get("startConnector"), e.get("endElement"), e.get("endConnector"))
                   for e in root.iter(f"{ssd_ns}Connection")]

    def reals(name, names):
        lib, c, variables = fmus[name]
        vrs = (ctypes.c_uint * len(names))(*[variables[n][0] for n in names])
        buf = (ctypes.c_double * len(names))()
        return lambda: (lib.fmi2GetReal(c, vrs, len(names), buf), list(buf))[1]

    def writer(name, names):
        lib, c, variables = fmus[name]
        vrs = (ctypes.c_uint * len(names))(*[variables[n][0] for n in names])
        buf = (ctypes.c_double * len(names))()

        def write(values):
            buf[:] = values
            assert lib.fmi2SetReal(c, vrs, len(names), buf) <= 1, f"{name}: setting inputs: {messages[-3:]}"
        return write

    # the sources (no input connected) leave initialisation first, then every other component with its inputs
    # set from the outputs it is connected to; each step sets every connected input from the outputs at t
    sinks = {b for _, _, b, _ in connections}
    order = [n for n in fmus if n not in sinks] + [n for n in fmus if n in sinks and n != "elevator"] + ["elevator"]
    feeds = {b: ([reals(a, [o]) for a, o, bb, _ in connections if bb == b],
                 writer(b, [i for _, _, bb, i in connections if bb == b])) for b in sinks}

    def transfer(b):
        reads, write = feeds[b]
        values = [r()[0] for r in reads]
        write(values)
        return values

    for name in order:
        if name in feeds:
            transfer(name)
        lib, c, _ = fmus[name]
        assert lib.fmi2ExitInitializationMode(c) <= 1, f"{name}: initialisation: {messages[-3:]}"
    inputs = [i for _, _, b, i in connections if b == "elevator"]
    u = [r()[0] for r in feeds["elevator"][0]]
    lib, c, variables = fmus["elevator"]
    outputs = [n for n, (vr, kind) in variables.items() if kind == "Real" and n.split(".")[0] in
               ("rope", "car", "shoe", "plate", "solver") and n != "solver.dt"]
    read_out = reals("elevator", outputs)
    read_act = reals("elevator", ["actuator.F", "actuator.M"])
    n_steps = int(round(stop / h))
    with open(out, "w") as fh:
        fh.write(",".join(["time", *outputs, *inputs, "actuator.F", "actuator.M"]) + "\n")
        for k in range(n_steps + 1):
            fh.write(",".join(repr(x) for x in [k * h, *read_out(), *u, *read_act()]) + "\n")
            if k == n_steps:
                break
            t = k * h
            for b in sinks:  # (Jacobi: every input from the outputs at t, before any step)
                transfer(b)
            for name in order:
                lib, c, _ = fmus[name]
                assert lib.fmi2DoStep(c, t, h, 1) <= 1, f"{name}: doStep at t = {t}: {messages[-3:]}"
            u = [r()[0] for r in feeds["elevator"][0]]
    for lib, c, _ in fmus.values():
        lib.fmi2Terminate(c)
        lib.fmi2FreeInstance(c)
    print("applied:", ",".join(sorted(applied)), "; rows:", n_steps + 1)


if MASTER:
    cosimulate_ssp(Path(sys.argv[2]), float(sys.argv[3]), Path(sys.argv[4]))
    sys.stdout.flush()
    sys.exit(0)

run("ElevatorDrive", {}, 20)
run("BuildingSway", {"excitation": 2, "ground.a": 1.0}, 20, {"T1": 3.0})
run("ElevatorRopeCarRail", {"building.v_roof": 0.05}, 20, {"E_rail": 4.2e11, "l_span": 2.0})
print("ran; refused:", ",".join(sorted(refused)) or "nothing", "; scipy loaded:", "scipy" in sys.modules)
sys.stdout.flush()
