"""The base class of the FMU adapters in ``fmu_src/``: pythonfmu's Fmi2Slave made safe for foreign hosts.

What it adds to :class:`pythonfmu.Fmi2Slave`:

- **Typed variables with units and ranges.** :meth:`SafeSlave.declare` registers a variable and keeps its unit,
  range and description in :attr:`SafeSlave.specs`; ``build_fmu.py`` writes them into modelDescription.xml
  (pythonfmu 0.7 writes none).
- **No exception ever reaches the host.** A Python exception inside a pythonfmu callback becomes fmi2Fatal and
  leaves a dangling instance (later calls are a use-after-free). Every callback here catches everything, logs
  the message with status error (category logStatusError; the host must instantiate with loggingOn), and
  records the error: ``do_step`` then returns False, and the C shim in front of the binary (see
  :mod:`elevator_sway.fmu.shim`) returns fmi2Error from that call and from every setter, exitInitializationMode
  and doStep while the error stands (it reads the local variable ``fmu.failed``). fmi2Reset clears it.
- **Values are checked where they arrive.** A parameter or input outside its range, NaN or inf, or a fixed
  parameter set after initialisation, is refused with a message that names the variable, the value, the unit
  and the allowed range.
- **A compiled fast path.** A subclass whose component has a compiled step (``component.fast_step``, the
  address of a :data:`~elevator_sway.fmu.fastpath.STEP_SIGNATURE` function on ``component.table``) binds its
  inputs and outputs to the component's arrays with :meth:`SafeSlave.bind`; after initialisation (and after every
  step or state restore taken in Python) the slave publishes them to the C shim, which then runs fmi2DoStep,
  fmi2GetReal and fmi2SetReal of those variables without Python (:mod:`elevator_sway.fmu.fastpath`).
- **Start values of an experiment's own copy.** ``resources/start_values.json`` (:data:`START_VALUES`), if
  present, replaces declared start values: the per-experiment SSPs ship such copies, so that a host that sets
  nothing runs that experiment. :attr:`SafeSlave.host_set` records which inputs the host set (a subclass may
  derive the start of an input it did not set from the parameters).
- **The whole state saves and restores.** ``fmi2GetFMUstate``/``fmi2SetFMUstate`` copy every value and the
  component's arrays; serialisation uses numpy's npz with ``allow_pickle=False`` and a JSON header (no pickle).
"""
from __future__ import annotations

import io
import json
import math
import traceback
from collections.abc import Iterator, MutableMapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from pythonfmu import Boolean, Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Status

from .fastpath import HI_OPEN, LO_OPEN, SETTABLE, ShimLink

__all__ = ["SafeSlave", "VariableSpec", "VariableStore", "FAILED_FLAG", "PYTHON_STEPS", "START_VALUES",
           "read_start_values"]

FAILED_FLAG = "fmu.failed"
"""Name of the local Boolean that is true while the instance is in error (read by the C shim)."""
PYTHON_STEPS = "fmu.python_steps"
"""Name of the local Integer that counts the communication steps taken in Python (not on the fast path)."""
START_VALUES = "start_values.json"
"""A file in an FMU's resources that replaces declared start values: {variable: value} (JSON). An experiment's
own copy of an FMU carries the experiment's values there (and in its modelDescription.xml), so that a host that
sets nothing runs that experiment (:func:`elevator_sway.fmu.ssp.write_experiment_ssp`)."""


def read_start_values(resources: str | None) -> dict[str, Any]:
    """The start values shipped in ``resources/start_values.json`` ({} without the file or the folder)."""
    if not resources:
        return {}
    path = Path(resources) / START_VALUES
    if not path.is_file():
        return {}
    values = json.loads(path.read_text(encoding="utf-8"))
    if not isinstance(values, dict):
        raise ValueError(f"{path}: expected a JSON object of start values")
    return values


@dataclass(frozen=True)
class VariableSpec:
    """What modelDescription.xml says about one variable (SI units; min/max None = unbounded)."""

    name: str
    kind: type  # float, int, bool or str
    causality: str  # "parameter", "input", "output", "local"
    unit: str
    description: str
    min: float | None = None
    max: float | None = None
    min_open: bool = False
    max_open: bool = False
    tunable: bool = False  # a parameter that may change between communication points

    def range_text(self) -> str:
        lo = "-inf" if self.min is None else f"{self.min:g}"
        hi = "inf" if self.max is None else f"{self.max:g}"
        return f"{'(' if self.min_open else '['}{lo}, {hi}{')' if self.max_open else ']'}"

    def check(self, value: Any) -> str | None:
        """None if ``value`` is acceptable, else the reason (names the variable, value, unit and range)."""
        unit = "" if self.unit in ("", "1") else f" {self.unit}"
        if self.kind is bool:
            return None
        if self.kind is str:
            return f"{self.name}: a string of {len(value)} characters is longer than 4096" if len(value) > 4096 else None
        if isinstance(value, float) and not math.isfinite(value):
            return f"{self.name} = {value!r}{unit} is not finite"
        lo_bad = self.min is not None and (value <= self.min if self.min_open else value < self.min)
        hi_bad = self.max is not None and (value >= self.max if self.max_open else value > self.max)
        if lo_bad or hi_bad:
            return f"{self.name} = {value!r}{unit} is outside its range {self.range_text()}{unit}"
        return None


class VariableStore(MutableMapping):
    """The values of an FMU's variables by name; a bound variable lives in an element of a float64 array."""

    def __init__(self) -> None:
        self._plain: dict[str, Any] = {}
        self._bound: dict[str, tuple[np.ndarray, int]] = {}
        self._kind: dict[str, type] = {}

    def bind(self, name: str, array: np.ndarray, index: int, kind: type = float) -> None:
        """From now on the value of ``name`` is ``array[index]`` (the array's current value stands), read as
        ``kind``."""
        if name not in self._plain:
            raise KeyError(name)
        self._bound[name] = (array, int(index))
        self._kind[name] = kind

    def bound(self) -> dict[str, tuple[np.ndarray, int]]:
        """The bound variables: name -> (array, index)."""
        return dict(self._bound)

    def __getitem__(self, name: str) -> Any:
        b = self._bound.get(name)
        return self._kind[name](b[0][b[1]]) if b is not None else self._plain[name]

    def __setitem__(self, name: str, value: Any) -> None:
        b = self._bound.get(name)
        if b is not None:
            b[0][b[1]] = value
        self._plain[name] = value

    def __delitem__(self, name: str) -> None:
        self._bound.pop(name, None)
        del self._plain[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._plain)

    def __len__(self) -> int:
        return len(self._plain)


class SafeSlave(Fmi2Slave):
    """Fmi2Slave whose callbacks never raise; subclasses declare variables and implement three hooks.

    Hooks for subclasses:

    - ``initialise(self)``: build the component from the parameter and input values (``self.values``);
      called at the end of initialisation mode. Raise to refuse (the message is logged, the instance fails).
    - ``preview(self)``: optional; the outputs from the values set so far, when read in initialisation mode.
    - ``advance(self, t, h)``: one communication step; return a dict of the unbound output values (the default
      steps ``self.component`` and returns none: its outputs are bound to its arrays).
    - ``component_state(self)`` / ``restore_component_state(self, arrays)``: the component's arrays; the
      defaults use ``self.component.get_state()`` / ``set_state()``.
    """

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.values = VariableStore()
        self.specs: dict[str, VariableSpec] = {}
        self.value_references: dict[str, int] = {}
        self.error: str | None = None
        self.initialised = False
        self.in_initialization = False
        self._time = np.zeros(1)  # [s]; an array: the shim's fast path advances it
        # claimed now: the shim offers its instance only while pythonfmu constructs this object
        self._shim = ShimLink(self.resources, type(self).__name__)
        self._fast_logged = False
        self.retune_pending = False  # a tunable parameter changed since the last step
        self._parameter_array: np.ndarray | None = None  # the Real parameters' values once bound
        self._integer_array: np.ndarray | None = None  # the Integers' and Booleans' values once bound
        self._rebuild_pending = False  # a fixed parameter changed in initialisation mode after a state restore
        self.terminated = False
        self.start_time = 0.0  # [s], of fmi2SetupExperiment
        self.stop_time: float | None = None  # [s], of fmi2SetupExperiment (None: not defined)
        try:  # this copy's own start values, by name (a bad file fails initialisation, naming it)
            self.start_values, self._start_values_error = read_start_values(self.resources), None
        except (OSError, ValueError) as e:
            self.start_values, self._start_values_error = {}, f"{START_VALUES}: {e}"
        self.host_set: set[str] = set()  # the inputs the host has set (or a restored state brought)
        self.declare(FAILED_FLAG, "local", False, "1", "true while the instance is in error (after a logged "
                     "fmi2Error; fmi2Reset clears it)", kind=bool)
        self.declare(PYTHON_STEPS, "local", 0, "1", "communication steps taken in Python since initialisation; the "
                     "others ran on the compiled fast path of the C shim (ELEVATOR_SWAY_FMU_FASTPATH=0 turns it off)",
                     kind=int)

    # ---- declaring variables -------------------------------------------------------------------------------
    def declare(self, name: str, causality: str, start: Any, unit: str, description: str, lo: float | None = None,
                hi: float | None = None, kind: type = float, lo_open: bool = False, hi_open: bool = False,
                tunable: bool = False) -> None:
        """Register a variable: ``causality`` parameter (fixed, or ``tunable``: it may change between
        communication points, and the subclass's ``retune`` applies it at the next step), input, output or
        local; SI ``unit``."""
        spec = VariableSpec(name, kind, causality, unit, description, lo, hi, lo_open, hi_open, tunable)
        self.specs[name] = spec
        self.values[name] = kind(self.start_values.get(name, start))
        cls = {float: Real, int: Integer, bool: Boolean, str: String}[kind]
        args: dict[str, Any] = {"description": description, "getter": lambda n=name: self.values[n]}
        if causality == "parameter":
            args.update(causality=Fmi2Causality.parameter,
                        variability=Fmi2Variability.tunable if tunable else Fmi2Variability.fixed,
                        initial=Fmi2Initial.exact, setter=lambda v, n=name: self._set(n, v))
        elif causality == "input":
            args.update(causality=Fmi2Causality.input, setter=lambda v, n=name: self._set(n, v),
                        variability=Fmi2Variability.continuous if kind is float else Fmi2Variability.discrete)
        elif causality == "output":
            args.update(causality=Fmi2Causality.output, initial=Fmi2Initial.calculated,
                        variability=Fmi2Variability.continuous if kind is float else Fmi2Variability.discrete)
        elif causality == "local":
            args.update(causality=Fmi2Causality.local, variability=Fmi2Variability.discrete,
                        initial=Fmi2Initial.calculated)
        else:
            raise ValueError(f"causality {causality!r}")
        var = cls(name, **args)
        self.register_variable(var, nested=False)
        self.value_references[name] = var.value_reference

    def bind(self, name: str, array: np.ndarray, index: int) -> None:
        """Keep the Real ``name`` in ``array[index]`` (a float64 array of the component, changed in place only):
        the component's compiled step reads or writes it there, and so may the shim's fast path."""
        if self.specs[name].kind is not float or self.specs[name].causality not in ("input", "output"):
            raise ValueError(f"only Real inputs and outputs can be bound ({name})")
        self.values.bind(name, array, index)

    @property
    def component(self):
        """The FMI-free component behind the FMU (None before initialisation)."""
        return self.__dict__.get("_component")

    @component.setter
    def component(self, value) -> None:
        # the shim may hold the old component's array addresses: withdraw them before they can be freed
        if getattr(self, "_shim", None) is not None and value is not self.__dict__.get("_component"):
            self._shim.withdraw()
        self.__dict__["_component"] = value
        # the parameter values it stands for (a restored state of other parameters needs a new component)
        self.__dict__["_component_parameters"] = self.parameter_values() if value is not None else None

    @property
    def time(self) -> float:
        """The instance's current communication point [s]."""
        return float(self._time[0])

    @time.setter
    def time(self, value: float) -> None:
        self._time[0] = value

    def publish_fast_path(self) -> None:
        """Arm the shim's fast path with the component's compiled step and the bound variables (if there is a
        shim, a compiled step and no error). Called after initialisation and after every call taken in Python
        that may have rebuilt the component; the shim disarms itself before any such call."""
        component = self.component
        step = getattr(component, "fast_step", None)
        if (not self._shim.active or step is None or not self.initialised or self.error is not None
                or self.in_initialization or self.retune_pending):
            return
        if self._parameter_array is None:  # the Real parameters, and every Integer and Boolean, readable on the
            # fast path too (a master that records every variable reads them every step); setting one still goes to
            # Python, which keeps these arrays up to date
            names = [n for n, spec in self.specs.items() if spec.causality == "parameter" and spec.kind is float]
            self._parameter_array = np.array([self.values[n] for n in names], dtype=np.float64)
            for i, n in enumerate(names):
                self.values.bind(n, self._parameter_array, i)
            names = [n for n, spec in self.specs.items() if spec.kind in (int, bool)]
            self._integer_array = np.array([int(self.values[n]) for n in names], dtype=np.int32)
            for i, n in enumerate(names):
                self.values.bind(n, self._integer_array, i, self.specs[n].kind)
        variables, integers = [], []
        for name, (array, index) in self.values.bound().items():
            if array.dtype == np.int32:
                integers.append((self.value_references[name], array, index))
                continue
            spec = self.specs[name]
            flags = ((SETTABLE if spec.causality == "input" else 0) | (LO_OPEN if spec.min_open else 0)
                     | (HI_OPEN if spec.max_open else 0))
            variables.append((self.value_references[name], array, index, spec.min, spec.max, flags))
        if self._shim.publish(step, component, self._time, variables, integers) and not self._fast_logged:
            self._fast_logged = True
            self.log(f"compiled fast path armed: fmi2DoStep and fmi2GetReal/SetReal of {len(variables)} variables "
                     "run without Python", Fmi2Status.ok, "logAll")

    def parameter_values(self) -> dict[str, Any]:
        """The current parameter values by name."""
        return {n: self.values[n] for n, s in self.specs.items() if s.causality == "parameter"}

    # ---- errors ------------------------------------------------------------------------------------------
    def fail(self, message: str) -> None:
        """Put the instance in error: log ``message`` (status error) once; later steps are refused."""
        if self.error is None:
            self.error = message
            self.values[FAILED_FLAG] = True
            self._shim.withdraw()  # a failed instance steps no more, not even on the fast path
            self.log(message, Fmi2Status.error)

    def _guard(self, what: str, fn, *args):
        try:
            return fn(*args)
        except Exception as e:  # never into the host: log it and mark the instance failed
            self.fail(f"{what}: {type(e).__name__}: {e}")
            self.log(traceback.format_exc(), Fmi2Status.ok, "logAll")  # details for debugging only
            return None

    def _set(self, name: str, value: Any) -> None:
        spec = self.specs[name]
        if spec.causality == "parameter" and self.initialised and not spec.tunable and not self.in_initialization:
            self.fail(f"{name} is a fixed parameter: it cannot change after initialisation (use fmi2Reset)")
            return
        value = spec.kind(value)
        reason = spec.check(value)
        if reason is not None:
            self.fail(reason)
            return
        if spec.causality == "parameter" and self.initialised and value != self.values[name]:
            if spec.tunable:
                self.retune_pending = True  # applied by the next step (the shim sends that step through Python)
            else:  # in initialisation mode after a state restore: exitInitializationMode rebuilds
                self._rebuild_pending = True
        if spec.causality == "input":
            self.host_set.add(name)
        self.values[name] = value

    # ---- FMI callbacks -------------------------------------------------------------------------------------
    def setup_experiment(self, start_time: float, stop_time: float | None, tolerance: float | None) -> None:
        self.time = self.start_time = float(start_time)
        self.stop_time = None if stop_time is None else float(stop_time)

    def enter_initialization_mode(self) -> None:
        self.in_initialization = True
        if self._start_values_error:
            self.fail(f"the FMU's start values cannot be read: {self._start_values_error}")

    def exit_initialization_mode(self) -> None:
        self.in_initialization = False
        if self.error is not None:
            return
        if self.initialised and self._rebuild_pending:
            self.log("a fixed parameter was set after the state restored in initialisation mode: the model is "
                     "initialised afresh at the start time from the parameters and inputs, and the restored state "
                     "is dropped", Fmi2Status.warning)
            self.time = self.start_time
        if not self.initialised or self._rebuild_pending:  # (else a state restored in initialisation mode stands)
            self._rebuild_pending = self.retune_pending = False
            self._guard("initialisation", self.initialise)
        if self.error is None:
            self.initialised = True
            self.publish_fast_path()

    def do_step(self, current_time: float, step_size: float) -> bool:
        if self.error is not None:
            return False
        if not self.initialised:
            self.fail("doStep before initialisation (call fmi2EnterInitializationMode and fmi2ExitInitializationMode)")
            return False
        if self.terminated:
            self.fail("doStep after fmi2Terminate (fmi2Reset starts afresh)")
            return False
        stop = self.stop_time
        if stop is not None and current_time + step_size > stop + 1e-9 * max(1.0, abs(stop)):
            self.fail(f"a step from t = {current_time:.9g} s over h = {step_size:g} s ends past the stop time "
                      f"{stop:.9g} s of fmi2SetupExperiment (FMI 2.0 allows no step beyond it)")
            return False
        self.values[PYTHON_STEPS] += 1
        if self.retune_pending and not self._apply_retune():
            return False
        outputs = self._guard(f"step at t = {current_time:.9g} s (h = {step_size:g} s)", self.advance,
                              float(current_time), float(step_size))
        if outputs is None:
            return False
        for name, value in outputs.items():
            if name in self.values:
                self.values[name] = value
        self.time = float(current_time) + float(step_size)
        self.publish_fast_path()
        return True

    def _apply_retune(self) -> bool:
        self.retune_pending = False
        self._guard("changing a tunable parameter", self.retune)
        return self.error is None

    def terminate(self) -> None:
        self._shim.withdraw()
        self.terminated = True

    def _settable(self, vrs) -> bool:
        """False (and the instance failed, naming the variable) if one of ``vrs`` is not a parameter or input."""
        for vr in vrs:
            var = self.vars.get(vr)
            spec = self.specs.get(var.name) if var is not None else None
            if spec is None:
                self.fail(f"no variable has the value reference {vr}")
                return False
            if spec.causality not in ("parameter", "input"):
                self.fail(f"{spec.name} is an {spec.causality} variable: it cannot be set")
                return False
        return True

    def set_real(self, vrs, values) -> None:
        if self._settable(vrs):
            self._guard("fmi2SetReal", super().set_real, vrs, values)

    def set_integer(self, vrs, values) -> None:
        if self._settable(vrs):
            self._guard("fmi2SetInteger", super().set_integer, vrs, values)

    def set_boolean(self, vrs, values) -> None:
        if self._settable(vrs):
            self._guard("fmi2SetBoolean", super().set_boolean, vrs, values)

    def set_string(self, vrs, values) -> None:
        if self._settable(vrs):
            self._guard("fmi2SetString", super().set_string, vrs, values)

    def _preview_outputs(self) -> None:
        """In initialisation mode a master may read outputs before exitInitializationMode (Ecos propagates the
        sources' outputs to the inputs there): compute them from the values set so far. A failure here is not an
        error yet (the parameters may be half set); exitInitializationMode reports it."""
        if self.in_initialization and self.error is None and not self.initialised:
            try:
                self.preview()
            except Exception:
                pass

    def get_real(self, vrs):
        self._preview_outputs()
        out = self._guard("fmi2GetReal", super().get_real, vrs)
        return out if out is not None else [float("nan")] * len(vrs)

    def get_integer(self, vrs):
        out = self._guard("fmi2GetInteger", super().get_integer, vrs)
        return out if out is not None else [0] * len(vrs)

    def get_boolean(self, vrs):
        out = self._guard("fmi2GetBoolean", super().get_boolean, vrs)
        return out if out is not None else [False] * len(vrs)

    def get_string(self, vrs):
        out = self._guard("fmi2GetString", super().get_string, vrs)
        return out if out is not None else [""] * len(vrs)

    # ---- hooks ---------------------------------------------------------------------------------------------
    def initialise(self) -> None:  # pragma: no cover - overridden
        pass

    def advance(self, t: float, h: float) -> dict[str, Any]:
        """One communication step; returns the values of outputs that are not bound (default: step the component,
        whose outputs are bound to its arrays)."""
        self.component.step(t, h)
        return {}

    def preview(self) -> None:
        """Compute the outputs from the current values during initialisation mode (default: nothing)."""

    def retune(self) -> None:
        """Apply changed tunable parameters (``self.values``) to the component, continuing its state; called
        at the start of the next step. Raise to refuse (the message names why). Only subclasses that declare
        tunable parameters need it."""
        raise NotImplementedError("this FMU has no tunable parameters")

    def component_state(self) -> dict[str, np.ndarray]:
        """The arrays of ``self.component`` (its ``get_state()``), {} before initialisation."""
        component = getattr(self, "component", None)
        return component.get_state() if component is not None else {}

    def restore_component_state(self, arrays: dict[str, np.ndarray]) -> None:
        """Rebuild ``self.component`` if the restored parameter values are not those it stands for, then restore
        its arrays."""
        if self.component is None or self.__dict__.get("_component_parameters") != self.parameter_values():
            self.initialise()
        self.component.set_state(arrays)

    # ---- FMU state -----------------------------------------------------------------------------------------
    def _get_fmu_state(self) -> dict[str, Any]:
        if self.retune_pending and self.error is None:
            self._apply_retune()  # the saved arrays then belong to the saved parameters
        meta = {"model": type(self).__name__, "values": dict(self.values.items()), "error": self.error,
                "initialised": self.initialised, "time": self.time}
        arrays = {k: np.array(v, copy=True) for k, v in (self._guard("get state", self.component_state) or {}).items()}
        return {"meta": meta, "arrays": arrays}

    def _set_fmu_state(self, state: dict[str, Any]) -> None:
        def restore():
            if "invalid" in state:
                raise ValueError(state["invalid"])
            meta = state["meta"]
            model = meta.get("model", type(self).__name__)
            if model != type(self).__name__ or set(meta["values"]) != set(self.values):
                raise ValueError(f"the state was saved by a {model} FMU with other variables: it cannot restore a "
                                 f"{type(self).__name__}")
            self.values.update(meta["values"])
            self.host_set.update(n for n, s in self.specs.items() if s.causality == "input")
            self.error = meta["error"]
            self.retune_pending = self._rebuild_pending = False
            self.initialised = bool(meta["initialised"])
            self.time = float(meta["time"])
            if self.initialised:
                self.restore_component_state({k: np.array(v, copy=True) for k, v in state["arrays"].items()})

        self._guard("set state", restore)
        self.publish_fast_path()

    @staticmethod
    def _fmu_state_to_bytes(state: dict[str, Any]) -> bytes:
        buf = io.BytesIO()
        if "invalid" in state:  # (a state deserialised from bad bytes stays that, refused when it is set)
            header = np.frombuffer(json.dumps({"invalid": state["invalid"]}).encode(), dtype=np.uint8)
            np.savez(buf, __meta__=header)
            return buf.getvalue()
        header = np.frombuffer(json.dumps(state["meta"]).encode(), dtype=np.uint8)
        np.savez(buf, __meta__=header, **state["arrays"])
        return buf.getvalue()

    @staticmethod
    def _fmu_state_from_bytes(data: bytes) -> dict[str, Any]:
        # never raises (pythonfmu would answer fmi2Fatal): bytes that are no saved state make a state that
        # fmi2SetFMUstate refuses with fmi2Error, naming why
        try:
            with np.load(io.BytesIO(bytes(data)), allow_pickle=False) as z:
                meta = json.loads(z["__meta__"].tobytes().decode())
                arrays = {k: z[k].copy() for k in z.files if k != "__meta__"}
            if isinstance(meta, dict) and isinstance(meta.get("invalid"), str):
                return {"invalid": meta["invalid"]}
            if not isinstance(meta, dict) or not isinstance(meta.get("values"), dict):
                raise ValueError("no variable values in it")
        except Exception as e:
            return {"invalid": f"the serialised FMU state ({len(data)} bytes) is not one this FMU wrote: "
                               f"{type(e).__name__}: {e}"}
        return {"meta": meta, "arrays": arrays}
