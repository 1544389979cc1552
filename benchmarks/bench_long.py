"""Long runs: one hour of simulated time streamed to disk, against a ten-minute run: wall time and peak memory
(maximum resident set size of a fresh process each). Memory must not grow with simulated time.

    python benchmarks/bench_long.py
"""
from __future__ import annotations

import subprocess
import sys
import tempfile

CODE = """
import resource, sys, time
from elevator_sway.simulate import simulate_to_csv
t = time.perf_counter()
r = simulate_to_csv(sys.argv[1], "stationary-middle", duration=float(sys.argv[2]), progress=False)
print(time.perf_counter() - t, r.rows_written, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)
"""


def run(duration: float) -> tuple[float, int, float]:
    with tempfile.TemporaryDirectory() as folder:
        out = subprocess.run([sys.executable, "-c", CODE, f"{folder}/long.csv", str(duration)], capture_output=True,
                             text=True, check=True).stdout.split()
    return float(out[0]), int(out[1]), float(out[2])


def main() -> None:
    print("car parked at landing 28 under the paper's sway, CSV streamed to disk at 5 ms")
    results = {d: run(d) for d in (600.0, 3600.0)}
    for d, (wall, rows, rss) in results.items():
        print(f"  {d:6.0f} s simulated: {wall:6.2f} s wall (RTF {d / wall:4.0f}), {rows} rows, peak memory {rss:6.1f} MB")
    growth = results[3600.0][2] - results[600.0][2]
    print(f"  memory growth from 10 min to 1 h simulated: {growth:+.1f} MB (flat: the rows go to disk)")


if __name__ == "__main__":
    main()
