"""Run an SSP in libcosim, DNV's C++ co-simulation library behind the Open Simulation Platform (PyPI ``libcosimpy``).

libcosim reads an SSP with ``CosimExecution.from_ssp_file`` and applies each component's **first**
ParameterBinding: its C API cannot name a set. So an experiment is selected by its SSP file
(``build/ssp/<experiment>.ssp``, one set each; :mod:`elevator_sway.fmu.ssp`). :func:`run_libcosim` checks
before it runs that the SSP holds the set asked for (else SSPError listing the known names) and that its FMUs
ship this library version; runs libcosim's fixed-step (Jacobi) algorithm in a child process that has not
imported elevator_sway (so the FMUs load as in any C++ host, and libcosim's log on stdout/stderr can be read);
records the asked-for variables with a time-series observer; and checks that the parameters the FMUs report
are the set's (the set it applied), that the stop time was reached, and that no FMU logged an error.
"""
from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from .ssp import CONNECTIONS, check_library_version, check_parameter_set, read_parameter_set

__all__ = ["run_libcosim", "LibcosimError", "WORKER"]


class LibcosimError(RuntimeError):
    """libcosim failed, stopped short, applied another parameter set, or an FMU reported an error inside it."""


WORKER = r'''
import ctypes, json, sys, time
from libcosimpy.CosimEnums import CosimVariableType
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy._internal import libcosimc

job = json.loads(sys.argv[1])
log_output_level(CosimLogLevel[job["log_level"]])
last_error = libcosimc().cosim_last_error_message
last_error.restype = ctypes.c_char_p
t0 = time.perf_counter()
try:
    ex = CosimExecution.from_ssp_file(job["ssp"], step_size=job["step_ns"])
except AssertionError:
    print("RESULT " + json.dumps({"error": "loading failed: " + last_error().decode(errors="replace")}), flush=True)
    sys.exit(0)
slaves = {s.name.decode(): s.index for s in ex.slave_infos()}
variables = {name: {v.name.decode(): (v.reference, v.type) for v in ex.slave_variables(i)} for name, i in slaves.items()}
n = job["n_steps"]
series = None
if job["columns"]:
    series = CosimObserver.create_time_series(buffer_size=n + 2)
    ex.add_observer(series)
    for comp, var in job["columns"]:
        series.start_time_series(slaves[comp], variables[comp][var][0], CosimVariableType.REAL)
# the last-value observer reads every variable of every FMU at each step (Integers and Booleans through the
# FMUs' Python): it joins for the last step only, where it gives the parameters the FMUs hold
t1 = time.perf_counter()
ok = n < 2 or ex.simulate_until(job["stop_ns"] - job["step_ns"])
last = CosimObserver.create_last_value()
ex.add_observer(last)
ok = ok and ex.step(1)
t2 = time.perf_counter()
status = ex.status()
out = {"ok": bool(ok), "time_ns": int(status.current_time), "error_code": str(status.error_code),
       "message": last_error().decode(errors="replace"), "load_s": t1 - t0, "run_s": t2 - t1, "applied": {}}
for comp, params in job["check"].items():
    got = {}
    for var, value in params.items():
        vr, kind = variables[comp][var]
        if kind == CosimVariableType.REAL.value:
            got[var] = last.last_real_values(slaves[comp], [vr])[0]
        elif kind == CosimVariableType.INTEGER.value:
            got[var] = last.last_integer_values(slaves[comp], [vr])[0]
        else:
            got[var] = bool(last.last_boolean_values(slaves[comp], [vr])[0])
    out["applied"][comp] = got
if series is not None:
    # (libcosimpy's time_series_real_samples drops one sample per step number 0, the first one included)
    samples = libcosimc().cosim_observer_slave_get_real_samples
    samples.restype = ctypes.c_int64
    samples.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_uint32, ctypes.c_int64, ctypes.c_size_t,
                        ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_int64), ctypes.POINTER(ctypes.c_int64)]
    cols = []
    for k, (comp, var) in enumerate(job["columns"]):
        values, steps, times = (ctypes.c_double * (n + 1))(), (ctypes.c_int64 * (n + 1))(), (ctypes.c_int64 * (n + 1))()
        got = samples(ctypes.cast(series.ptr(), ctypes.c_void_p), slaves[comp], variables[comp][var][0], 0, n + 1,
                      values, steps, times)
        if k == 0:
            cols.append([t * 1e-9 for t in times[:got]])
        cols.append(list(values[:got]))
    with open(job["csv"], "w") as fh:
        fh.write(",".join(["time"] + [f"{c}::{v}" for c, v in job["columns"]]) + "\n")
        for row in zip(*cols):
            fh.write(",".join(repr(float(x)) for x in row) + "\n")
print("RESULT " + json.dumps(out), flush=True)
'''
"""The child process's script: argv[1] is the job (JSON); prints ``RESULT {json}`` as its last line."""


def _applied_set(ssp: Path, name: str) -> dict[str, dict]:
    """{component: {parameter: value}} of the set ``name`` in the SSP (the parameters only; an input such as
    drive.l moves with its connection, so it is not compared)."""
    import xml.etree.ElementTree as ET
    import zipfile

    from .ssp import NS

    out: dict[str, dict] = {}
    with zipfile.ZipFile(ssp) as z:
        root = ET.fromstring(z.read("SystemStructure.ssd"))
        for comp in root.iter(f"{{{NS['ssd']}}}Component"):
            for binding in comp.iter(f"{{{NS['ssd']}}}ParameterBinding"):
                set_name, values = read_parameter_set(z.read(binding.get("source")), binding.get("source"))
                if set_name == name:
                    out[comp.get("name")] = {k: v for k, v in values.items() if "." not in k}
                    break
    return out


def run_libcosim(ssp: str | os.PathLike, parameter_set: str | None = None, stop_time: float | None = None,
                 step: float = 0.01, columns: list[tuple[str, str]] | None = None,
                 workdir: str | os.PathLike = ".", timeout: float = 900.0, log: list[str] | None = None,
                 log_level: str = "WARNING") -> dict[str, np.ndarray]:
    """Run the SSP in libcosim; returns {"component::variable": array} and "time" [s], plus "wall_time" [s] (the
    simulation alone, without loading) as a 0-d array.

    ``parameter_set``: the set the SSP must hold (None: its only one); libcosim applies it as the first binding.
    ``stop_time`` [s]: default the SSP's experiment's duration (its DefaultExperiment). ``columns``: the
    (component, variable) Reals to record every step (default: the columns of the fmpy master's CSV, the
    elevator's outputs and its inputs as building and drive give them; [] records nothing). Writes
    ``<ssp stem>.libcosim.csv`` in ``workdir`` (full precision).
    Raises SSPError before running for an unknown set or FMUs of another library version, and
    :class:`LibcosimError` if libcosim fails, stops before ``stop_time``, reports parameters other than the
    set's, or an FMU logged an error. ``log`` receives libcosim's output lines.
    """
    from ..solver import COLUMNS

    ssp = Path(ssp).resolve()
    name = check_parameter_set(ssp, parameter_set)
    check_library_version(ssp)
    if stop_time is None:
        from ..experiments import experiment

        stop_time = experiment(name).duration
    if not (math.isfinite(step) and step > 0 and math.isfinite(stop_time) and stop_time >= step):
        raise ValueError(f"step = {step!r} s and stop_time = {stop_time!r} s must be finite with stop_time >= step > 0")
    if columns is None:  # the elevator's inputs as their sources give them (libcosim samples an input before the
        # transfer of the step's outputs, one step late)
        source = {inp: (a, o) for a, o, _b, inp, _u in CONNECTIONS}
        columns = [source.get(c, ("elevator", c)) for c in COLUMNS[1:]]
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    csv_path = workdir / f"{ssp.stem}.libcosim.csv"
    csv_path.unlink(missing_ok=True)
    step_ns = int(round(step * 1e9))
    n_steps = int(round(stop_time / step))
    wanted = _applied_set(ssp, name)
    job = {"ssp": str(ssp), "step_ns": step_ns, "stop_ns": n_steps * step_ns, "n_steps": n_steps,
           "columns": [list(c) for c in columns], "csv": str(csv_path.resolve()), "check": wanted,
           "log_level": log_level}
    env = {k: v for k, v in os.environ.items() if k != "PYTHONSTARTUP"}
    env["TMPDIR"] = str(workdir.resolve())
    r = subprocess.run([sys.executable, "-c", WORKER, json.dumps(job)], cwd=workdir, env=env, capture_output=True,
                       text=True, timeout=timeout)
    text = r.stdout + r.stderr
    lines = text.splitlines()
    if log is not None:
        log.extend(lines)
    results = [line for line in lines if line.startswith("RESULT ")]
    if r.returncode != 0 or not results:
        raise LibcosimError(f"the libcosim process exited with {r.returncode}:\n{text[-3000:]}")
    out = json.loads(results[-1][len("RESULT "):])
    if "error" in out:
        raise LibcosimError(f"libcosim could not load {ssp.name}: {out['error']}")
    errors = [line for line in lines if "[error]" in line or "[fatal]" in line]
    if not out["ok"] or errors:
        raise LibcosimError(f"libcosim failed at t = {out['time_ns'] * 1e-9:.6g} s ({out['error_code']}: "
                            f"{out['message']}); the FMUs logged:\n" + "\n".join(errors[-5:] or ["nothing"]))
    if out["time_ns"] != n_steps * step_ns:
        raise LibcosimError(f"libcosim stopped at t = {out['time_ns'] * 1e-9:.9g} s, not at {stop_time:.9g} s")
    for comp, values in wanted.items():
        for var, value in values.items():
            got = out["applied"][comp][var]
            if (got != value) if isinstance(value, (bool, int)) else not math.isclose(got, value, rel_tol=1e-15):
                raise LibcosimError(f"libcosim applied another parameter set: {comp}.{var} = {got!r}, the set "
                                    f"{name!r} has {value!r}")
    result: dict[str, np.ndarray] = {"wall_time": np.array(out["run_s"])}
    if columns:
        data = np.loadtxt(csv_path, delimiter=",", skiprows=1, ndmin=2)
        header = csv_path.read_text().split("\n", 1)[0].split(",")
        result.update({h: data[:, i] for i, h in enumerate(header)})
        if data.shape[0] != n_steps + 1:
            raise LibcosimError(f"libcosim recorded {data.shape[0]} rows, not the {n_steps + 1} of {n_steps} steps")
    return result
