"""Cost of the three-FMU co-simulation against the monolithic run, side by side, and the FMU load time.

    python benchmarks/bench_cosim.py [--fmu-dir build/fmu] [--duration 120] [--step 0.01]

Prints, for ``stationary-bottom`` (warm, best of 3 each):

- the monolithic ``elevator_sway.simulate`` wall time and real-time factor,
- the same experiment co-simulated through fmpy with BuildingSway, ElevatorDrive and ElevatorRopeCarRail at a
  fixed communication step, its wall time, real-time factor and the ratio to the monolithic run (target: at
  most 1.5x; printed, never asserted),
- where the co-simulation's time goes: the elevator component alone (the same stepping, no FMI), and per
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
from elevator_sway.fmu.components import ELEVATOR_OUTPUTS, ElevatorComponent
from elevator_sway.fmu.master import FMUInstance, cosimulate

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
    t_mono, mono = best(lambda: es.simulate(name, duration=T, progress=False))
    t_co, co = best(lambda: cosimulate(name, duration=T, step=h, fmu_dir=fmu_dir, progress=False))
    print(f"\nmonolithic simulate():        {t_mono:7.3f} s wall, real-time factor {T / t_mono:6.0f}")
    print(f"co-simulation (3 FMUs, fmpy): {t_co:7.3f} s wall, real-time factor {T / t_co:6.0f}, "
          f"ratio {t_co / t_mono:.2f}x (target <= 1.5x)")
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
    print(f"\nelevator component alone (no FMI): {t_comp:7.3f} s = {1e6 * t_comp / n:5.0f} us per step "
          f"(monolithic: {1e6 * t_mono / n:5.0f} us per {1e3 * h:g} ms)")
    parts = {"BuildingSway doStep": 0.0, "ElevatorDrive doStep": 0.0, "ElevatorRopeCarRail doStep": 0.0,
             "exchange (get/set)": 0.0}
    with FMUInstance(fmu_dir / "BuildingSway.fmu", "b") as b, FMUInstance(fmu_dir / "ElevatorDrive.fmu", "d") as d, \
            FMUInstance(fmu_dir / "ElevatorRopeCarRail.fmu", "e") as e:
        b.initialise(0.0)
        d.initialise(0.0, {"parked": True})
        e.initialise(0.0)
        rb, rd = b.reader(("y_roof", "v_roof")), d.reader(("l", "v", "a"))
        re_, w = e.reader(tuple(ELEVATOR_OUTPUTS)), e.writer(("building.y_roof", "building.v_roof", "drive.l",
                                                                 "drive.v", "drive.a"))
        u = np.concatenate([rb(), rd()])
        for k in range(n):
            t = k * h
            c0 = time.perf_counter()
            w(u)
            c1 = time.perf_counter()
            b.do_step(t, h)
            c2 = time.perf_counter()
            d.do_step(t, h)
            c3 = time.perf_counter()
            e.do_step(t, h)
            c4 = time.perf_counter()
            u = np.concatenate([rb(), rd()])
            re_()
            c5 = time.perf_counter()
            parts["exchange (get/set)"] += (c1 - c0) + (c5 - c4)
            parts["BuildingSway doStep"] += c2 - c1
            parts["ElevatorDrive doStep"] += c3 - c2
            parts["ElevatorRopeCarRail doStep"] += c4 - c3
    print("per communication step:")
    for k, v in parts.items():
        print(f"  {k:<28} {1e6 * v / n:6.0f} us")

    with tempfile.TemporaryDirectory() as cache:
        cold, where = load_time(fmu_dir / "ElevatorRopeCarRail.fmu", Path(cache))
        warm = [load_time(fmu_dir / "ElevatorRopeCarRail.fmu", Path(cache))[0] for _ in range(3)]
    print(f"\nElevatorRopeCarRail load to first step in a fresh process: cold {cold:.2f} s (numba compiles once per "
          f"user and library version), warm {min(warm):.2f} / {max(warm):.2f} s best / worst of 3 (target < 2 s)")
    print(f"  the library loaded from {where}")
    return 0 if math.isfinite(t_co) else 1


if __name__ == "__main__":
    sys.exit(main())
