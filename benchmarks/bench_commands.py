"""How long the documented commands take, from a fresh copy of the sources: the figures README.md states.

A new clone of this repository's committed HEAD, with empty numba caches beside its sources and its own
cache folders (``XDG_CACHE_HOME``, ``ELEVATOR_SWAY_CACHE`` in a temporary directory), runs, in the order a
new user meets them:

1. ``elevator-sway run stationary-bottom`` twice: the first run compiles the package's kernels, the second is
   warm (``benchmarks/bench_cli.py`` times the warm run in detail);
2. ``python build_fmu.py`` twice: the first build compiles the FMU kernels, the second is warm;
3. ``elevator-sway validate --fast`` and ``elevator-sway report --quick``, each twice (the first run also
   fills the caches of what they start);
4. the other commands of the README's table, each twice (first, warm): ``experiments``, ``params``,
   ``cosim stationary-bottom``, ``modes --l 167.4`` (and ``--reduce 40``), ``resonance-map`` and the
   README's six-case ``sweep``.

Each line prints wall and CPU seconds (user + system of the command and of every process it waited for).
On a machine shared with other work the wall time exceeds the CPU time; the CPU time is the figure to
compare between runs and machines.

    python benchmarks/bench_commands.py [--only run,build,validate,report,list,cosim,modes,resonance,sweep]
"""
from __future__ import annotations

import argparse
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def timed(cmd: list[str], env: dict, cwd: Path) -> tuple[float, float, int]:
    """(wall [s], CPU [s], exit status) of one run of ``cmd``."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    proc = subprocess.run(cmd, env=env, cwd=cwd, capture_output=True, text=True)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime
    if proc.returncode not in (0,):
        print(f"    (exit {proc.returncode}; last output: {(proc.stdout + proc.stderr).strip().splitlines()[-1:]})")
    return wall, cpu, proc.returncode


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", default="run,build,validate,report,list,cosim,modes,resonance,sweep",
                    help="comma-separated parts to time")
    args = ap.parse_args()
    parts = set(args.only.split(","))
    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True,
                          text=True).stdout.strip()
    load = os.getloadavg()
    print(f"commands of commit {head}, fresh clone and caches; {os.cpu_count()} cores, load average "
          f"{load[0]:.2f} {load[1]:.2f} {load[2]:.2f} at the start")
    exe = shutil.which("elevator-sway")
    cli = [exe] if exe else [sys.executable, "-m", "elevator_sway.cli"]
    with tempfile.TemporaryDirectory(prefix="bench-commands-") as tmp:
        tmp = Path(tmp)
        src = tmp / "src"
        subprocess.run(["git", "clone", "--quiet", str(ROOT), str(src)], check=True)
        env = dict(os.environ, PYTHONPATH=str(src / "src"), XDG_CACHE_HOME=str(tmp / "cache"),
                   ELEVATOR_SWAY_CACHE=str(tmp / "cache" / "elevator-sway"))
        build = tmp / "build"
        steps = []
        if "run" in parts:
            steps += [(f"run stationary-bottom ({k})", cli + ["run", "stationary-bottom", "--out", str(tmp / "run"),
                                                               "--quiet"]) for k in ("first: compiles", "warm")]
        if "build" in parts or "validate" in parts or "cosim" in parts:
            steps += [(f"python build_fmu.py ({k})", [sys.executable, "build_fmu.py", "--out", str(build)])
                      for k in (("first: compiles", "warm") if "build" in parts else ("untimed",))]
        if "validate" in parts:
            steps += [(f"validate --fast ({k})", cli + ["validate", "--fast", "--fmu-dir", str(build / "fmu"), "--out",
                                                         str(tmp / "validate"), "--quiet"]) for k in ("first", "again")]
        if "report" in parts:
            steps += [(f"report --quick ({k})", cli + ["report", "--quick", "--out", str(tmp / "report")])
                      for k in ("first", "again")]
        if "list" in parts:
            steps += [(f"{c} ({k})", cli + [c]) for c in ("experiments", "params") for k in ("first", "warm")]
        if "cosim" in parts:
            steps += [(f"cosim stationary-bottom ({k})", cli + ["cosim", "stationary-bottom", "--fmu-dir",
                                                                str(build / "fmu"), "--out", str(tmp / "cosim"),
                                                                "--quiet"]) for k in ("first", "warm")]
        if "modes" in parts:
            steps += [(f"modes --l 167.4{extra} ({k})", cli + ["modes", "--l", "167.4"] + extra.split())
                      for extra in ("", " --reduce 40") for k in ("first", "warm")]
        if "resonance" in parts:
            steps += [(f"resonance-map ({k})", cli + ["resonance-map", "--out", str(tmp / "map")])
                      for k in ("first", "warm")]
        if "sweep" in parts:
            steps += [(f"sweep up-5, 6 cases ({k})", cli + ["sweep", "up-5", "--grid", "v_max=5:6:0.5", "--grid",
                                                            "direction=up,down", "--out", str(tmp / f"sweep-{k}"),
                                                            "--quiet"]) for k in ("first", "warm")]
        print(f"\n  {'command':<44} {'wall [s]':>9} {'CPU [s]':>9}")
        for name, cmd in steps:
            wall, cpu, rc = timed(cmd, env, src)
            if "untimed" not in name:
                print(f"  {name:<44} {wall:9.1f} {cpu:9.1f}" + ("" if rc == 0 else f"   exit {rc}"), flush=True)
    print(f"load average {os.getloadavg()[0]:.2f} at the end")
    return 0


if __name__ == "__main__":
    sys.exit(main())
