"""How long a warm ``elevator-sway run stationary-bottom`` takes end to end, and where the time goes.

1. The whole command, as a user types it, started ``--runs`` times in a new process after one untimed run that
   loads the numba cache: wall and CPU (user + system of the child) seconds, min / median / max. The median is
   the figure to quote; CPU time is what the command itself costs, wall time what the user waits on a machine
   that other work shares.
   Beside it, in turn with it, two floors: the one numba sets, a new Python process that imports numpy and numba
   and calls one trivial cached kernel (numba's start-up: its import, its typing and lowering registries on the
   first dispatch, and ``numba.np.arraymath``'s import of ``scipy.linalg``), which no command that runs a numba
   kernel in a new process can beat; and the one of Python with numpy alone (``import numpy, ctypes``), which
   is what a command whose kernels were loaded as plain shared libraries through ctypes could reach at best.
2. The same steps in one process, each timed by its CPU time: the imports (numpy, numba, the package), numba's
   start-up on the first call of a (trivial, cached) kernel, the simulation (the cached kernels' loading
   included), the CSV, the converging impact measures of the summary, and the PNG as the command draws it
   (Pillow, :mod:`elevator_sway.quickplot`); and, for comparison, the PNG drawn by matplotlib (``--plot full``,
   its import included), in a process of its own.

The command and the stages run with Python's bytecode cache written and read as in a normal installation (the
variable ``PYTHONDONTWRITEBYTECODE`` is dropped for them): without ``.pyc`` files every run would also compile
the package's sources (about 0.06 s CPU more).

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
    floor = [sys.executable, "-c", "import numpy, floor_kernel; floor_kernel.one(1.0)"]
    python_floor = [sys.executable, "-c", "import numpy, ctypes"]
    env = _env(out)
    subprocess.run(cmd, check=True, capture_output=True, env=env)  # untimed: loads (or compiles) the kernels
    subprocess.run(floor, check=True, capture_output=True, env=env, cwd=out)
    times = {"command": ([], []), "numba floor": ([], []), "numpy floor": ([], [])}
    for _ in range(runs):
        for name, what in (("command", cmd), ("numba floor", floor), ("numpy floor", python_floor)):
            wall, cpu = _timed(what, env=env, cwd=out)
            times[name][0].append(wall)
            times[name][1].append(cpu)
    return times


def _env(out: Path) -> dict:
    """The environment of the timed processes: ``out`` (the floor's kernel) on the path, the bytecode cache on."""
    (out / "floor_kernel.py").write_text(_FLOOR_KERNEL)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(out)] + [p for p in os.environ.get("PYTHONPATH", "")
                                                                      .split(os.pathsep) if p]))
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    return env


_STAGES = r'''
import sys, time
c = time.process_time
out, experiment = sys.argv[1], sys.argv[2]
t = [c()]
import numpy; t.append(c())
import numba; t.append(c())
import elevator_sway as es; from elevator_sway import cli, measures, quickplot; t.append(c())
import floor_kernel; floor_kernel.one(1.0); t.append(c())
r = es.simulate(experiment, progress=False); t.append(c())
r.save_csv(out + "/stages.csv"); t.append(c())
measures.impact_measures(r); t.append(c())
quickplot.write_png(r, out + "/stages.png"); t.append(c())
print(" ".join(f"{b - a:.3f}" for a, b in zip(t, t[1:])), f"{r.wall_time:.3f}")
'''
STAGE_NAMES = ("import numpy", "import numba", "import elevator_sway", "numba's first dispatch", "simulate",
               "write the CSV", "impact measures", "plot the PNG (Pillow)")
_FULL_PLOT = r'''
import sys, time
c = time.process_time
import elevator_sway as es
r = es.simulate(sys.argv[2], progress=False)
t = c(); r.plot(sys.argv[1] + "/full.png"); print(f"{c() - t:.3f}")
'''


def stages(experiment: str, runs: int, out: Path) -> list[list[float]]:
    """Per-stage CPU seconds (then the matplotlib PNG's CPU seconds, and the solver's own wall time last) of
    ``runs`` warm runs in new processes."""
    rows = []
    env = _env(out)
    for _ in range(runs):
        p = subprocess.run([sys.executable, "-c", _STAGES, str(out), experiment], check=True, capture_output=True,
                           text=True, env=env)
        full = subprocess.run([sys.executable, "-c", _FULL_PLOT, str(out), experiment], check=True,
                              capture_output=True, text=True, env=env)
        row = [float(x) for x in p.stdout.split()]
        rows.append(row[:-1] + [float(full.stdout)] + row[-1:])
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
        print(f"\nwhole command ({args.runs} runs, in turn with the floors)     min     median     max")
        for what, (walls, cpus) in times.items():
            for name, xs in (("wall [s]", walls), ("CPU [s]", cpus)):
                print(f"  {what + ' ' + name:<42} {min(xs):8.3f} {statistics.median(xs):8.3f} {max(xs):8.3f}")
        walls, cpus = times["command"]
        print(f"  target: <= {TARGET:g} s wall; median wall {statistics.median(walls):.2f} s, CPU "
              f"{statistics.median(cpus):.2f} s; the numba floor alone {statistics.median(times['numba floor'][0]):.2f}"
              f" s wall, numpy alone {statistics.median(times['numpy floor'][0]):.2f} s wall")
        rows = stages(args.experiment, args.runs, out)
        print(f"\nstages in one process, CPU seconds, median of {args.runs}")
        for k, name in enumerate(STAGE_NAMES):
            print(f"  {name:<26} {statistics.median(r[k] for r in rows):8.3f}")
        print(f"  {'sum':<26} {statistics.median(sum(r[:-2]) for r in rows):8.3f}")
        print(f"  {'(plot the PNG, matplotlib)':<26} {statistics.median(r[-2] for r in rows):8.3f}   "
              "(--plot full; not in the sum)")
        print(f"  ('simulate' holds loading the cached kernels, the rail model and the solver's loop; the run took "
              f"{statistics.median(r[-1] for r in rows):.3f} s wall by its own clock: on a loaded machine wall time "
              "exceeds CPU time)")
    print(f"load average {os.getloadavg()[0]:.2f} at the end")
    return 0


if __name__ == "__main__":
    sys.exit(main())
