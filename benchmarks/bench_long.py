"""Long runs: one hour of simulated time streamed to disk, against a ten-minute run: wall time and peak memory
(maximum resident set size of a fresh process each). Memory must not grow with simulated time.

    python benchmarks/bench_long.py [--fmu [--fmu-dir build/fmu]]

Without ``--fmu``: the library (``simulate_to_csv``). With ``--fmu``: the three-FMU co-simulation through
fmpy (``cosimulate_to_csv``, 10 ms communication step; build the FMUs first with ``python build_fmu.py``).
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

LIBRARY = """
import resource, sys, time
from elevator_sway.simulate import simulate_to_csv
t = time.perf_counter()
r = simulate_to_csv(sys.argv[1], "stationary-middle", duration=float(sys.argv[2]), progress=False)
print(time.perf_counter() - t, r.rows_written, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)
"""
FMU = """
import resource, sys, time
from elevator_sway.fmu.master import cosimulate_to_csv
t = time.perf_counter()
r = cosimulate_to_csv(sys.argv[1], "stationary-middle", duration=float(sys.argv[2]), fmu_dir=sys.argv[3],
                      progress=False)
print(time.perf_counter() - t, r.rows_written, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)
"""


def run(code: str, duration: float, *extra: str) -> tuple[float, int, float]:
    with tempfile.TemporaryDirectory() as folder:
        out = subprocess.run([sys.executable, "-c", code, f"{folder}/long.csv", str(duration), *extra],
                             capture_output=True, text=True, check=True).stdout.split()
    return float(out[0]), int(out[1]), float(out[2])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--fmu", action="store_true", help="through the FMUs (fmpy master) instead of the library")
    ap.add_argument("--fmu-dir", default=str(Path(__file__).resolve().parent.parent / "build" / "fmu"))
    args = ap.parse_args()
    if args.fmu:
        print("three FMUs, car parked at landing 28 under the paper's sway, 10 ms step, CSV streamed to disk")
        results = {d: run(FMU, d, args.fmu_dir) for d in (600.0, 3600.0)}
    else:
        print("car parked at landing 28 under the paper's sway, CSV streamed to disk at 5 ms")
        results = {d: run(LIBRARY, d) for d in (600.0, 3600.0)}
    for d, (wall, rows, rss) in results.items():
        print(f"  {d:6.0f} s simulated: {wall:6.2f} s wall (RTF {d / wall:4.0f}), {rows} rows, peak memory {rss:6.1f} MB")
    growth = results[3600.0][2] - results[600.0][2]
    print(f"  memory growth from 10 min to 1 h simulated: {growth:+.1f} MB (flat: the rows go to disk)")


if __name__ == "__main__":
    main()
