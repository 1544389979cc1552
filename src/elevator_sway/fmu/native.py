"""Native FMUs: the FMUs' compiled kernels, built ahead of time into plain binaries that need no Python.

``python build_fmu.py --native [--set NAME=VALUE ...]`` writes ``build/fmu-native/<Name>.fmu`` for linux64, and
for win64 too when the mingw-w64 cross compiler is installed (the same steps with the x86_64-pc-windows-gnu
triple and ``x86_64-w64-mingw32-gcc``; the DLL's imports checked against KERNEL32 and msvcrt; tested under Wine):

1. The kernels of :mod:`elevator_sway.fmu.kernels` (the same functions the pythonfmu FMUs' fast path runs)
   are compiled by numba in a fresh process, with an empty numba cache (cached kernels cannot be inspected)
   and the CPU target pinned (``NUMBA_CPU_NAME``, :data:`NATIVE_CPU`); their LLVM IR is taken from numba.
2. llvmlite parses the IR, adds a C entry point per kernel that calls numba's inner function, makes
   everything else internal, removes what is unused (the cfunc wrappers, the only code that calls Python),
   and emits a position-independent object for the pinned target.
3. gcc links that object with the hand-written FMI 2.0 wrapper ``native.c`` into ``<Name>.so``. ``nm -u``
   of the result lists libc and libm symbols only (:func:`undefined_symbols`, tested).
4. The model assembly, which is Python (the rail's eigen-solve, the stability bounds, the parked
   equilibria), runs at build time: its arrays are frozen in ``resources/native.bin`` (a header with the
   payload's size and FNV-1a hash, then named arrays), which the wrapper reads at instantiation.

What is frozen, and which parameters stay settable, is written into each modelDescription (its description
and a VendorAnnotations entry); see docs/native-fmu.md.
"""
from __future__ import annotations

import dataclasses
import json
import math
import os
import shutil
import struct
import subprocess
import sys
import tempfile
import uuid
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np

__all__ = ["NATIVE_CPU", "NATIVE_FMUS", "RECORD_FILE_VARIABLES", "build_native", "frozen_parameters", "undefined_symbols",
           "ALLOWED_UNDEFINED", "read_resources", "RESOURCE_FILE", "MAX_SPAN_CELLS", "PLATFORMS",
           "available_platforms", "dll_imports", "dll_exports", "ALLOWED_WIN64_IMPORTS", "WIN64_TESTED",
           "BUILDING_TUNE", "DRIVE_RUN", "DRIVE_REPORT"]

NATIVE_CPU = "x86-64-v3"
"""The CPU target of the native binaries (and of numba's IR for them): x86-64 with AVX2 and FMA."""
NATIVE_FMUS = ("ElevatorRopeCarRail", "BuildingSway", "ElevatorDrive")
RESOURCE_FILE = "native.bin"
MAGIC = b"ESNATIV1"
MAX_SPAN_CELLS = 8
"""Frozen stability bounds cover every range of rope lengths up to this many cells of the L_GRID grid (4 m): any
communication step that travels at most 3.5 m (17.5 m/s at 0.2 s steps)."""
ALLOWED_UNDEFINED = frozenset({
    # libc
    "memcpy", "memset", "memmove", "malloc", "calloc", "free", "realloc", "strlen", "strcmp", "strncpy",
    "snprintf", "vsnprintf", "fopen", "fclose", "fread", "fseek", "ftell", "__stack_chk_fail", "__cxa_finalize",
    "__memcpy_chk", "__memset_chk", "__snprintf_chk", "__vsnprintf_chk", "__strncpy_chk", "stat",
    "fgetc", "strdup", "strncmp", "strchr", "strtod", "abort",
    "_ITM_registerTMCloneTable", "_ITM_deregisterTMCloneTable", "__gmon_start__",
    # libm; not sin, cos, sincos, exp, expm1: the physics takes elevator_sway.elementary's, the same bits on every
    # platform (libm's differ in the last bit between glibc and mingw-w64)
    "log", "log10", "sqrt", "floor", "ceil", "pow", "fmod", "fmax", "fmin",
})
"""Symbols a native binary may leave undefined (libc and libm); weak glibc bookkeeping symbols included."""

_ROOT = Path(__file__).resolve().parent
_SHARED, _MUTABLE, _EXTRA = 0, 1, 2
_F64, _I64 = 0, 1


# ---- 1. the kernels' IR ----------------------------------------------------------------------------------
_ENTRIES = {  # FMU: (C entry point, what to compile) -- written out in _write_ir
    "ElevatorRopeCarRail": ("es_step", "es_start", "es_rule"),
    "BuildingSway": ("es_step", "es_start", "es_setup", "es_retune"),
    "ElevatorDrive": ("es_step", "es_start"),
}


def _write_ir(folder: str) -> None:
    """(In the fresh build process) compile the native entry points and write their IR, one file each:
    ``<FMU>.<entry>.ll`` and ``<FMU>.<entry>.inner`` (the name of numba's inner function)."""
    from numba import carray, cfunc

    from ..profile import PROFILE_OK, run_time_range, stage_times_code
    from . import kernels as k
    from .fastpath import DONE, STEP_SIGNATURE

    # compiled with calls, not decorators: _jitcache takes a file with decorated kernels for a kernel source, and
    # these are compiled only here, in the build's own process
    def elevator_start(tab, t0, first_dt):
        return k.elevator_start(carray(tab, (3 * k.E_ENTRIES,)), t0, first_dt)

    def elevator_rule(tab, which, _):
        return k.elevator_input_rule(carray(tab, (3 * k.E_ENTRIES,)), int(which))

    # the building's table has one entry more than the kernels': the variables of BUILDING_TUNE, which the FMU's
    # parameters are bound to
    def building_start(tab, t0, _):  # a BuildingComponent at t0 for the parameters
        t = carray(tab, (3 * (k.B_ENTRIES + 1),))
        cfg, state, prop, p = (k.f64_1d(t, k.B_CFG), k.f64_1d(t, k.B_STATE), k.f64_1d(t, k.B_PROP),
                               k.f64_1d(t, k.B_ENTRIES))
        k.building_configure(cfg, p[0] == 2.0, p[1], p[2], p[3], p[4], p[5], p[6])
        k.building_start_state(state, prop, t0)
        k.building_outputs(cfg, state, k.f64_1d(t, k.B_OUT))
        return DONE

    def building_setup(tab, h, _):  # BuildingComponent.step's NEED_SETUP
        t = carray(tab, (3 * (k.B_ENTRIES + 1),))
        k.building_set_propagator(k.f64_1d(t, k.B_CFG), k.f64_1d(t, k.B_PROP), h)
        return DONE

    def building_retune(tab, _a, _b):  # BuildingComponent.continued
        t = carray(tab, (3 * (k.B_ENTRIES + 1),))
        p = k.f64_1d(t, k.B_ENTRIES)
        k.building_continue(k.f64_1d(t, k.B_CFG), k.f64_1d(t, k.B_STATE), k.f64_1d(t, k.B_PROP),
                            k.f64_1d(t, k.B_OUT), p[1], p[2], p[3], p[4], p[5], p[6])
        return DONE

    # the drive's table has one entry more too: its parameters (DRIVE_RUN), then what a refusal reports
    def drive_start(tab, t0, _):  # DriveComponent's setup (kernels.drive_configure) at t0
        t = carray(tab, (3 * (k.D_ENTRIES + 1),))
        p = k.f64_1d(t, k.D_ENTRIES)
        n = len(DRIVE_RUN)
        code = k.drive_configure(t, p[0] != 0.0, p[1], p[2], p[3], p[4], p[5], -p[6], p[7], t0)  # direction 1: up
        _, p[n], p[n + 1], p[n + 2] = stage_times_code(p[2], p[3], p[4], p[5])
        p[n + 3], p[n + 4] = run_time_range(p[2], p[4], p[5])
        return DONE if code == PROFILE_OK else code

    elevator_start, elevator_rule, building_start, building_setup, building_retune, drive_start = (
        cfunc(STEP_SIGNATURE)(f) for f in (elevator_start, elevator_rule, building_start, building_setup,
                                           building_retune, drive_start))
    functions = {("ElevatorRopeCarRail", "es_step"): k._elevator_fast, ("ElevatorRopeCarRail", "es_start"): elevator_start,
                 ("ElevatorRopeCarRail", "es_rule"): elevator_rule, ("BuildingSway", "es_step"): k._building_fast,
                 ("BuildingSway", "es_start"): building_start, ("BuildingSway", "es_setup"): building_setup,
                 ("BuildingSway", "es_retune"): building_retune, ("ElevatorDrive", "es_step"): k._drive_fast,
                 ("ElevatorDrive", "es_start"): drive_start}
    for (fmu, entry), fn in functions.items():
        lib = fn._library
        (Path(folder) / f"{fmu}.{entry}.ll").write_text(lib.get_llvm_str())
        (Path(folder) / f"{fmu}.{entry}.inner").write_text(fn.native_name[len("cfunc."):])


def kernel_ir(folder: Path, cpu: str = NATIVE_CPU) -> None:
    """Compile the kernels in a fresh process with an empty numba cache and the CPU pinned; IR into ``folder``."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(folder / "numba-cache"), NUMBA_CPU_NAME=cpu, NUMBA_CPU_FEATURES="",
               PYTHONPATH=os.pathsep.join([str(_ROOT.parent.parent)] + os.environ.get("PYTHONPATH", "").split(os.pathsep)))
    code = f"from elevator_sway.fmu.native import _write_ir; _write_ir({str(folder)!r})"
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"compiling the kernels for the native build failed:\n{r.stderr[-3000:]}")


# ---- 2. a Python-free object -------------------------------------------------------------------------------
def compile_object(folder: Path, fmu: str, cpu: str = NATIVE_CPU, triple: str = "x86_64-unknown-linux-gnu") -> bytes:
    """The object file of one FMU's entry points: numba's IR, an entry ``int <entry>_<FMU>(int64_t *table,
    double, double)`` per kernel (returns the kernel's result, or -1 when it raised, e.g. a division by zero),
    everything else internal, unused code removed."""
    import llvmlite.binding as llvm

    llvm.initialize_native_target()
    llvm.initialize_native_asmprinter()
    module = None
    entries = []
    for entry in _ENTRIES[fmu]:
        ir = (folder / f"{fmu}.{entry}.ll").read_text()
        inner = (folder / f"{fmu}.{entry}.inner").read_text()
        name = f"{entry}_{fmu}"
        entries.append(name)
        ir += (f'\ndefine hidden i32 @{name}(ptr %tab, double %a, double %b) {{\n'
               '  %ret = alloca i32\n  %exc = alloca ptr\n  store i32 0, ptr %ret\n'
               f'  %st = call i32 @"{inner}"(ptr %ret, ptr %exc, ptr %tab, double %a, double %b)\n'
               '  %bad = icmp ne i32 %st, 0\n  %r = load i32, ptr %ret\n  %o = select i1 %bad, i32 -1, i32 %r\n'
               '  ret i32 %o\n}\n')
        m = llvm.parse_assembly(ir)
        for f in m.functions:  # internal before linking: each kernel keeps its own copies of what it inlines
            if not f.is_declaration and f.name != name:
                f.linkage = llvm.Linkage.internal
        for g in m.global_variables:
            if not g.is_declaration:
                g.linkage = llvm.Linkage.internal
        if module is None:
            module = m
        else:
            module.link_in(m)
    module.triple = triple
    module.verify()
    tm = llvm.Target.from_triple(triple).create_target_machine(cpu=cpu, features="", opt=3, reloc="pic",
                                                                  codemodel="default")
    module.data_layout = str(tm.target_data)
    # only dead-code elimination: numba optimised the IR already (for the same target), so the code is the JIT's
    pb = llvm.create_pass_builder(tm, llvm.create_pipeline_tuning_options(speed_level=0))
    mpm = llvm.create_new_module_pass_manager()
    mpm.add_global_dead_code_eliminate_pass()
    mpm.add_strip_dead_prototype_pass()
    mpm.run(module, pb)
    return tm.emit_object(module)


def undefined_symbols(path: str | os.PathLike) -> list[str]:
    """The undefined symbols of a binary (``nm -u``), version suffixes (``@GLIBC_2.2.5``) removed."""
    out = subprocess.run(["nm", "-u", str(path)], capture_output=True, text=True, check=True).stdout
    return sorted({line.split()[-1].split("@")[0] for line in out.splitlines() if line.strip()})


# ---- 3. frozen setup --------------------------------------------------------------------------------------
def frozen_parameters(settings: dict[str, str] | None = None):
    """Parameters from the defaults and ``settings`` {name: text}; raises ParameterError (the library's
    message) or ValueError naming an unknown name."""
    from ..parameters import Parameters

    values = {}
    fields = {f.name: f for f in dataclasses.fields(Parameters)}
    for name, text in (settings or {}).items():
        if name not in fields:
            raise ValueError(f"--set {name}: no such parameter (the Parameters fields: {', '.join(fields)})")
        kind = fields[name].type
        try:
            if kind in (bool, "bool"):
                if text.lower() not in ("true", "false", "1", "0"):
                    raise ValueError
                values[name] = text.lower() in ("true", "1")
            elif kind in (int, "int"):
                values[name] = int(text)
            else:
                values[name] = float(text)
        except ValueError:
            raise ValueError(f"--set {name}={text}: not a value of type {getattr(kind, '__name__', kind)}") from None
    return Parameters(**values)


def _grid(l_lo: float, l_hi: float) -> list[float]:
    """The rope lengths a stability key can take: l_lo, the L_GRID points inside, l_hi (as kernels.dt_key)."""
    from .kernels import L_GRID

    pts = {l_lo, l_hi}
    k = math.floor(l_lo / L_GRID)
    while k * L_GRID < l_hi:
        x = k * L_GRID
        if l_lo < x < l_hi:
            pts.add(x)
        k += 1
    return sorted(pts)


def _elevator_arrays(params, drive_ends: list[float]):
    """The elevator's frozen arrays: its table's entries (a component at the bottom landing), the parked
    equilibria at every landing and at ``drive_ends``, and the Zhai steps of every stability key
    (:func:`_grid` ranges up to MAX_SPAN_CELLS cells, and the parked lengths)."""
    from ..profile import A_MAX_LIMIT
    from . import kernels
    from .components import ElevatorComponent
    from .kernels import dt_key

    l_lo, l_hi = params.rope_length_min, params.rope_length_max
    starts = sorted({params.rope_length_at_landing(i) for i in range(1, params.n_landings + 1)} | set(drive_ends))
    starts = [s for s in starts if l_lo - 1e-9 <= s <= l_hi + 1e-9]
    u = np.zeros(7)
    u[2] = params.rope_length_at_landing(1)
    component = ElevatorComponent(params, u)
    names = [f"model.{i}" for i in range(kernels.MODEL_ENTRIES)] + list(kernels.ELEVATOR_ARRAYS)
    arrays = []
    for i, (name, a) in enumerate(zip(names, component._arrays._arrays)):
        arrays.append((name, _SHARED if i < kernels.MODEL_ENTRIES else _MUTABLE, a))
    start_x, start_dt = [], []
    for l0 in starts:
        u[2] = l0
        c = ElevatorComponent(params, u)
        start_x.append(c.solver.X.copy())
        start_dt.append(c.solver.carry[kernels.K_DT])
    keys = {}
    grid = _grid(l_lo, l_hi)
    a_key = -A_MAX_LIMIT
    for i, lo in enumerate(grid):
        for hi in grid[i + 1:i + 1 + MAX_SPAN_CELLS]:
            keys[(lo, hi, a_key)] = None
    for l0 in starts:
        keys[dt_key(l0, l0, 0.0, l_lo, l_hi, True)] = None
    table = np.array([[lo, hi, a, component._add_dt(lo, hi, a)] for lo, hi, a in sorted(keys)])
    arrays += [("start.l", _EXTRA, np.array(starts)), ("start.X", _EXTRA, np.array(start_x)),
               ("start.dt", _EXTRA, np.array(start_dt)), ("dt.keys", _EXTRA, table)]
    return arrays, {"landings": len(starts), "stability keys": len(table)}


def _drive_arrays(params, slave):
    """The drive's arrays: its table (as the native start sets it up), and one more entry, ``run``: the run's
    parameters (DRIVE_RUN, the FMU's start values, bound to its variables) and what a refused start reports
    (DRIVE_REPORT). Also the default run's ends (up-5's run from the bottom landing of ``params``), at which the
    native elevator can start."""
    from ..experiments import ExperimentSettings
    from . import kernels
    from .components import DriveComponent

    run = ExperimentSettings()
    l_start = params.rope_length_at_landing(1)
    parked = DriveComponent(l_start, run.l_total, run.t_total, run.v_max, run.a_max, run.direction, run.t_rest,
                            parked=True)
    moving = DriveComponent(l_start, run.l_total, run.t_total, run.v_max, run.a_max, run.direction, run.t_rest)
    arrays = [(name, _MUTABLE, a) for name, a in zip(kernels.DRIVE_ARRAYS, parked._arrays._arrays)]
    values = np.array([float(slave.values[n]) for n in DRIVE_RUN] + [0.0] * len(DRIVE_REPORT))
    arrays.append(("run", _MUTABLE, values))
    return arrays, [moving.profile.l_start, moving.profile.l_end]


DRIVE_RUN = ("parked", "l_start", "l_total", "t_total", "v_max", "a_max", "direction", "t_start")
"""The native ElevatorDrive's parameters, bound to one more entry of its table (read by its start)."""
DRIVE_REPORT = ("t_j", "t_a", "t_v", "t_total_min", "t_total_max")
"""After DRIVE_RUN in that entry: the stage times [s] the start solved and the run times [s] that fit
(:func:`elevator_sway.profile.run_time_range`), for the wrapper's message when it refuses the run."""


BUILDING_TUNE = ("excitation", "T1", "A_roof", "t_start", "zeta", "participation", "modal_mass")
"""The native BuildingSway's parameters, bound to one more entry of its table (read by its start and retune)."""


def _building_arrays(slave):
    from . import kernels
    from .components import BuildingComponent

    b = BuildingComponent()
    tune = np.array([float(slave.values[n]) for n in BUILDING_TUNE])
    return [(name, _MUTABLE, a) for name, a in zip(kernels.BUILDING_ARRAYS, b._arrays._arrays)] + \
        [("tune", _MUTABLE, tune)]


def fnv1a64(data: bytes) -> int:
    """FNV-1a 64-bit hash of ``data`` (the resources' check; native.c computes the same)."""
    return int(_fnv_kernel()(np.frombuffer(data, dtype=np.uint8)))


_FNV = []


def _fnv_kernel():
    if not _FNV:
        from numba import njit, uint64

        def fnv(a):
            h = uint64(0xcbf29ce484222325)
            p = uint64(0x100000001b3)
            for i in range(a.size):
                h = (h ^ uint64(a[i])) * p
            return h

        _FNV.append(njit(cache=False)(fnv))  # (a call, not a decorator: see _write_ir)
    return _FNV[0]


def write_resources(arrays) -> bytes:
    """The resources file: magic, payload size, FNV-1a hash, then the payload (count, then per array: name
    [32 bytes], kind, dtype, n0, n1, the values)."""
    parts = [struct.pack("<II", len(arrays), 0)]
    for name, kind, a in arrays:
        a = np.ascontiguousarray(a)
        dtype = _I64 if a.dtype == np.int64 else _F64
        a = a.astype(np.int64 if dtype == _I64 else np.float64)
        n0 = a.shape[0] if a.ndim >= 1 else 1
        n1 = a.shape[1] if a.ndim == 2 else 1
        if a.ndim == 2 and a.size == 0:
            n0, n1 = a.shape
        parts.append(struct.pack("<32siiqq", name.encode()[:31], kind, dtype, n0, n1))
        parts.append(a.tobytes())
    payload = b"".join(parts)
    return MAGIC + struct.pack("<QQ", len(payload), fnv1a64(payload)) + payload


def read_resources(data: bytes) -> dict[str, np.ndarray]:
    """The arrays of a resources file (checked as native.c checks it: magic, size, hash)."""
    if data[:8] != MAGIC:
        raise ValueError("not a native resources file")
    size, h = struct.unpack("<QQ", data[8:24])
    payload = data[24:]
    if len(payload) != size or fnv1a64(payload) != h:
        raise ValueError("resources file corrupt (size or hash)")
    n, _ = struct.unpack("<II", payload[:8])
    at, out = 8, {}
    for _ in range(n):
        name, _kind, dtype, n0, n1 = struct.unpack("<32siiqq", payload[at:at + 56])
        at += 56
        count = n0 * n1
        a = np.frombuffer(payload[at:at + 8 * count], dtype=np.int64 if dtype == _I64 else np.float64)
        out[name.rstrip(b"\0").decode()] = a.reshape(n0, n1) if n1 != 1 else a
        at += 8 * count
    return out


# ---- 4. modelDescription and the C wrapper's variable table --------------------------------------------------
def _slave(name: str, start_values: dict | None = None):
    """The pythonfmu slave class of fmu_src/<name>.py and an instance (its variables are the native FMU's)."""
    import importlib.util

    fmu_src = _ROOT.parent.parent.parent / "fmu_src"
    if str(fmu_src) not in sys.path:
        sys.path.insert(0, str(fmu_src))
    path = fmu_src / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    slave = getattr(module, name)(instance_name="native-build")
    for k, v in (start_values or {}).items():
        slave.values[k] = type(slave.values[k])(v)
    return getattr(module, name), slave


#: The pythonfmu BuildingSway's ground-record file and the three parameters that only qualify it. The C wrapper
#: has no String variables, so the native BuildingSway has none of the four (a parameter that does nothing would
#: mislead a host): a record reaches it through its input ``ground.a``. The other variables keep their value
#: references.
RECORD_FILE_VARIABLES = ("ground.file", "ground.units", "ground.scale", "ground.baseline")


def _variables(name: str, slave, frozen: dict, settable: set, bound: dict) -> list[dict]:
    """The variables of one native FMU in value-reference order: the pythonfmu FMU's names, units, ranges."""
    out = []
    for vname, spec in slave.specs.items():
        if vname in RECORD_FILE_VARIABLES:
            continue
        if spec.kind is str:
            raise RuntimeError(f"{name}.{vname}: a String variable, and the native wrapper has none")
        vr = slave.value_references[vname]
        kind = {float: "R", int: "I", bool: "B"}[spec.kind]
        start = slave.values[vname]
        var = {"name": vname, "vr": vr, "type": kind, "causality": spec.causality, "unit": spec.unit,
               "description": spec.description, "min": spec.min, "max": spec.max, "lo_open": spec.min_open,
               "hi_open": spec.max_open, "start": float(start), "frozen": vname in frozen,
               "settable": vname in settable or spec.causality == "input", "entry": -1, "index": 0,
               "tunable": bool(spec.tunable) and vname in settable}
        if vname in bound:
            var["entry"], var["index"] = bound[vname]
        out.append(var)
    return out


def _c_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _c_double(x) -> str:
    if x is None:
        return "0.0"
    x = float(x)
    if math.isinf(x):
        return "INFINITY" if x > 0 else "-INFINITY"
    return repr(x) if "e" in repr(x) or "." in repr(x) else repr(x) + ".0"


def _header(name: str, guid: str, variables: list[dict], constants: dict) -> str:
    rows = []
    for v in variables:
        flags = (1 if v["settable"] else 0) | (2 if v["frozen"] else 0) | (4 if v["min"] is not None else 0) \
            | (8 if v["lo_open"] else 0) | (16 if v["max"] is not None else 0) | (32 if v["hi_open"] else 0) \
            | (64 if v["tunable"] else 0)
        rows.append(f"  {{{v['vr']}, '{v['type']}', '{v['causality'][0]}', {flags}, {v['entry']}, {v['index']}, "
                    f"{_c_double(v['start'])}, {_c_double(v['min'])}, {_c_double(v['max'])}, "
                    f"{_c_string(v['name'])}, {_c_string(v['unit'])}}},")
    consts = "\n".join(f"#define {k} {v}" for k, v in constants.items())
    return (f"/* generated by elevator_sway.fmu.native for {name} */\n"
            f"#define MODEL_IDENTIFIER {name}\n#define MODEL_GUID {_c_string(guid)}\n"
            f"#define MODEL_{name.upper()} 1\n{consts}\n#define N_VARIABLES {len(variables)}\n"
            "static const es_variable VARIABLES[N_VARIABLES] = {\n" + "\n".join(rows) + "\n};\n")


def _model_description(name: str, cls, slave, variables: list[dict], guid: str, frozen: dict, note: str,
                       cpu: str, platforms=("linux64",)) -> bytes:
    from .model_description import complete_model_description

    root = ET.Element("fmiModelDescription", fmiVersion="2.0", modelName=name, guid=guid,
                      description=f"{cls.description}. {note}", author="elevator-sway",
                      generationTool="elevator-sway native build (numba + llvmlite + gcc"
                      + (", mingw-w64" if "win64" in platforms else "") + ")",
                      variableNamingConvention="structured")
    ET.SubElement(root, "CoSimulation", modelIdentifier=name, needsExecutionTool="false",
                  canHandleVariableCommunicationStepSize="true", canInterpolateInputs="false",
                  canBeInstantiatedOnlyOncePerProcess="false", canGetAndSetFMUstate="true",
                  canSerializeFMUstate="true", canNotUseMemoryManagementFunctions="true")
    cats = ET.SubElement(root, "LogCategories")
    for cat, text in (("logStatusError", "Log messages with fmi2Error status."),
                      ("logStatusWarning", "Log messages with fmi2Warning status."), ("logAll", "Log all messages.")):
        ET.SubElement(cats, "Category", name=cat, description=text)
    de = cls.default_experiment
    ET.SubElement(root, "DefaultExperiment", startTime=repr(float(de.start_time)), stopTime=repr(float(de.stop_time)),
                  stepSize=repr(float(de.step_size)))
    va = ET.SubElement(root, "VendorAnnotations")
    tool = ET.SubElement(va, "Tool", name="elevator-sway-native")
    build = ET.SubElement(tool, "NativeBuild", cpu=cpu, platform=" ".join(platforms))
    for p in platforms:
        ET.SubElement(build, "Platform", name=p, tested=WIN64_TESTED if p == "win64" else "on Linux")
    for k, v in frozen.items():
        ET.SubElement(build, "Frozen", name=k, value=repr(v))
    mv = ET.SubElement(root, "ModelVariables")
    for v in variables:
        causality = v["causality"]
        attrs = {"name": v["name"], "valueReference": str(v["vr"]), "causality": causality}
        if causality == "parameter":
            attrs.update(variability="tunable" if v["tunable"] else "fixed", initial="exact")
        elif causality == "input":
            attrs.update(variability="continuous" if v["type"] == "R" else "discrete")
        elif causality == "output":
            attrs.update(variability="continuous" if v["type"] == "R" else "discrete", initial="calculated")
        else:
            attrs.update(variability="discrete", initial="calculated")
        sv = ET.SubElement(mv, "ScalarVariable", attrs)
        tag = {"R": "Real", "I": "Integer", "B": "Boolean"}[v["type"]]
        typ = ET.SubElement(sv, tag)
        if causality in ("parameter", "input"):
            typ.set("start", repr(v["start"]) if tag == "Real" else
                    (str(int(v["start"])) if tag == "Integer" else ("true" if v["start"] else "false")))
    ET.SubElement(root, "ModelStructure")
    xml = ET.tostring(root, encoding="utf-8")
    starts = {v["name"]: v["start"] for v in variables}
    return complete_model_description(xml, slave.specs, starts=starts)


# ---- 5. the build ------------------------------------------------------------------------------------------
PLATFORMS = {
    # FMI platform: (LLVM triple, C compiler, binary suffix, compiler flags)
    "linux64": ("x86_64-unknown-linux-gnu", "gcc", ".so", ["-fPIC", "-fvisibility=hidden"]),
    "win64": ("x86_64-pc-windows-gnu", "x86_64-w64-mingw32-gcc", ".dll",
              # mingw's own printf family (C99 formatting, as glibc: the messages read the same); libgcc (the
              # stack probe ___chkstk_ms) linked in; stripped; no time stamp (the same DLL from the same sources)
              ["-D__USE_MINGW_ANSI_STDIO=1", "-static-libgcc", "-s", "-Wl,--no-insert-timestamp"]),
}
"""The platforms a native FMU can carry: linux64 always, win64 when the mingw-w64 cross compiler is installed
(``apt-get install gcc-mingw-w64-x86-64``); the win64 DLL is tested under Wine (wine64), not on Windows."""
WIN64_TESTED = "tested under Wine (wine64), not on Windows"
ALLOWED_WIN64_IMPORTS = frozenset({"kernel32.dll", "msvcrt.dll"})
"""DLLs a win64 binary may import (case-insensitive): the Windows kernel and the C runtime."""


def dll_imports(path: str | os.PathLike) -> dict[str, list[str]]:
    """The DLLs a Windows binary imports and the functions it takes from each (``objdump -p``), DLL names in
    lower case."""
    out = subprocess.run(["x86_64-w64-mingw32-objdump", "-p", str(path)], capture_output=True, text=True,
                         check=True).stdout
    imports: dict[str, list[str]] = {}
    current = None
    for line in out.splitlines():
        text = line.strip()
        if text.startswith("DLL Name:"):
            current = text.split(":", 1)[1].strip().lower()
            imports[current] = []
        elif current is not None and not text:
            current = None
        elif current is not None and len(text.split()) == 3 and all(_is_hex(x) for x in text.split()[:2]):
            imports[current].append(text.split()[-1])  # vma  hint  name
    return imports


def _is_hex(text: str) -> bool:
    try:
        int(text, 16)
    except ValueError:
        return False
    return True


def dll_exports(path: str | os.PathLike) -> list[str]:
    """The names a Windows DLL exports (``objdump -p``'s name pointer table)."""
    out = subprocess.run(["x86_64-w64-mingw32-objdump", "-p", str(path)], capture_output=True, text=True,
                         check=True).stdout
    names, inside = [], False
    for line in out.splitlines():
        if "[Ordinal/Name Pointer] Table" in line:
            inside = True
        elif inside and line.strip().startswith("["):
            names.append(line.split()[-1])
        elif inside and line.strip() and not line.startswith("\t"):
            inside = bool(line.strip().startswith("["))
    return names


def available_platforms() -> list[str]:
    """The platforms this machine can build: linux64 (gcc), and win64 when x86_64-w64-mingw32-gcc is found."""
    return [p for p, (_, cc, _, _) in PLATFORMS.items() if shutil.which(cc) is not None]


def _link(platform: str, c_file: Path, header: Path, obj: Path, out: Path) -> None:
    """Link the kernels' object with the C wrapper into ``out`` (a .so or a .dll)."""
    from .shim import _fmi_headers

    _, cc, _, flags = PLATFORMS[platform]
    cmd = [cc, "-O2", "-shared", "-std=gnu99", "-Wall", "-Werror", *flags,
           f"-I{_fmi_headers()}", f'-DES_HEADER="{header}"', "-o", str(out),
           str(c_file), str(obj)] + (["-lm"] if platform == "linux64" else [])
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"{cc} failed ({' '.join(cmd)}):\n{r.stderr[-3000:]}")


def check_binary(platform: str, path: Path) -> None:
    """Raise RuntimeError if a binary needs anything outside the C library and libm (linux64: ``nm -u``), or
    outside KERNEL32 and msvcrt (win64: the import table), or if a win64 DLL exports anything but fmi2*."""
    if platform == "linux64":
        bad = [s for s in undefined_symbols(path) if s not in ALLOWED_UNDEFINED]
        if bad:
            raise RuntimeError(f"{path.name} needs symbols outside libc/libm: {bad}")
        return
    bad = sorted(set(dll_imports(path)) - ALLOWED_WIN64_IMPORTS)
    if bad:
        raise RuntimeError(f"{path.name} imports DLLs outside KERNEL32/msvcrt: {bad}")
    extra = [n for n in dll_exports(path) if not n.startswith("fmi2")]
    if extra:
        raise RuntimeError(f"{path.name} exports more than the fmi2 functions: {extra}")


def build_native(out: Path, settings: dict[str, str] | None = None, cpu: str = NATIVE_CPU,
                 log=print, ir_folder: Path | None = None, platforms=None, fmus=NATIVE_FMUS) -> list[Path]:
    """Build the native FMUs ``fmus`` (default all three) into ``out`` for the parameters ``settings`` ({name:
    text}, applied to the defaults), with a binary for each of ``platforms`` (default :func:`available_platforms`:
    linux64, and win64 when the mingw-w64 cross compiler is installed); returns their paths. Raises ParameterError
    or ValueError
    (the library's message) for settings the setup refuses, RuntimeError when a compiler step fails or a binary
    needs more than the C library (:func:`check_binary`)."""
    if shutil.which("gcc") is None:
        raise RuntimeError("the native build needs gcc (apt-get install gcc)")
    platforms = available_platforms() if platforms is None else list(platforms)
    for p in platforms:
        if p not in PLATFORMS or shutil.which(PLATFORMS[p][1]) is None:
            raise RuntimeError(f"cannot build platform {p}: " + (f"{PLATFORMS[p][1]} not found" if p in PLATFORMS
                               else f"not one of {', '.join(PLATFORMS)}"))
    if "linux64" not in platforms:
        raise RuntimeError("the native build always includes linux64")
    log("platforms: " + ", ".join(platforms) + ("" if "win64" in platforms else
        " (win64 not built: x86_64-w64-mingw32-gcc not found; apt-get install gcc-mingw-w64-x86-64)"))
    params = frozen_parameters(settings)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    with tempfile.TemporaryDirectory(prefix="es-native-") as tmp:
        folder = Path(tmp)
        drive_cls, drive_slave = _slave("ElevatorDrive")
        drive_slave.values["l_start"] = params.rope_length_at_landing(1)  # (the build's bottom landing)
        drive_arrays, ends = _drive_arrays(params, drive_slave)
        unknown = [n for n in fmus if n not in NATIVE_FMUS]
        if unknown:
            raise ValueError(f"no native FMU {', '.join(unknown)} (the native FMUs: {', '.join(NATIVE_FMUS)})")
        if "ElevatorRopeCarRail" in fmus:
            elevator_arrays, info = _elevator_arrays(params, ends)
            log(f"froze the setup: {info['landings']} parked starts, {info['stability keys']} stability bounds")
        if ir_folder is not None and (ir_folder / "ElevatorDrive.es_start.ll").exists():
            for f in ir_folder.glob("*.*"):
                if f.suffix in (".ll", ".inner"):
                    shutil.copy(f, folder / f.name)
        else:
            kernel_ir(folder, cpu)
            log(f"compiled the kernels for {cpu}")
            if ir_folder is not None:
                ir_folder.mkdir(parents=True, exist_ok=True)
                for f in list(folder.glob("*.ll")) + list(folder.glob("*.inner")):
                    shutil.copy(f, ir_folder / f.name)
        changed = {k: v for k, v in params.as_dict().items() if v != getattr(frozen_parameters(), k)}
        for name in fmus:
            if name == "ElevatorRopeCarRail":
                cls, slave = _slave(name)
                frozen = params.as_dict()
                for k, v in frozen.items():
                    slave.values[k] = type(slave.values[k])(v)
                slave.values["drive.l"] = params.rope_length_at_landing(1)
                from ..inputs import INPUT_UNITS, INPUTS
                from ..solver import COLUMNS, K_DT
                from . import kernels
                bound = {n: (kernels.E_U, j) for j, n in enumerate(INPUTS)}
                col = {c: i for i, c in enumerate(COLUMNS)}
                from .components import ELEVATOR_OUTPUTS
                bound.update({n: (kernels.E_ROW, col[n]) for n in ELEVATOR_OUTPUTS})
                bound["solver.dt"] = (kernels.E_CARRY, K_DT)
                arrays = elevator_arrays
                settable = set()
                note = ("Native build (no Python): every parameter is frozen at the build's value"
                        + (f" ({', '.join(f'{k} = {v!r}' for k, v in changed.items())}; the rest the defaults)"
                           if changed else " (the defaults)")
                        + f"; drive.l must start at a landing; compiled for {cpu}")
                constants = {"ES_E_U": kernels.E_U, "ES_E_CFG": kernels.E_CFG, "ES_E_ROW": kernels.E_ROW,
                             "ES_E_CARRY": kernels.E_CARRY,
                             "ES_E_WORK": kernels.E_WORK, "ES_E_DT": kernels.E_DT, "ES_E_X": kernels.E_X,
                             "ES_W_N_DT": kernels.W_N_DT, "ES_W_KEY": kernels.W_KEY, "ES_W_STATUS": kernels.W_STATUS,
                             "ES_W_END": kernels.W_END, "ES_K_DT": K_DT, "ES_K_T": kernels.K_T,
                             "ES_IN_PROGRESS": _c_double(kernels.IN_PROGRESS), "ES_EC_L_LO": kernels.EC_L_LO,
                             "ES_EC_L_HI": kernels.EC_L_HI, "ES_EC_G": kernels.EC_G, "ES_EC_RHO": kernels.EC_RHO,
                             "ES_EC_M_CAR": kernels.EC_M_CAR, "ES_N_INPUTS": len(INPUTS),
                             "ES_INPUT_NAMES": "{" + ", ".join(_c_string(n) for n in INPUTS) + "}",
                             "ES_INPUT_UNITS": "{" + ", ".join(_c_string(u) for u in INPUT_UNITS) + "}",
                             "ES_U_L": INPUTS.index("drive.l"), "ES_U_A": INPUTS.index("drive.a")}
            elif name == "BuildingSway":
                cls, slave = _slave(name)
                from . import kernels
                bound = {"ground.a": (kernels.B_IN, 0), "wind.F": (kernels.B_IN, 1), "y_roof": (kernels.B_OUT, 0),
                         "v_roof": (kernels.B_OUT, 1), "a_roof": (kernels.B_OUT, 2)}
                bound.update({n: (kernels.B_ENTRIES, i) for i, n in enumerate(BUILDING_TUNE)})
                arrays = _building_arrays(slave)
                frozen = {}
                settable = set(BUILDING_TUNE)
                note = ("Native build (no Python): nothing is frozen; both excitations (the sine, and the "
                        "fundamental mode driven by ground.a and wind.F); the tunable parameters change between "
                        f"communication points as in the pythonfmu FMU; compiled for {cpu}")
                from .. import elementary
                from ..building import MAX_GROUND_ACCELERATION
                constants = {"ES_B_CFG": kernels.B_CFG, "ES_B_STATE": kernels.B_STATE, "ES_B_IN": kernels.B_IN,
                             "ES_B_OUT": kernels.B_OUT, "ES_BS_T": kernels.BS_T, "ES_BI_GROUND_A": kernels.BI_GROUND_A,
                             "ES_BI_WIND": kernels.BI_WIND, "ES_BC_MODAL": kernels.BC_MODAL,
                             "ES_BC_OMEGA": kernels.BC_OMEGA, "ES_BC_T_REF": kernels.BC_T_REF,
                             "ES_MAX_GROUND_ACCELERATION": _c_double(MAX_GROUND_ACCELERATION),
                             "ES_TRIG_MAX": _c_double(elementary.TRIG_MAX)}
            else:
                cls, slave = drive_cls, drive_slave
                from ..profile import A_MAX_LIMIT, PE_FIRST, PROFILE_ERRORS
                from . import kernels
                bound = {n: (kernels.D_OUT, j) for j, n in enumerate(kernels.DRIVE_OUT)}
                bound["command.l"] = (kernels.D_IN, kernels.DI_COMMAND)
                bound.update({n: (kernels.D_ENTRIES, i) for i, n in enumerate(DRIVE_RUN)})
                arrays = drive_arrays
                frozen = {}
                settable = set(DRIVE_RUN)
                note = ("Native build (no Python): nothing of the drive is frozen; its run (l_start, l_total, "
                        "t_total, v_max, a_max, direction, t_start, parked) is set before initialisation and "
                        "constructed by the library's compiled profile; the sway-control input command.l plans "
                        "runs as in the pythonfmu FMU; the native elevator starts only at the rope lengths its "
                        f"build froze (the landings and the default run's ends); compiled for {cpu}")
                errors = {f"ES_PE_{n.upper()}": PE_FIRST + i for i, n in enumerate(PROFILE_ERRORS)}
                errors.update({f"ES_DE_{n.upper()}": kernels.DE_FIRST + i for i, n in enumerate(kernels.DRIVE_ERRORS)})
                constants = {"ES_D_STATE": kernels.D_STATE, "ES_D_IN": kernels.D_IN, "ES_D_RUN": kernels.D_ENTRIES,
                             "ES_DS_T": kernels.DS_T, "ES_DI_COMMAND": kernels.DI_COMMAND,
                             "ES_N_RUN": len(DRIVE_RUN + DRIVE_REPORT), "ES_PLANNED": kernels.PLANNED,
                             "ES_A_MAX_LIMIT": _c_double(A_MAX_LIMIT), "ES_V_MAX_LIMIT": _c_double(kernels.V_MAX_LIMIT),
                             **errors}
                constants.update({f"ES_DR_{n.upper()}": i for i, n in enumerate(DRIVE_RUN + DRIVE_REPORT)})
            identity = json.dumps([name, params.as_dict(), cpu], sort_keys=True)
            guid = str(uuid.uuid5(uuid.NAMESPACE_URL, f"elevator-sway-native/{identity}"))
            variables = _variables(name, slave, frozen, settable, bound)
            header = folder / f"{name}.h"
            header.write_text(_header(name, guid, variables, constants))
            binaries = {}
            for platform in platforms:
                triple, _, suffix, _ = PLATFORMS[platform]
                obj = folder / f"{name}.{platform}.o"
                obj.write_bytes(compile_object(folder, name, cpu, triple=triple))
                binary = folder / platform / f"{name}{suffix}"
                binary.parent.mkdir(exist_ok=True)
                _link(platform, _ROOT / "native.c", header, obj, binary)
                check_binary(platform, binary)
                binaries[platform] = binary
            if "win64" in platforms:
                note += f"; the win64 binary is {WIN64_TESTED}"
            md = _model_description(name, cls, slave, variables, guid, frozen, note, cpu, platforms)
            target = out / f"{name}.fmu"
            with zipfile.ZipFile(target, "w", compression=zipfile.ZIP_DEFLATED) as z:
                z.writestr("modelDescription.xml", md)
                for platform, binary in binaries.items():
                    z.write(binary, f"binaries/{platform}/{binary.name}")
                z.writestr(f"resources/{RESOURCE_FILE}", write_resources(arrays))
            paths.append(target)
    return paths
