"""Cost of the three-FMU co-simulation against the monolithic run, side by side, and the FMU load time.

    python benchmarks/bench_cosim.py [--fmu-dir build/fmu] [--duration 120] [--step 0.01]

Prints, for ``stationary-bottom`` (warm; best of 6 runs taken alternately for the monolithic run and the
co-simulation, best of 3 for the rest):

- the monolithic ``elevator_sway.simulate`` wall time and real-time factor,
- the same experiment co-simulated through fmpy with BuildingSway, ElevatorDrive and ElevatorRopeCarRail at a
  fixed communication step, its wall time (loading the FMUs included), real-time factor and the ratio to the
  monolithic run (target: at most 1.5x; printed, never asserted); and the same with the FMUs' compiled fast
  path switched off (every FMI call through Python), and whether the two are bit-identical,
- where the co-simulation's time goes: the elevator component alone (stepped from Python, no FMI), and per
  communication step the cost of each FMU's doStep and of the variable exchange,
- the time from loading an FMU to its first step in a fresh Python process that has not imported
  elevator_sway (so the FMU's own copy of the library loads), cold (empty numba cache, once) and warm
  (target: under 2 s).

Build the FMUs first: ``python build_fmu.py``.
"""
from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import elevator_sway as es
from elevator_sway.fmu.components import ElevatorComponent
from elevator_sway.fmu.master import Cosimulation, cosimulate

REPEATS = 3
ROOT = Path(__file__).resolve().parent.parent

_LOAD_SCRIPT = r"""
import sys, time
t0 = time.perf_counter()
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
path = sys.argv[1]
md = read_model_description(path)
d = extract(path)
fmu = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier, instanceName="x")
fmu.instantiate()
fmu.setupExperiment(startTime=0.0)
fmu.enterInitializationMode()
fmu.exitInitializationMode()
fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.01)
print(time.perf_counter() - t0, "elevator_sway" in sys.modules and sys.modules["elevator_sway"].__file__)
fmu.terminate()
fmu.freeInstance()
"""


def best(fn, repeats=REPEATS):
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def interleaved(*fns, repeats=2 * REPEATS):
    """Time the functions alternately ``repeats`` times; returns (best time, its result) for each."""
    times: list[list] = [[] for _ in fns]
    results = [None] * len(fns)
    for _ in range(repeats):
        for i, fn in enumerate(fns):
            t0 = time.perf_counter()
            results[i] = fn()
            times[i].append(time.perf_counter() - t0)
    return [(min(t), r) for t, r in zip(times, results)]


def load_time(fmu: Path, cache: Path) -> tuple[float, str]:
    env = {**os.environ, "ELEVATOR_SWAY_FMU_CACHE": str(cache)}
    r = subprocess.run([sys.executable, "-c", _LOAD_SCRIPT, str(fmu)], capture_output=True, text=True, env=env,
                       timeout=600)
    if r.returncode != 0:
        raise RuntimeError(r.stderr[-2000:])
    t, where = r.stdout.split()[:2]
    return float(t), where


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--fmu-dir", default=str(ROOT / "build" / "fmu"))
    ap.add_argument("--duration", type=float, default=120.0)
    ap.add_argument("--step", type=float, default=0.01)
    args = ap.parse_args()
    fmu_dir = Path(args.fmu_dir)
    name, T, h = "stationary-bottom", args.duration, args.step
    print(f"elevator-sway {es.__version__}, Python {sys.version.split()[0]}, {os.cpu_count()} cores; "
          f"{name}, {T:g} s simulated, communication step {h:g} s")

    es.simulate(name, duration=1.0, progress=False)
    cosimulate(name, duration=1.0, step=h, fmu_dir=fmu_dir, progress=False)
    # interleaved, so that a burst of load on the shared machine hits both alike; best of each
    # the monolithic run as a user runs it (5 ms output) and with the co-simulation's output spacing
    same_rows = es.Parameters(output_interval=h)
    (t_mono, mono), (t_mono_h, _), (t_co, co) = interleaved(
        lambda: es.simulate(name, duration=T, progress=False),
        lambda: es.simulate(name, same_rows, duration=T, progress=False),
        lambda: cosimulate(name, duration=T, step=h, fmu_dir=fmu_dir, progress=False))
    os.environ["ELEVATOR_SWAY_FMU_FASTPATH"] = "0"
    t_slow, slow = best(lambda: cosimulate(name, duration=T, step=h, fmu_dir=fmu_dir, progress=False))
    del os.environ["ELEVATOR_SWAY_FMU_FASTPATH"]
    t_setup, _ = best(lambda: Cosimulation(name, step=h, fmu_dir=fmu_dir).close())
    print(f"\nmonolithic simulate():        {t_mono:7.3f} s wall, real-time factor {T / t_mono:6.0f}")
    print(f"  with output every {h:g} s, as the co-simulation records: {t_mono_h:.3f} s")
    print(f"co-simulation (3 FMUs, fmpy): {t_co:7.3f} s wall, real-time factor {T / t_co:6.0f}, "
          f"ratio {t_co / t_mono:.2f}x (target <= 1.5x); {t_co / t_mono_h:.2f}x against the same output spacing")
    print(f"  of which loading and initialising the three FMUs: {t_setup:.3f} s")
    print(f"  the same without the compiled fast path (ELEVATOR_SWAY_FMU_FASTPATH=0, every call through Python): "
          f"{t_slow:.3f} s, ratio {t_slow / t_mono:.2f}x")
    same = all(np.array_equal(co[c], slow[c]) for c in co.columns)
    print(f"  fast path and Python path bit-identical: {same}")
    peak_m, peak_c = np.abs(mono["rope.y_mid"]).max(), np.abs(co["rope.y_mid"]).max()
    print(f"  peak rope midpoint {peak_m:.5f} / {peak_c:.5f} m ({100 * (peak_c / peak_m - 1):+.3f} %)")

    # where the time goes
    p = es.Parameters()
    sc = es.experiment(name, p)
    n = int(round(T / h))
    U = sc.inputs(np.arange(n) * h)

    def component_only():
        el = ElevatorComponent(p, U[0])
        for k in range(n):
            el.step(k * h, h, U[k])

    t_comp, _ = best(component_only)
    print(f"\nelevator component alone, stepped from Python (no FMI): {t_comp:7.3f} s = {1e6 * t_comp / n:5.0f} us per "
          f"step (monolithic: {1e6 * t_mono / n:5.0f} us per {1e3 * h:g} ms)")
    parts = {"BuildingSway doStep": 0.0, "ElevatorDrive doStep": 0.0, "ElevatorRopeCarRail doStep": 0.0,
             "exchange (1 set + 3 get)": 0.0}
    with Cosimulation(name, step=h, fmu_dir=fmu_dir) as cs:
        b, d, e = (cs.instances[c] for c in ("building", "drive", "elevator"))
        set_e, step_e, get_e = (e.c_function(f) for f in ("fmi2SetReal", "fmi2DoStep", "fmi2GetReal"))
        step_b, get_b = b.c_function("fmi2DoStep"), b.c_function("fmi2GetReal")
        step_d, get_d = d.c_function("fmi2DoStep"), d.c_function("fmi2GetReal")
        ce, cb, cd = e.fmu.component, b.fmu.component, d.fmu.component
        buf = cs.last.copy()  # one row in the master's own layout (Cosimulation._at: byte offsets in a row)
        at = buf.ctypes.data
        vi, vo, vb, vd = cs._vr_arrays[:4]
        at_b, at_in, at_d = cs._at[0], cs._at[1], cs._at[2]
        for k in range(n):
            t = k * h
            c0 = time.perf_counter()
            set_e(ce, vi.ctypes.data, len(vi), at + at_in)
            c1 = time.perf_counter()
            step_b(cb, t, h, 1)
            c2 = time.perf_counter()
            step_d(cd, t, h, 1)
            c3 = time.perf_counter()
            step_e(ce, t, h, 1)
            c4 = time.perf_counter()
            get_e(ce, vo.ctypes.data, len(vo), at)
            get_b(cb, vb.ctypes.data, len(vb), at + at_b)
            get_d(cd, vd.ctypes.data, len(vd), at + at_d)
            c5 = time.perf_counter()
            parts["exchange (1 set + 3 get)"] += (c1 - c0) + (c5 - c4)
            parts["BuildingSway doStep"] += c2 - c1
            parts["ElevatorDrive doStep"] += c3 - c2
            parts["ElevatorRopeCarRail doStep"] += c4 - c3
    print("per communication step, each FMI call timed from Python (ctypes and timer overhead included; the master's "
          "own loop is compiled):")
    for k, v in parts.items():
        print(f"  {k:<28} {1e6 * v / n:6.1f} us")

    with tempfile.TemporaryDirectory() as cache:
        cold, where = load_time(fmu_dir / "ElevatorRopeCarRail.fmu", Path(cache))
        warm = [load_time(fmu_dir / "ElevatorRopeCarRail.fmu", Path(cache))[0] for _ in range(3)]
    print(f"\nElevatorRopeCarRail load to first step in a fresh process: cold {cold:.2f} s (numba compiles once per "
          f"user and library version), warm {min(warm):.2f} / {max(warm):.2f} s best / worst of 3 (target < 2 s)")
    print(f"  the library loaded from {where}")
    return 0 if math.isfinite(t_co) else 1


if __name__ == "__main__":
    sys.exit(main())
