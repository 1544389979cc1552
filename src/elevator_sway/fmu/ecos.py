"""Run the SSP in Ecos, the independent C++ co-simulation engine (PyPI ``ecospy``), from Python or a shell.

Recipe (also in the README): ``apt-get install libtbb12``; ``pip install ecospy``; the wheel ships its
``ecos`` binary without the executable bit, which :func:`ecos_executable` sets. Ecos is a C++ host, so the
FMUs' shim loads libpython itself (no LD_PRELOAD needed). Ecos needs ``--stopTime`` (it ignores the SSD's
default experiment) and at least 10 steps, writes ``<ssp stem>.csv`` into its working folder with 6 decimals,
and carries on (rc 0) after an FMU's fmi2Error: the FMU's logged message (``-l debug --debugLogging``) is
the only sign, so :func:`run_ecos` scans the log for it.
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


def run_ecos(ssp: str | os.PathLike, parameter_set: str, stop_time: float, step: float = 0.01,
             workdir: str | os.PathLike = ".", timeout: float = 900.0, log: list[str] | None = None
             ) -> dict[str, np.ndarray]:
    """Run ``ecos simulate`` on ``ssp`` with a parameter set; returns {"component::variable": array} and "time".

    Runs in ``workdir`` (Ecos writes its CSV and extracts the FMUs there: TMPDIR is set to it). Raises
    :class:`EcosError` with Ecos's output if it fails or if an FMU logged an fmi2Error. ``log``: a list that
    receives Ecos's debug log lines (with the FMUs' messages).
    """
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    if stop_time / step < 10:
        raise ValueError("Ecos needs at least 10 communication steps (it divides by steps/10)")
    cmd = [str(ecos_executable()), "simulate", "--path", str(Path(ssp).resolve()), "--stepSize", repr(step),
           "--stopTime", repr(stop_time), "--parameterSet", parameter_set, "-l", "debug", "--debugLogging"]
    env = {**os.environ, "TMPDIR": str(workdir.resolve())}
    r = subprocess.run(cmd, cwd=workdir, env=env, capture_output=True, text=True, timeout=timeout)
    text = r.stdout + r.stderr
    if log is not None:
        log.extend(text.splitlines())
    if r.returncode != 0:
        raise EcosError(f"ecos exited with {r.returncode}:\n{text[-3000:]}")
    if f"Parameterset '{parameter_set}' applied" not in text:
        raise EcosError(f"Ecos did not apply the parameter set {parameter_set!r}:\n{text[-3000:]}")
    errors = [line for line in text.splitlines() if "fmi2Error" in line or "fmi2Fatal" in line]
    if errors:
        raise EcosError("an FMU reported an error in Ecos:\n" + "\n".join(errors[:5]))
    path = workdir / f"{Path(ssp).stem}.csv"
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh, skipinitialspace=True))
    header = [h.split("[")[0].strip() for h in rows[0]]
    data = np.array(rows[1:], dtype=float)
    return {name: data[:, i] for i, name in enumerate(header)}
