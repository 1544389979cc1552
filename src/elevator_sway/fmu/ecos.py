"""Run the SSP in Ecos, the independent C++ co-simulation engine (PyPI ``ecospy``), from Python or a shell.

Recipe (also in docs/cosimulation.md): ``apt-get install libtbb12``; ``pip install ecospy``; the wheel ships its
``ecos`` binary without the executable bit, which :func:`ecos_executable` sets. Ecos is a C++ host, so the
FMUs' shim loads libpython itself (no LD_PRELOAD needed). Ecos needs ``--stopTime`` (it ignores the SSD's
default experiment) and at least 10 steps, writes ``<ssp stem>.csv`` into its working folder with 6 decimals,
ignores an unknown ``--parameterSet`` name, and carries on (rc 0) after an FMU's fmi2Error: the FMU's logged
message (``-l debug --debugLogging``) is the only sign. So :func:`run_ecos` checks the set name against the SSP
before it runs (and the FMUs' library version), checks Ecos's log line that the set was applied, scans the log
for FMU errors, and checks that the last row is at the stop time. It has Ecos write only the columns asked for
(a CSV configuration): Ecos's default CSV of every variable costs more than the simulation.
"""
from __future__ import annotations

import csv
import os
import stat
import subprocess
from pathlib import Path

import numpy as np

__all__ = ["ecos_executable", "run_ecos", "EcosError"]


class EcosError(RuntimeError):
    """Ecos failed, or an FMU reported an error inside it."""


def ecos_executable() -> Path:
    """Path of the ``ecos`` binary shipped by ecospy (made executable); raises ImportError without ecospy."""
    import ecospy

    exe = Path(ecospy.__file__).parent / "binaries" / "ecos"
    if not exe.exists():
        raise FileNotFoundError(f"ecospy has no binary at {exe}")
    for f in exe.parent.iterdir():
        if f.is_file() and not os.access(f, os.X_OK) and f.suffix not in (".dll", ".txt"):
            try:
                f.chmod(f.stat().st_mode | stat.S_IXUSR | stat.S_IXGRP | stat.S_IXOTH)
            except OSError:
                pass
    return exe


def _csv_config(columns: list[tuple[str, str]]) -> str:
    ns = "http://github.com/Ecos-platform/libecos/resources/schema/CsvConfig"
    by_component: dict[str, list[str]] = {}
    for comp, var in columns:
        by_component.setdefault(comp, []).append(var)
    body = "".join(f'<ecos:component name="{c}">' + "".join(f'<ecos:variable name="{v}"/>' for v in names)
                   + "</ecos:component>" for c, names in by_component.items())
    return (f'<?xml version="1.0" encoding="UTF-8"?>\n<ecos:CsvConfig xmlns:ecos="{ns}"><ecos:components>{body}'
            "</ecos:components></ecos:CsvConfig>\n")


def run_ecos(ssp: str | os.PathLike, parameter_set: str | None = None, stop_time: float | None = None,
             step: float = 0.01, workdir: str | os.PathLike = ".", timeout: float = 900.0, log: list[str] | None = None,
             columns: list[tuple[str, str]] | None = None, apply_set: bool = True) -> dict[str, np.ndarray]:
    """Run ``ecos simulate`` on ``ssp`` with a parameter set; returns {"component::variable": array} and "time",
    plus "wall_time" (Ecos's process, loading included [s]) as a 0-d array.

    ``parameter_set``: the set to apply (``--parameterSet``; None: the SSP's only one). ``stop_time`` [s]: default
    the experiment's duration. ``columns``: the (component, variable) pairs Ecos writes to its CSV (default: the
    fmpy master's columns, the elevator's outputs and inputs; "all": every variable, Ecos's own default, which
    costs about 0.7 ms a step: see docs/cosimulation.md). Runs in ``workdir`` (Ecos writes its CSV and extracts
    the FMUs there: TMPDIR is set to it). Raises SSPError before running for a set the SSP does not hold (listing
    the known names) or FMUs of another library version; :class:`EcosError` with Ecos's output if it fails, if it
    did not apply the set, if its last row is not at ``stop_time``, or if an FMU logged an fmi2Error. ``log``: a
    list that receives Ecos's debug log lines (with the FMUs' messages). ``apply_set=False`` runs Ecos without
    ``--parameterSet`` (it applies none: the FMUs' start values, which in this project's SSPs are the set's).
    """
    import time

    from ..solver import COLUMNS
    from .ssp import check_library_version, check_parameter_set

    parameter_set = check_parameter_set(ssp, parameter_set)
    check_library_version(ssp)
    if stop_time is None:
        from ..experiments import experiment

        stop_time = experiment(parameter_set).duration
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    if stop_time / step < 10:
        raise ValueError("Ecos needs at least 10 communication steps (it divides by steps/10)")
    # Ecos's last row can fall one step short of --stopTime (its time is a running sum): ask for half a step more
    # and keep the rows up to stop_time
    cmd = [str(ecos_executable()), "simulate", "--path", str(Path(ssp).resolve()), "--stepSize", repr(step),
           "--stopTime", repr(stop_time + 0.5 * step), "-l", "debug", "--debugLogging"]
    if apply_set:
        cmd += ["--parameterSet", parameter_set]
    if columns != "all":
        if columns is None:
            columns = [("elevator", c) for c in COLUMNS[1:]]
        (workdir / "csv_config.xml").write_text(_csv_config(columns))
        cmd += ["--csvConfig", str((workdir / "csv_config.xml").resolve())]
    env = {**os.environ, "TMPDIR": str(workdir.resolve())}
    start = time.perf_counter()
    r = subprocess.run(cmd, cwd=workdir, env=env, capture_output=True, text=True, timeout=timeout)
    wall = time.perf_counter() - start
    text = r.stdout + r.stderr
    if log is not None:
        log.extend(text.splitlines())
    if r.returncode != 0:
        raise EcosError(f"ecos exited with {r.returncode}:\n{text[-3000:]}")
    if apply_set and f"Parameterset '{parameter_set}' applied" not in text:
        raise EcosError(f"Ecos did not apply the parameter set {parameter_set!r}:\n{text[-3000:]}")
    errors = [line for line in text.splitlines() if "fmi2Error" in line or "fmi2Fatal" in line]
    if errors:
        raise EcosError("an FMU reported an error in Ecos:\n" + "\n".join(errors[:5]))
    path = workdir / f"{Path(ssp).stem}.csv"
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh, skipinitialspace=True))
    header = [h.split("[")[0].strip() for h in rows[0]]
    data = np.array(rows[1:], dtype=float)
    t = data[:, header.index("time")]
    keep = t <= stop_time + 1e-6 * step
    data = data[keep]
    if not abs(data[-1, header.index("time")] - stop_time) <= 1e-6 * step:
        raise EcosError(f"Ecos's last row is at t = {data[-1, header.index('time')]:.9g} s, not at the stop time "
                        f"{stop_time:.9g} s")
    out = {name: data[:, i] for i, name in enumerate(header)}
    out["wall_time"] = np.array(wall)
    return out
