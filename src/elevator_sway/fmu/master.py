"""The fmpy co-simulation master behind ``elevator-sway cosim``: the three FMUs at a fixed communication step.

:class:`FMUInstance` is a thin layer over fmpy's low-level ``FMU2Slave`` (the raw FMI calls with
preallocated buffers, the log collected, any status above fmi2Warning turned into :class:`CosimError`
with the FMU's own logged message). :func:`cosimulate` instantiates BuildingSway, ElevatorDrive and
ElevatorRopeCarRail, sets a named experiment's parameters (:func:`elevator_sway.fmu.ssp.experiment_parameters`),
initialises the sources first so that the elevator starts where the drive and the building are, then
steps all three from t to t + h with the elevator's inputs taken from the other two at t (a Jacobi master,
as Ecos is), and records the same columns as ``elevator-sway run``.
"""
from __future__ import annotations

import ctypes
import math
import shutil
import time as _time
from pathlib import Path
from typing import Any

import numpy as np

from ..experiments import experiment
from ..parameters import Parameters
from ..simulate import Result
from ..solver import COLUMNS, UNITS
from .components import ELEVATOR_OUTPUTS
from .ssp import COMPONENTS, CONNECTIONS, experiment_parameters

__all__ = ["FMUInstance", "CosimError", "cosimulate", "default_fmu_dir"]

_STATUS = {0: "ok", 1: "warning", 2: "discard", 3: "error", 4: "fatal", 5: "pending"}


class CosimError(RuntimeError):
    """An FMU refused a call (fmi2Error or worse); the message carries what the FMU logged."""


def default_fmu_dir() -> Path:
    """``build/fmu`` of the source tree (where ``python build_fmu.py`` puts the FMUs), else ``./build/fmu``."""
    here = Path(__file__).resolve().parents[3] / "build" / "fmu"
    return here if here.exists() else Path("build/fmu")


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
        from fmpy import extract, read_model_description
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
        self.md = read_model_description(str(path))
        self.variables = {v.name: v for v in self.md.modelVariables}
        self.messages: list[tuple[str, str, str]] = []  # (status, category, message)
        self.unzipdir = extract(str(path))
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
        """Set variables by name (Real, Integer or Boolean by the variable's type)."""
        for name, value in values.items():
            if name not in self.variables:
                raise CosimError(f"{self.name}: no variable {name!r} in {self.path.name}")
            v = self.variables[name]
            setter = {"Real": self.fmu.setReal, "Integer": self.fmu.setInteger, "Boolean": self.fmu.setBoolean}[v.type]
            cast = {"Real": float, "Integer": int, "Boolean": bool}[v.type]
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

    def do_step(self, t: float, h: float) -> None:
        """fmi2DoStep from t to t + h [s]; raises CosimError with the FMU's message above fmi2Warning."""
        if self._do_step is None:
            self._do_step = self._raw("fmi2DoStep")
        status = self._do_step(self.fmu.component, t, h, 1)
        if status > 1:
            raise CosimError(f"{self.name}: doStep at t = {t:.6g} s returned fmi2"
                             f"{_STATUS.get(status, status).capitalize()}: {self.last_error()}")

    def free(self) -> None:
        """terminate, freeInstance and remove the extracted folder (safe to call twice)."""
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
        shutil.rmtree(self.unzipdir, ignore_errors=True)

    def __enter__(self) -> FMUInstance:
        return self

    def __exit__(self, *exc) -> None:
        self.free()


def cosimulate(scenario: str = "stationary-bottom", params: Parameters | None = None, *, duration: float | None = None,
               step: float = 0.01, output_interval: float | None = None, fmu_dir: str | Path | None = None,
               progress: bool | None = None, **settings: Any) -> Result:
    """Co-simulate a named experiment with the three FMUs; returns a :class:`~elevator_sway.simulate.Result`.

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
        Folder of the three .fmu files (default: ``build/fmu``).
    **settings
        Scenario settings of the experiment (``landing``, ``v_max``, ``direction``, ...).

    The Result has the columns of :data:`elevator_sway.solver.COLUMNS` (SI units), ``wall_time`` [s] and
    ``dt`` (the smallest Zhai step the elevator FMU took [s]). Raises :class:`CosimError` with the FMU's
    message when an FMU refuses a value or a step.
    """
    params = params or Parameters()
    if duration is not None:
        settings["duration"] = duration
    sc = experiment(scenario, params, **settings)
    values = experiment_parameters(scenario, params, **settings)
    if not (math.isfinite(step) and step > 0):
        raise ValueError(f"step = {step!r} s must be > 0")
    every = 1 if output_interval is None else max(1, int(round(output_interval / step)))
    if output_interval is not None and abs(every * step - output_interval) > 1e-9 * output_interval:
        raise ValueError(f"output_interval = {output_interval} s must be a multiple of step = {step} s")
    n_steps = int(round(sc.duration / step))
    if n_steps < 1:
        raise ValueError(f"duration {sc.duration} s is shorter than one step {step} s")
    folder = Path(fmu_dir) if fmu_dir is not None else default_fmu_dir()
    start = _time.perf_counter()
    instances: dict[str, FMUInstance] = {}
    bar = None
    try:
        for comp in ("building", "drive", "elevator"):
            instances[comp] = FMUInstance(folder / f"{COMPONENTS[comp]}.fmu", comp)
        building, drive, elevator = instances["building"], instances["drive"], instances["elevator"]
        building.initialise(0.0, values["building"])
        drive.initialise(0.0, values["drive"])
        src = {"building": tuple(o for a, o, *_ in CONNECTIONS if a == "building"),
               "drive": tuple(o for a, o, *_ in CONNECTIONS if a == "drive")}
        dst = tuple(i for *_, i, _u in CONNECTIONS)
        read_building, read_drive = building.reader(src["building"]), drive.reader(src["drive"])
        # the elevator starts where the sources are
        first = np.concatenate([read_building(), read_drive()])
        start_inputs = dict(values["elevator"])
        start_inputs.update(zip(dst, first.tolist()))
        elevator.initialise(0.0, start_inputs)
        write_elevator = elevator.writer(dst)
        read_elevator = elevator.reader(tuple(ELEVATOR_OUTPUTS))
        read_dt = elevator.reader(("solver.dt",))
        col = {c: i for i, c in enumerate(COLUMNS)}
        out_idx = np.array([col[c] for c in ELEVATOR_OUTPUTS])
        data = np.empty((n_steps // every + 1, len(COLUMNS)))

        def record(row: int, t: float, u: np.ndarray) -> None:
            data[row, 0] = t
            data[row, out_idx] = read_elevator()
            data[row, col["drive.l"]], data[row, col["drive.v"]] = u[2], u[3]
            data[row, col["drive.a"]], data[row, col["building.y_roof"]] = u[4], u[0]

        u = first
        record(0, 0.0, u)
        if progress is not False:
            from tqdm import tqdm

            from ..simulate import _stderr_is_tty

            bar = tqdm(total=n_steps, unit="step", delay=2.0, desc=f"cosim {scenario}", leave=False,
                       disable=progress is None and not _stderr_is_tty())
        dt_min = math.inf
        row = 1
        for k in range(n_steps):
            t = k * step
            write_elevator(u)
            building.do_step(t, step)
            drive.do_step(t, step)
            elevator.do_step(t, step)
            u = np.concatenate([read_building(), read_drive()])
            dt_min = min(dt_min, float(read_dt()[0]))
            if (k + 1) % every == 0:
                record(row, (k + 1) * step, u)
                row += 1
            if bar is not None and k % 100 == 99:
                bar.update(100)
    finally:
        if bar is not None:
            bar.close()
        for inst in instances.values():
            inst.free()
    res = Result(data[:row], params, sc, _time.perf_counter() - start, dt=dt_min, steps=n_steps)
    res.columns, res.units = list(COLUMNS), list(UNITS)
    return res
