"""How long a warm ``elevator-sway run stationary-bottom`` takes end to end, and where the time goes.

1. The whole command, as a user types it, started ``--runs`` times in a new process after one untimed run that
   loads the numba cache: wall and CPU (user + system of the child) seconds, min / median / max. The median is
   the figure to quote; CPU time is what the command itself costs, wall time what the user waits on a machine
   that other work shares.
   Beside it, in turn with it, the floor that numba sets: a new Python process that imports numpy and numba and
   calls one trivial cached kernel (numba's start-up: its import, its typing and lowering registries on the
   first dispatch, and ``numba.np.arraymath``'s import of ``scipy.linalg``). No command that runs a numba
   kernel in a new process can be faster than that.
2. The same steps in one process, each timed by its CPU time: the imports (numpy, numba, the package), the
   simulation (numba's own start-up in a new process and the cached kernels' loading included), the CSV, the
   converging impact measures of the summary, and the PNG (matplotlib's import included).

    python benchmarks/bench_cli.py [--runs N] [--experiment NAME]

The target (issue 14) is <= 1.0 s warm end to end; it is printed, never asserted. For whole-command timings
with pairing against another command, ``farm-bench`` (if installed) does the same from outside.
"""
from __future__ import annotations

import argparse
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TARGET = 1.0  # [s] warm, end to end


def _command() -> list[str]:
    exe = shutil.which("elevator-sway")
    return [exe] if exe else [sys.executable, "-m", "elevator_sway.cli"]


_FLOOR_KERNEL = """from numba import njit


@njit(cache=True)
def one(x):
    return x + 1.0
"""


def _timed(cmd: list[str], **kw) -> tuple[float, float]:
    """(wall, CPU) seconds of one run of ``cmd`` in a new process (CPU: user + system of the child)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True, **kw)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime


def whole_command(experiment: str, runs: int, out: Path) -> dict[str, tuple[list[float], list[float]]]:
    """Wall and CPU seconds of ``runs`` warm runs of the command and of the numba floor, in turn, each in a new
    process: {"command": (walls, cpus), "numba floor": (walls, cpus)}."""
    cmd = _command() + ["run", experiment, "--out", str(out), "--quiet"]
    (out / "floor_kernel.py").write_text(_FLOOR_KERNEL)
    floor = [sys.executable, "-c", "import numpy, floor_kernel; floor_kernel.one(1.0)"]
    env = dict(os.environ, PYTHONPATH=str(out))
    subprocess.run(cmd, check=True, capture_output=True)  # untimed: loads (or compiles) the kernels
    subprocess.run(floor, check=True, capture_output=True, env=env, cwd=out)
    times = {"command": ([], []), "numba floor": ([], [])}
    for _ in range(runs):
        for name, kw in (("command", {}), ("numba floor", {"env": env, "cwd": out})):
            wall, cpu = _timed(cmd if name == "command" else floor, **kw)
            times[name][0].append(wall)
            times[name][1].append(cpu)
    return times


_STAGES = r'''
import sys, time
c = time.process_time
out, experiment = sys.argv[1], sys.argv[2]
t = [c()]
import numpy; t.append(c())
import numba; t.append(c())
import elevator_sway as es; from elevator_sway import cli, measures; t.append(c())
r = es.simulate(experiment, progress=False); t.append(c())
r.save_csv(out + "/stages.csv"); t.append(c())
measures.impact_measures(r); t.append(c())
r.plot(out + "/stages.png"); t.append(c())
print(" ".join(f"{b - a:.3f}" for a, b in zip(t, t[1:])), f"{r.wall_time:.3f}")
'''
STAGE_NAMES = ("import numpy", "import numba", "import elevator_sway", "simulate", "write the CSV",
               "impact measures", "plot the PNG")


def stages(experiment: str, runs: int, out: Path) -> list[list[float]]:
    """Per-stage CPU seconds (and the solver's own wall time last) of ``runs`` warm runs in new processes."""
    rows = []
    for _ in range(runs):
        p = subprocess.run([sys.executable, "-c", _STAGES, str(out), experiment], check=True, capture_output=True,
                           text=True)
        rows.append([float(x) for x in p.stdout.split()])
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=5, help="timed runs (default 5)")
    ap.add_argument("--experiment", default="stationary-bottom")
    args = ap.parse_args()
    load = os.getloadavg()
    print(f"elevator-sway run {args.experiment}, warm; {os.cpu_count()} cores, load average {load[0]:.2f} "
          f"{load[1]:.2f} {load[2]:.2f} at the start")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        times = whole_command(args.experiment, args.runs, out)
        print(f"\nwhole command ({args.runs} runs, in turn with the floor)      min     median     max")
        for what, (walls, cpus) in times.items():
            for name, xs in (("wall [s]", walls), ("CPU [s]", cpus)):
                print(f"  {what + ' ' + name:<42} {min(xs):8.3f} {statistics.median(xs):8.3f} {max(xs):8.3f}")
        walls, cpus = times["command"]
        print(f"  target: <= {TARGET:g} s wall; median wall {statistics.median(walls):.2f} s, CPU "
              f"{statistics.median(cpus):.2f} s; the numba floor alone {statistics.median(times['numba floor'][0]):.2f}"
              " s wall")
        rows = stages(args.experiment, args.runs, out)
        print(f"\nstages in one process, CPU seconds, median of {args.runs}")
        for k, name in enumerate(STAGE_NAMES):
            print(f"  {name:<26} {statistics.median(r[k] for r in rows):8.3f}")
        print(f"  {'sum':<26} {statistics.median(sum(r[:-1]) for r in rows):8.3f}")
        print(f"  ('simulate' holds numba's start-up in a new process, loading the cached kernels and the solver's "
              f"loop, which took {statistics.median(r[-1] for r in rows):.3f} s wall: on a loaded machine wall time "
              "exceeds CPU time)")
    print(f"load average {os.getloadavg()[0]:.2f} at the end")
    return 0


if __name__ == "__main__":
    sys.exit(main())
