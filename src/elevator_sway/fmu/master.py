"""The fmpy co-simulation master behind ``elevator-sway cosim``: the FMUs at a fixed communication step.

:class:`FMUInstance` is a thin layer over fmpy's low-level ``FMU2Slave`` (the raw FMI calls with
preallocated buffers, the log collected, any status above fmi2Warning turned into :class:`CosimError`
with the FMU's own logged message). :func:`cosimulate` instantiates BuildingSway, ElevatorDrive and
ElevatorRopeCarRail, sets a named experiment's parameters (:func:`elevator_sway.fmu.ssp.experiment_parameters`),
initialises the sources first so that the elevator starts where the drive and the building are, then
steps them all from t to t + h with the elevator's inputs taken from the other two at t (a Jacobi master,
as Ecos is), and records the same columns as ``elevator-sway run``. The quake experiments' BuildingSway reads
its ground record from a file (``ground.file``), and the operated one adds the fourth FMU, SwayOperation, wired
as ``ElevatorInBuildingOperated.ssp`` wires it (:data:`elevator_sway.fmu.ssp.OPERATED_CONNECTIONS`).

fmpy loads, instantiates, initialises, saves and frees the FMUs; the stepping itself (set the elevator's
inputs, three fmi2DoStep (four, operated), read the outputs, every communication step) runs in a compiled loop
(:func:`_steps_loop`) that calls the same FMI functions of the loaded binaries through their addresses and
writes straight into one preallocated block of rows, so that the master adds next to nothing per step.
"""
from __future__ import annotations

import atexit
import ctypes
import io
import math
import os
import shutil
import time as _time
from pathlib import Path
from typing import Any

import numba.experimental.function_type  # noqa: F401  (first-class C functions in compiled code)
import numpy as np
from numba import njit, types
from numba.core.types.function_type import WrapperAddressProtocol

from ..csvtext import write_rows
from ..experiments import experiment
from ..parameters import Parameters
from ..simulate import Result, atomic_csv
from ..solver import COLUMNS
from . import default_fmu_dir
from .components import ELEVATOR_OUTPUTS
from .ssp import COMPONENTS, CONNECTIONS, experiment_parameters

__all__ = ["FMUInstance", "Cosimulation", "CosimError", "cosimulate", "cosimulate_to_csv", "default_fmu_dir"]

_STATUS = {0: "ok", 1: "warning", 2: "discard", 3: "error", 4: "fatal", 5: "pending"}


class _CFunction(WrapperAddressProtocol):
    """A C function at an address as a numba first-class function (pointers passed as int64)."""

    def __init__(self, address: int, signature) -> None:
        self._address, self._signature = int(address), signature

    def __wrapper_address__(self) -> int:
        return self._address

    def signature(self):
        return self._signature


_GET_SET = types.int32(types.int64, types.int64, types.int64, types.int64)  # fmi2Get/SetReal(c, vr, n, values)
_DO_STEP = types.int32(types.int64, types.float64, types.float64, types.int32)  # fmi2DoStep(c, t, h, no_prior)


@njit(cache=True)
def _steps_loop(set_e, step_e, get_e, step_b, get_b, step_d, get_d, set_o, step_o, get_o, set_d, ce, cb, cd, co, vrs,
                counts, base, stride, at_building, at_in, at_drive, operated, at_op_drive, at_cmd, k0, n_steps, h):
    """The master's inner loop: ``n_steps`` Jacobi steps on the rows of one block (see Cosimulation.advance).

    Every step sets the elevator's inputs (at byte offset ``at_in`` of a row) from the row of t, steps
    BuildingSway, ElevatorDrive and then the elevator from t to t + h, and reads their outputs (the building's
    at ``at_building``, the drive's at ``at_drive``: one fmi2GetReal each) into the row of t + h.
    ``operated``: with the fourth FMU, SwayOperation, stepped after the drive, whose inputs from the building
    (at ``at_building``) and from the drive (at ``at_op_drive``) and the drive's command.l (at ``at_cmd``) are
    set from the row of t too, and whose command.l is read into the row of t + h. Without it, set_o, step_o,
    get_o, set_d, co and those offsets are never used (any values of their types will do).

    Returns (steps completed, failing call: 0 none, 1 elevator inputs, 2 building doStep, 3 drive doStep,
    4 elevator doStep, 5 reading the outputs, 6 operation inputs, 7 drive input, 8 operation doStep).
    """
    no_prior = np.int32(1)  # noSetFMUStatePriorToCurrentPoint
    for i in range(n_steps):
        t = (k0 + i) * h
        row = base + i * stride
        if set_e(ce, vrs[0], counts[0], row + at_in) > 1:
            return i, 1
        if operated:
            if set_o(co, vrs[4], counts[4], row + at_building) > 1 or set_o(co, vrs[5], counts[5], row + at_op_drive) > 1:
                return i, 6
            if set_d(cd, vrs[6], counts[6], row + at_cmd) > 1:
                return i, 7
        if step_b(cb, t, h, no_prior) > 1:
            return i, 2
        if step_d(cd, t, h, no_prior) > 1:
            return i, 3
        if operated and step_o(co, t, h, no_prior) > 1:
            return i, 8
        if step_e(ce, t, h, no_prior) > 1:
            return i, 4
        row += stride
        if get_e(ce, vrs[1], counts[1], row) > 1 or get_b(cb, vrs[2], counts[2], row + at_building) > 1 \
                or get_d(cd, vrs[3], counts[3], row + at_drive) > 1:
            return i + 1, 5
        if operated and get_o(co, vrs[7], counts[7], row + at_cmd) > 1:
            return i + 1, 5
    return n_steps, 0


class CosimError(RuntimeError):
    """An FMU refused a call (fmi2Error or worse); the message carries what the FMU logged."""


_UNPACKED: dict[tuple[str, int, int], tuple[Any, str]] = {}


def _unpacked(path: Path) -> tuple[Any, str]:
    """(model description, folder) of the FMU at ``path``, unpacked once per process and file version.

    Instances of one FMU share its folder, as FMI allows (the binary is loaded once, each instance is its
    own); the folders are removed when the process exits.
    """
    from fmpy import extract, read_model_description

    st = path.stat()
    key = (str(path.resolve()), st.st_mtime_ns, st.st_size)
    hit = _UNPACKED.get(key)
    if hit is None or not Path(hit[1]).is_dir():
        if not _UNPACKED:
            atexit.register(_remove_unpacked)
        hit = _UNPACKED[key] = (read_model_description(str(path)), extract(str(path)))
    return hit


def _remove_unpacked() -> None:
    for _, folder in _UNPACKED.values():
        shutil.rmtree(folder, ignore_errors=True)
    _UNPACKED.clear()


class FMUInstance:
    """One instance of a co-simulation FMU, driven through fmpy's raw FMI 2.0 calls.

    Parameters
    ----------
    path : str or Path
        The .fmu file.
    instance_name : str
        Name of the instance (appears in log messages).
    logging : bool
        Deliver the FMU's log messages (errors always are collected into :attr:`messages`).
    """

    def __init__(self, path: str | Path, instance_name: str, logging: bool = True) -> None:
        from fmpy.fmi2 import (
            FMU2Slave,
            calloc,
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
            free,
        )

        path = Path(path)
        if not path.exists():
            raise FileNotFoundError(f"{path} does not exist: build the FMUs with 'python build_fmu.py'")
        self.path = path
        self.name = instance_name
        self.md, self.unzipdir = _unpacked(path)
        self.variables = {v.name: v for v in self.md.modelVariables}
        self.messages: list[tuple[str, str, str]] = []  # (status, category, message)
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzipdir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=instance_name)

        def log(env, inst, status, category, message):
            text = message.decode(errors="replace") if isinstance(message, bytes) else str(message)
            cat = category.decode(errors="replace") if isinstance(category, bytes) else str(category)
            self.messages.append((_STATUS.get(status, str(status)), cat, text))

        self._callbacks = fmi2CallbackFunctions()  # kept referenced for the instance's lifetime
        self._callbacks.logger = fmi2CallbackLoggerTYPE(log)
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self._freed = False
        try:
            self.fmu.instantiate(callbacks=self._callbacks, loggingOn=logging)
        except Exception as e:
            self._cleanup()
            raise CosimError(f"{instance_name}: instantiation failed: {e}; {self.last_error()}") from None
        self._readers: dict[tuple[str, ...], tuple] = {}
        self._do_step = None

    # ---- calls that turn a bad status into CosimError ------------------------------------------------------
    def last_error(self) -> str:
        """The last error or fatal message the FMU logged (or a note that it logged none)."""
        for status, _, text in reversed(self.messages):
            if status in ("error", "fatal"):
                return text
        return "no message logged"

    def call(self, what: str, fn, *args):
        """Call an fmpy method; an fmpy exception becomes CosimError with the FMU's message."""
        try:
            return fn(*args)
        except Exception as e:
            raise CosimError(f"{self.name}: {what} failed ({e}): {self.last_error()}") from None

    def set(self, values: dict[str, Any]) -> None:
        """Set variables by name (Real, Integer, Boolean or String by the variable's type)."""
        for name, value in values.items():
            if name not in self.variables:
                raise CosimError(f"{self.name}: no variable {name!r} in {self.path.name}")
            v = self.variables[name]
            setter = {"Real": self.fmu.setReal, "Integer": self.fmu.setInteger, "Boolean": self.fmu.setBoolean,
                      "String": self.fmu.setString}[v.type]
            cast = {"Real": float, "Integer": int, "Boolean": bool, "String": str}[v.type]
            self.call(f"setting {name} = {value!r}", setter, [v.valueReference], [cast(value)])

    def reader(self, names: tuple[str, ...]):
        """A fast reader of the Real variables ``names``: returns a function giving a float64 array."""
        if names not in self._readers:
            vrs = (ctypes.c_uint * len(names))(*[self.variables[n].valueReference for n in names])
            values = (ctypes.c_double * len(names))()
            out = np.frombuffer(values, dtype=np.float64)
            raw = self._raw("fmi2GetReal")
            component = self.fmu.component
            n = len(names)

            def read() -> np.ndarray:
                if raw(component, vrs, n, values) > 1:
                    raise CosimError(f"{self.name}: reading {', '.join(names)} failed: {self.last_error()}")
                return out.copy()

            self._readers[names] = read
        return self._readers[names]

    def writer(self, names: tuple[str, ...]):
        """A fast writer of the Real variables ``names``: takes a sequence of floats."""
        vrs = (ctypes.c_uint * len(names))(*[self.variables[n].valueReference for n in names])
        values = (ctypes.c_double * len(names))()
        raw = self._raw("fmi2SetReal")
        component = self.fmu.component
        n = len(names)

        def write(x) -> None:
            for i in range(n):
                values[i] = x[i]
            status = raw(component, vrs, n, values)
            if status > 1:
                raise CosimError(f"{self.name}: setting {', '.join(names)} to {list(x)} returned fmi2"
                                 f"{_STATUS.get(status, status).capitalize()}: {self.last_error()}")

        return write

    def initialise(self, start_time: float = 0.0, parameters: dict[str, Any] | None = None) -> None:
        """setupExperiment, parameters, enter and exit initialisation mode."""
        self.call("setupExperiment", self.fmu.setupExperiment, None, start_time)
        if parameters:
            self.set(parameters)
        self.call("enterInitializationMode", self.fmu.enterInitializationMode)
        self.call("exitInitializationMode", self.fmu.exitInitializationMode)

    def _raw(self, name: str):
        """The FMU's own C function ``name`` (fmpy's ctypes prototype, without its per-call wrapper)."""
        return self.fmu._functions[name]

    def c_function(self, name: str):
        """The FMU's C function ``name`` (fmi2GetReal, fmi2SetReal or fmi2DoStep) as a ctypes function taking
        plain addresses, ``f(component, vrs, n, values)`` or ``f(component, t, h, noSetFMUStatePriorToCurrentPoint)``
        (no ctypes objects built per call); returns the status as an int."""
        address = ctypes.cast(self._raw(name), ctypes.c_void_p).value
        if name == "fmi2DoStep":
            proto = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int)
        else:
            proto = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p)
        return proto(address)

    def address_call(self, name: str):
        """:meth:`c_function` ``name`` as a numba first-class function, for a compiled inner loop (pointers as
        int64)."""
        address = ctypes.cast(self._raw(name), ctypes.c_void_p).value
        return _CFunction(address, _DO_STEP if name == "fmi2DoStep" else _GET_SET)

    def value_references(self, names: tuple[str, ...]) -> np.ndarray:
        """The value references of ``names`` as a uint32 array (its address can be passed to the FMU)."""
        return np.array([self.variables[n].valueReference for n in names], dtype=np.uint32)

    def do_step(self, t: float, h: float) -> None:
        """fmi2DoStep from t to t + h [s]; raises CosimError with the FMU's message above fmi2Warning."""
        if self._do_step is None:
            self._do_step = self._raw("fmi2DoStep")
        status = self._do_step(self.fmu.component, t, h, 1)
        if status > 1:
            raise CosimError(f"{self.name}: doStep at t = {t:.6g} s returned fmi2"
                             f"{_STATUS.get(status, status).capitalize()}: {self.last_error()}")

    def free(self) -> None:
        """terminate and freeInstance (safe to call twice); the extracted folder stays for other instances."""
        if self._freed:
            return
        self._freed = True
        try:
            self.fmu.terminate()
        except Exception:
            pass
        try:
            self.fmu.freeInstance()
        finally:
            self._cleanup()

    def _cleanup(self) -> None:
        pass  # the unpacked FMU is shared by the process's instances and removed at exit (_unpacked)

    def __enter__(self) -> FMUInstance:
        return self

    def __exit__(self, *exc) -> None:
        self.free()


class Cosimulation:
    """The FMUs of a named experiment, connected and initialised, advanced step by step.

    The three FMUs of the default SSP; a quake experiment's BuildingSway reads its ground record from a file
    (``ground.file``: the seeded synthetic record written to a temporary CSV, or the experiment's ``ground_csv``),
    and an operated one adds SwayOperation, connected as ``ElevatorInBuildingOperated.ssp`` connects it
    (:data:`~elevator_sway.fmu.ssp.OPERATED_CONNECTIONS`). Parameters as :func:`cosimulate`. :meth:`advance`
    steps and returns the recorded rows; :meth:`checkpoint` serialises the FMUs' states (fmi2SerializeFMUstate)
    and the master's own, and :meth:`restore` continues from such a checkpoint, also in a new Cosimulation of the
    same experiment. Use as a context manager, or call :meth:`close`.
    """

    def __init__(self, scenario: str = "stationary-bottom", params: Parameters | None = None, *,
                 step: float = 0.01, fmu_dir: str | Path | None = None, **settings: Any) -> None:
        from .ssp import OPERATED_COMPONENTS, OPERATED_CONNECTIONS, ground_record_csv

        self.params = params or Parameters()
        self.scenario = experiment(scenario, self.params, **settings)
        self.name = scenario
        values = experiment_parameters(scenario, self.params, **settings)
        if not (math.isfinite(step) and step > 0):
            raise ValueError(f"step = {step!r} s must be > 0")
        self.step = float(step)
        folder = Path(fmu_dir) if fmu_dir is not None else default_fmu_dir()
        self.operated = "operation" in values
        self._record_dir = None
        record = ground_record_csv(scenario, self.params, **settings)
        if record is not None:  # the synthetic record, to a file BuildingSway reads (bit for bit: every digit)
            values["building"]["ground.file"] = str(self._record_file(record))
        self.instances: dict[str, FMUInstance] = {}
        names = OPERATED_COMPONENTS if self.operated else COMPONENTS
        try:
            for comp in ("building", "drive", "elevator") + (("operation",) if self.operated else ()):
                self.instances[comp] = FMUInstance(folder / f"{names[comp]}.fmu", comp)
            building, drive, elevator = (self.instances[c] for c in ("building", "drive", "elevator"))
            building.initialise(0.0, values["building"])
            drive.initialise(0.0, values["drive"])
            # the row layout: [elevator outputs, solver.dt, the building's outputs, the drive's, and, operated, the
            # operation's command.l]. Each source is read once per step: the building's outputs that only the
            # operation reads go before those the elevator reads and the drive's after, so that the elevator's
            # inputs, and the operation's inputs from each source, lie contiguous in a row.
            conn_b = tuple(o for a, o, *_ in CONNECTIONS if a == "building")
            conn_d = tuple(o for a, o, *_ in CONNECTIONS if a == "drive")
            op_in = {(a, o): i for a, o, b, i, _ in OPERATED_CONNECTIONS if b == "operation"} if self.operated else {}
            command = ([(o, i) for a, o, b, i, _ in OPERATED_CONNECTIONS if (a, b) == ("operation", "drive")]
                       if self.operated else [])  # (SwayOperation's output, ElevatorDrive's input): command.l
            op_b = tuple(o for a, o in op_in if a == "building")
            op_d = tuple(o for a, o in op_in if a == "drive")
            read_b = tuple(o for o in op_b if o not in conn_b) + conn_b
            read_d = conn_d + tuple(o for o in op_d if o not in conn_d)
            op_runs = (read_b[:len(op_b)], read_d[len(read_d) - len(op_d):])
            if set(op_runs[0]) != set(op_b) or set(op_runs[1]) != set(op_d) or len(op_b) + len(op_d) != len(op_in):
                raise CosimError(f"SwayOperation's inputs {sorted(op_in)} do not lie contiguous in the master's rows")
            lead = len(read_b) - len(conn_b)  # the building's outputs before the elevator's inputs
            self._read_building = building.reader(read_b)
            self._read_drive = drive.reader(read_d)
            dst = tuple(i for s in ("building", "drive") for a, _o, _b, i, _u in CONNECTIONS if a == s)  # (as a row)
            in_row = [("building", o) for o in read_b] + [("drive", o) for o in read_d]  # (source, output)
            start = dict(zip(in_row, self._sources().tolist()))  # the sources' outputs at the start
            start_inputs = dict(values["elevator"])  # the elevator starts where the sources are
            start_inputs.update({i: start[(a, o)] for a, o, _b, i, _u in CONNECTIONS})
            elevator.initialise(0.0, start_inputs)
            self._read_elevator = elevator.reader(tuple(ELEVATOR_OUTPUTS) + ("solver.dt",))
            if self.operated:  # its inputs from the sources' outputs at the start
                operation = self.instances["operation"]
                operation.initialise(0.0, {**values["operation"], **{i: start[s] for s, i in op_in.items()}})
                self._read_command = operation.reader(tuple(o for o, _ in command))
        except BaseException:
            self.close()
            raise
        self._vr_out = elevator.value_references(tuple(ELEVATOR_OUTPUTS) + ("solver.dt",))
        self._vr_in = elevator.value_references(dst)
        vr_arrays = [self._vr_in, self._vr_out, building.value_references(read_b), drive.value_references(read_d)]
        if self.operated:  # its inputs from the building, from the drive; the drive's command.l; its command.l
            vr_arrays += [operation.value_references(tuple(op_in[("building", o)] for o in op_runs[0])),
                          operation.value_references(tuple(op_in[("drive", o)] for o in op_runs[1])),
                          drive.value_references(tuple(i for _, i in command)),
                          operation.value_references(tuple(o for o, _ in command))]
        self._vr_arrays = vr_arrays  # (their addresses are in _vrs)
        self._vrs = np.array([a.ctypes.data for a in vr_arrays])
        counts = np.array([len(a) for a in vr_arrays])
        calls = [*(elevator.address_call(f) for f in ("fmi2SetReal", "fmi2DoStep", "fmi2GetReal")),
                 building.address_call("fmi2DoStep"), building.address_call("fmi2GetReal"),
                 drive.address_call("fmi2DoStep"), drive.address_call("fmi2GetReal")]
        handles = [elevator, building, drive]
        if self.operated:
            calls += [*(operation.address_call(f) for f in ("fmi2SetReal", "fmi2DoStep", "fmi2GetReal")),
                      drive.address_call("fmi2SetReal")]
            handles.append(operation)
        else:  # (_steps_loop never calls these without the operation: the elevator's, of the same types)
            calls += [calls[0], calls[1], calls[2], calls[0]]
            handles.append(elevator)
        self._calls = (*calls, *(int(ctypes.cast(i.fmu.component, ctypes.c_void_p).value or 0) for i in handles),
                       self._vrs, counts)
        n_out = len(ELEVATOR_OUTPUTS)
        self._n_out = n_out
        at_building = 8 * (n_out + 1)  # byte offsets in a row (see _steps_loop)
        at_drive = at_building + 8 * len(read_b)
        self._at = (at_building, at_building + 8 * lead, at_drive, at_drive + 8 * (len(read_d) - len(op_d)),
                    at_drive + 8 * len(read_d))  # building, elevator inputs, drive, operation's from the drive, command
        self._width = n_out + 1 + len(read_b) + len(read_d) + len(command)
        self.last = self._row_now()  # the row at the current time
        col = {c: i for i, c in enumerate(COLUMNS)}
        recorded = [(a, o, i) for a, o, _b, i, _u in CONNECTIONS if i in col]  # inputs in COLUMNS
        self._out_idx = np.array([col[c] for c in ELEVATOR_OUTPUTS])
        self._in_idx = np.array([col[i] for *_, i in recorded])
        self._src_idx = n_out + 1 + np.array([in_row.index((a, o)) for a, o, _ in recorded])
        self.k = 0  # communication steps taken
        self._failed = False
        self.dt_min = math.inf
        self.initial_row = self._rows(self.last[None, :], np.array([0.0]))[0]

    def _record_file(self, record: bytes) -> Path:
        """The file that holds ``record`` (a ground-record CSV) for BuildingSway's ``ground.file``.

        It is named by the record's SHA-256 in the user's cache (``$ELEVATOR_SWAY_CACHE``, else
        ~/.cache/elevator-sway, folder ``ground-records``) and kept after :meth:`close`: the building's FMU state
        names the file, so a :meth:`checkpoint` restores into a new Cosimulation after this one has closed. An
        existing file is used only if it holds exactly ``record``; where the cache cannot be written, the record
        goes to a temporary folder that :meth:`close` removes.
        """
        import hashlib
        import tempfile

        from ..rail import _cache_dir
        from .ssp import GROUND_RECORD

        digest = hashlib.sha256(record).hexdigest()[:24]
        root = _cache_dir()
        if root is not None:
            path = root / "ground-records" / f"{digest}-{GROUND_RECORD}"
            try:
                if path.is_file() and path.read_bytes() == record:
                    return path
                path.parent.mkdir(parents=True, exist_ok=True)
                part = path.with_name(f"{path.name}.{os.getpid()}.part")
                part.write_bytes(record)
                os.replace(part, path)  # atomic: another process never reads half a record
                return path
            except OSError:
                pass
        self._record_dir = tempfile.mkdtemp(prefix="elevator-sway-ground-")
        path = Path(self._record_dir) / GROUND_RECORD
        path.write_bytes(record)
        return path

    def _row_now(self) -> np.ndarray:
        """The inner loop's row at the current time, read from the FMUs."""
        command = self._read_command() if self.operated else np.zeros(0)
        return np.concatenate([self._read_elevator(), self._sources(), command])

    @property
    def u(self) -> np.ndarray:
        """The elevator's inputs at the current time (SI; the building's outputs, then the drive's): a copy."""
        at = self._at[1] // 8
        return self.last[at:at + len(self._vr_in)].copy()

    @property
    def time(self) -> float:
        """Current time [s]."""
        return self.k * self.step

    def _sources(self) -> np.ndarray:
        """The building's and the drive's outputs as a row lays them out."""
        return np.concatenate([self._read_building(), self._read_drive()])

    def _rows(self, raw: np.ndarray, times: np.ndarray) -> np.ndarray:
        """Rows over :data:`COLUMNS` from inner-loop rows ``raw`` at ``times`` [s]."""
        rows = np.empty((raw.shape[0], len(COLUMNS)))
        rows[:, 0] = times
        rows[:, self._out_idx] = raw[:, :self._n_out]
        rows[:, self._in_idx] = raw[:, self._src_idx]
        return rows

    def advance(self, n_steps: int, every: int = 1) -> np.ndarray:
        """Take ``n_steps`` communication steps; returns the rows (:data:`COLUMNS`) of every ``every``-th step.

        Each step sets the elevator's inputs to the sources' outputs at t (and, operated, SwayOperation's inputs
        and the drive's command.l), steps the FMUs (three, or four with SwayOperation) from t to t + h
        and reads the outputs at t + h, with the FMI calls made on addresses into one preallocated block.
        """
        if self._failed:
            raise CosimError(f"an FMU failed at t = {self.time:.6g} s: restore() a checkpoint or start afresh")
        building, drive, elevator = (self.instances[c] for c in ("building", "drive", "elevator"))
        h = self.step
        raw = np.empty((n_steps + 1, self._width))
        raw[0] = self.last
        at_building, at_in, at_drive, at_op_drive, at_cmd = self._at
        k0 = self.k
        done, failed = _steps_loop(*self._calls, raw.ctypes.data, raw.strides[0], at_building, at_in, at_drive,
                                   self.operated, at_op_drive, at_cmd, k0, n_steps, h)
        self.k = k0 + done
        if failed:
            self._failed = True  # the FMUs may stand at different times now
            operation = self.instances.get("operation")
            inst, what = {1: (elevator, "setting its inputs"), 2: (building, "doStep"), 3: (drive, "doStep"),
                          4: (elevator, "doStep"), 5: (elevator, "reading the outputs"),
                          6: (operation, "setting its inputs"), 7: (drive, "setting its input command.l"),
                          8: (operation, "doStep")}[failed]
            if failed == 5:
                inst = next((i for i in self.instances.values() if i.last_error() != "no message logged"), inst)
            raise CosimError(f"{inst.name}: {what} at t = {(k0 + done) * h:.6g} s failed: {inst.last_error()}")
        n_out = self._n_out
        self.last = raw[n_steps].copy()
        if n_steps:
            self.dt_min = min(self.dt_min, float(raw[1:, n_out].min()))
        first = (every - k0 % every) % every or every  # rows at k multiple of every
        sel = np.arange(first, n_steps + 1, every)
        return self._rows(raw[sel], (k0 + sel) * h)

    def checkpoint(self) -> bytes:
        """The whole co-simulation state as bytes (an npz archive: the FMUs' serialised states and the master's)."""
        arrays = {"master": np.array([self.k, self.step, self.dt_min])}
        for comp, inst in self.instances.items():
            state = inst.call("getFMUstate", inst.fmu.getFMUstate)
            try:
                data = inst.call("serializeFMUstate", inst.fmu.serializeFMUstate, state)
                arrays[comp] = np.frombuffer(data, dtype=np.uint8)
            finally:
                inst.fmu.freeFMUstate(state)
        buf = io.BytesIO()
        np.savez(buf, **arrays)
        return buf.getvalue()

    def restore(self, blob: bytes) -> None:
        """Continue from a :meth:`checkpoint` of a co-simulation of the same experiment and parameters."""
        self._failed = True  # until every FMU is restored
        with np.load(io.BytesIO(blob), allow_pickle=False) as z:
            k, step, dt_min = z["master"]
            if step != self.step:
                raise CosimError(f"checkpoint has communication step {step} s, this co-simulation {self.step} s")
            for comp, inst in self.instances.items():
                data = z[comp].tobytes()
                state = inst.call("deSerializeFMUstate", inst.fmu.deSerializeFMUstate, data)
                try:
                    inst.call("setFMUstate", inst.fmu.setFMUstate, state)
                finally:
                    inst.fmu.freeFMUstate(state)
            self.k, self.dt_min = int(k), float(dt_min)
            self._failed = False
            self.last = self._row_now()

    def close(self) -> None:
        """Free the FMU instances and remove a ground record written to a temporary folder (safe to call twice)."""
        for inst in self.instances.values():
            inst.free()
        if self._record_dir is not None:
            shutil.rmtree(self._record_dir, ignore_errors=True)
            self._record_dir = None

    def __enter__(self) -> Cosimulation:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _steps(sc, step: float, output_interval: float | None) -> tuple[int, int]:
    every = 1 if output_interval is None else max(1, int(round(output_interval / step)))
    if output_interval is not None and abs(every * step - output_interval) > 1e-9 * output_interval:
        raise ValueError(f"output_interval = {output_interval} s must be a multiple of step = {step} s")
    n_steps = int(round(sc.duration / step))
    if n_steps < 1:
        raise ValueError(f"duration {sc.duration} s is shorter than one step {step} s")
    return n_steps, every


def _bar(name: str, total: int, progress: bool | None):
    if progress is False:
        return None
    from tqdm import tqdm

    from ..simulate import _stderr_is_tty

    return tqdm(total=total, unit="step", delay=2.0, desc=f"cosim {name}", leave=False,
                disable=progress is None and not _stderr_is_tty())


def _advanced(cs: Cosimulation, n_steps: int, every: int, chunk: int, progress: bool | None):
    """Yield the rows of ``cs.advance(n, every)`` for ``chunk`` steps at a time until step ``n_steps``, with a
    progress bar (:func:`_bar`)."""
    bar = _bar(cs.name, n_steps, progress)
    try:
        while cs.k < n_steps:
            n = min(chunk, n_steps - cs.k)
            yield cs.advance(n, every)
            if bar is not None:
                bar.update(n)
    finally:
        if bar is not None:
            bar.close()


def cosimulate(scenario: str = "stationary-bottom", params: Parameters | None = None, *, duration: float | None = None,
               step: float = 0.01, output_interval: float | None = None, fmu_dir: str | Path | None = None,
               progress: bool | None = None, **settings: Any) -> Result:
    """Co-simulate a named experiment with the FMUs (three; four for an operated quake experiment).

    Parameters
    ----------
    scenario : str
        A named experiment (``elevator-sway experiments``).
    params : Parameters, optional
        Model parameters (default Table 1); set on the ElevatorRopeCarRail FMU where they differ.
    duration : float, optional
        Simulated time [s] (default: the experiment's).
    step : float
        Communication step [s] (default 0.01).
    output_interval : float, optional
        Spacing of the recorded rows [s], a multiple of ``step`` (default: ``step``).
    fmu_dir : path, optional
        Folder of the .fmu files (three, four with SwayOperation; default: ``build/fmu``).
    progress : bool, optional
        Show a progress bar (default: only on a terminal).
    **settings
        Scenario settings of the experiment (``landing``, ``v_max`` [m/s], ``direction``, ...).

    Returns
    -------
    Result
        The columns of :data:`elevator_sway.solver.COLUMNS` (SI units), ``wall_time`` [s] and ``dt`` (the
        smallest Zhai step the elevator FMU took [s]).

    Raises :class:`CosimError` with the FMU's message when an FMU refuses a value or a step.
    """
    if duration is not None:
        settings["duration"] = duration
    start = _time.perf_counter()
    with Cosimulation(scenario, params, step=step, fmu_dir=fmu_dir, **settings) as cs:
        n_steps, every = _steps(cs.scenario, cs.step, output_interval)
        pieces = [cs.initial_row[None, :], *_advanced(cs, n_steps, every, 1000, progress)]
    return Result(np.vstack(pieces), cs.params, cs.scenario, _time.perf_counter() - start, dt=cs.dt_min,
                  steps=n_steps)


def cosimulate_to_csv(path: str | os.PathLike, scenario: str = "stationary-bottom", params: Parameters | None = None,
                      *, duration: float | None = None, step: float = 0.01, output_interval: float | None = None,
                      fmu_dir: str | Path | None = None, progress: bool | None = None, keep_rows: int = 20000,
                      **settings: Any) -> Result:
    """:func:`cosimulate`, streaming the rows to a CSV piece by piece (memory stays flat).

    Written to a temporary name and renamed when complete (an interrupted run leaves no CSV that looks
    complete), in the format of :meth:`Result.save_csv`.

    Parameters
    ----------
    path : str or path-like
        The CSV to write.
    scenario, params, duration, step, output_interval, fmu_dir, progress, **settings
        As for :func:`cosimulate` (``duration``, ``step``, ``output_interval`` in [s]).
    keep_rows : int
        About how many rows the returned result keeps (for plots).

    Returns
    -------
    Result
        Every k-th row (about ``keep_rows``) with ``peaks_all`` (column -> (min, max) over all rows, SI units)
        and ``rows_written``.
    """
    if duration is not None:
        settings["duration"] = duration
    start = _time.perf_counter()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with Cosimulation(scenario, params, step=step, fmu_dir=fmu_dir, **settings) as cs:
        n_steps, every = _steps(cs.scenario, cs.step, output_interval)
        stride = max(1, (n_steps // every + 1) // keep_rows)
        kept = [cs.initial_row[None, :]]
        high, low = cs.initial_row.copy(), cs.initial_row.copy()
        written = 1
        with atomic_csv(path, COLUMNS) as fh:
            write_rows(fh, cs.initial_row[None, :])
            for rows in _advanced(cs, n_steps, every, 1000 * every, progress):
                write_rows(fh, rows)
                if rows.size:
                    np.maximum(high, rows.max(axis=0), out=high)
                    np.minimum(low, rows.min(axis=0), out=low)
                    kept.append(rows[(written + np.arange(rows.shape[0])) % stride == 0])
                written += rows.shape[0]
    res = Result(np.vstack(kept), cs.params, cs.scenario, _time.perf_counter() - start, dt=cs.dt_min, steps=n_steps)
    res.peaks_all = {name: (float(low[i]), float(high[i])) for i, name in enumerate(COLUMNS)}
    res.rows_written = written
    return res
