"""The native FMUs against the pythonfmu FMUs' compiled fast path and the library, side by side, and load times.

    python benchmarks/bench_native.py [--native-dir build/fmu-native] [--fmu-dir build/fmu] [--duration 120]
                                      [--scenario stationary-bottom] [--repeats 5] [--no-load]

Prints, for ``--scenario`` (default ``stationary-bottom``; ``up-5`` with ``--duration 46``) at a 10 ms
communication step (warm; the three timed alternately, best of ``--repeats``):

- the library's monolithic ``elevator_sway.simulate`` (5 ms output, its default),
- the co-simulation of the three native FMUs through the fmpy master (:class:`elevator_sway.fmu.master.Cosimulation`,
  loading the FMUs included), its real-time factor and the ratios to the other two,
- the same co-simulation of the pythonfmu FMUs (their C shim's compiled fast path), and whether the native and
  the pythonfmu co-simulations are bit-identical;

then the time from loading ElevatorRopeCarRail to the end of its first doStep in a fresh Python process
(fmpy imported before the clock starts; the FMU's extraction timed apart), native and pythonfmu (warm numba
cache), best of ``--repeats``. Build both first: ``python build_fmu.py`` and ``python build_fmu.py --native``.
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

import elevator_sway as es
from elevator_sway.fmu.master import Cosimulation

ROOT = Path(__file__).resolve().parent.parent

_LOAD = r"""
import sys, time
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
path = sys.argv[1]
t0 = time.perf_counter()
md = read_model_description(path)
d = extract(path)
t1 = time.perf_counter()
fmu = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier, instanceName="x")
fmu.instantiate()
fmu.setupExperiment(startTime=0.0)
fmu.enterInitializationMode()
fmu.exitInitializationMode()
fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.01)
t2 = time.perf_counter()
print(t1 - t0, t2 - t1)
"""


def cosim(folder: Path, steps: int, scenario: str = "stationary-bottom") -> np.ndarray:
    with Cosimulation(scenario, fmu_dir=folder) as c:
        return c.advance(steps)


def load_time(fmu: Path) -> tuple[float, float]:
    r = subprocess.run([sys.executable, "-c", _LOAD, str(fmu)], capture_output=True, text=True, check=True)
    extract, run = (float(x) for x in r.stdout.split()[-2:])
    return extract, run


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--native-dir", default=str(ROOT / "build" / "fmu-native"))
    parser.add_argument("--fmu-dir", default=str(ROOT / "build" / "fmu"))
    parser.add_argument("--duration", type=float, default=120.0, help="simulated time [s]")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--scenario", default="stationary-bottom")
    parser.add_argument("--no-load", action="store_true", help="skip the load times")
    args = parser.parse_args(argv)
    sc = args.scenario
    native, python = Path(args.native_dir), Path(args.fmu_dir)
    steps = int(round(args.duration / 0.01))
    cosim(native, 10, sc), cosim(python, 10, sc), es.simulate(sc, duration=0.1)  # warm up
    times: dict[str, list[float]] = {"library": [], "native": [], "pythonfmu": []}
    rows = {}
    for _ in range(args.repeats):
        for name, fn in (("library", lambda: es.simulate(sc, duration=args.duration)),
                         ("native", lambda: cosim(native, steps, sc)), ("pythonfmu", lambda: cosim(python, steps, sc))):
            t0 = time.perf_counter()
            rows[name] = fn()
            times[name].append(time.perf_counter() - t0)
    best = {k: min(v) for k, v in times.items()}
    print(f"{sc}, {args.duration:g} s, 10 ms communication step, best of {args.repeats} (alternating):")
    for name, label in (("library", "library simulate (monolithic, 5 ms output)"),
                        ("native", "native FMUs, fmpy master"), ("pythonfmu", "pythonfmu FMUs (fast path), fmpy master")):
        print(f"  {label:42s} {best[name]:7.3f} s  (RTF {args.duration / best[name]:6.0f}; all runs "
              f"{min(times[name]):.3f}-{max(times[name]):.3f} s)")
    print(f"  native / pythonfmu = {best['native'] / best['pythonfmu']:.2f}x, "
          f"native / library = {best['native'] / best['library']:.2f}x")
    same = np.array_equal(rows["native"], rows["pythonfmu"])
    if same:
        print("  native and pythonfmu co-simulations: bit-identical")
    else:
        scale = np.maximum(np.abs(rows["pythonfmu"]).max(axis=0), 1e-300)
        rel = float((np.abs(rows["native"] - rows["pythonfmu"]).max(axis=0) / scale).max())
        print(f"  native and pythonfmu co-simulations differ: {rel:.3g} relative to each column's peak")
    if args.no_load:
        return 0
    print(f"load of ElevatorRopeCarRail to the end of its first doStep, fresh process, best of {args.repeats}:")
    for label, folder in (("native", native), ("pythonfmu (warm numba cache)", python)):
        runs = [load_time(folder / "ElevatorRopeCarRail.fmu") for _ in range(args.repeats)]
        print(f"  {label:30s} {1e3 * min(r[1] for r in runs):8.1f} ms  (extracting the FMU: "
              f"{1e3 * min(r[0] for r in runs):.1f} ms more)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
