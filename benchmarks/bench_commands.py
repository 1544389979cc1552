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
   ``cosim stationary-bottom``, ``modes --l 167.4`` (and ``--reduce 40``), ``resonance-map``, the
   README's six-case ``sweep`` and ``python build_fmu.py --native``.

``--only setup`` (not in the default set: it installs a virtual environment) runs the README's first
command, the first ``bash`` block of README.md exactly as written, in a clone of its own, from a shell
whose ``PATH`` has no virtual environment and with empty caches (pip's included: the packages come from
pip's configured index, so on a machine without a local wheel store this also times the downloads).

Each line prints wall and CPU seconds (user + system of the command and of every process it waited for).
On a machine shared with other work the wall time exceeds the CPU time; the CPU time is the figure to
compare between runs and machines.

    python benchmarks/bench_commands.py [--only run,build,validate,report,list,cosim,modes,resonance,sweep,native,setup]
"""
from __future__ import annotations

import argparse
import os
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_PARTS = "run,build,validate,report,list,cosim,modes,resonance,sweep,native"


def readme_setup_command(readme: Path) -> str:
    """The README's first ``bash`` block, the command that sets up from nothing and runs the main job."""
    match = re.search(r"```bash\n(.*?)```", readme.read_text(), re.S)
    if match is None:
        raise SystemExit(f"{readme} has no ```bash block")
    return match.group(1).strip()


def without_virtualenv(env: dict) -> dict:
    """``env`` as a new shell on a fresh machine has it: no active virtual environment, no PYTHONPATH."""
    env = dict(env)
    venv = env.pop("VIRTUAL_ENV", None)
    drop = {str(Path(sys.prefix) / "bin")} | ({str(Path(venv) / "bin")} if venv else set())
    env["PATH"] = os.pathsep.join(d for d in env.get("PATH", "").split(os.pathsep) if d.rstrip("/") not in drop)
    env.pop("PYTHONPATH", None)
    env.pop("PYTHONHOME", None)
    return env


def timed(cmd: list[str], env: dict, cwd: Path, show: int = 0) -> tuple[float, float, int]:
    """(wall [s], CPU [s], exit status) of one run of ``cmd``; prints the last ``show`` lines of its output."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    proc = subprocess.run(cmd, env=env, cwd=cwd, capture_output=True, text=True)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime
    for line in proc.stdout.strip().splitlines()[-show:] if show else []:
        print(f"    | {line}")
    if proc.returncode not in (0,):
        print(f"    (exit {proc.returncode}; last output: {(proc.stdout + proc.stderr).strip().splitlines()[-1:]})")
    return wall, cpu, proc.returncode


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", default=DEFAULT_PARTS,
                    help=f"comma-separated parts to time (default {DEFAULT_PARTS}; also: setup)")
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
        if "native" in parts:
            steps += [(f"python build_fmu.py --native ({k})", [sys.executable, "build_fmu.py", "--native", "--out",
                                                              str(tmp / "native")]) for k in ("first", "again")]
        if "setup" in parts:
            fresh = tmp / "setup"
            subprocess.run(["git", "clone", "--quiet", str(ROOT), str(fresh)], check=True)
            command = readme_setup_command(fresh / "README.md")
            setup_env = without_virtualenv(dict(env, XDG_CACHE_HOME=str(tmp / "setup-cache"),
                                                ELEVATOR_SWAY_CACHE=str(tmp / "setup-cache" / "elevator-sway")))
            print(f"  setup: {command}")
            steps += [("README setup + first run (fresh clone)", ["bash", "-c", command], setup_env, fresh, 12)]
        print(f"\n  {'command':<44} {'wall [s]':>9} {'CPU [s]':>9}")
        for name, cmd, *where in steps:
            wall, cpu, rc = timed(cmd, *(where or (env, src)))
            if "untimed" not in name:
                print(f"  {name:<44} {wall:9.1f} {cpu:9.1f}" + ("" if rc == 0 else f"   exit {rc}"), flush=True)
    print(f"load average {os.getloadavg()[0]:.2f} at the end")
    return 0


if __name__ == "__main__":
    sys.exit(main())
