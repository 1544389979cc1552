"""How closely the three-FMU co-simulation (10 ms communication step) reproduces the monolithic run.

    python benchmarks/cosim_accuracy.py [--fmu-dir build/fmu]

For stationary-bottom and up-5: the rope-midpoint peak, and per shoe the RMS contact force, as raw samples
and as the mean force over each 10 ms (from the cumulative impulse shoe.J_*: every impact counts, the measure
that converges with dt, MODEL.md §9), co-simulation against monolithic, next to the monolithic run's own
change at half its step cap (its discretisation spread). For up-5 per window: departure, cruise,
deceleration, after arrival. tests/test_fmu.py asserts the 2 % of issue 3 where the monolithic run itself is
reproducible to it.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

import elevator_sway as es
from elevator_sway import measures
from elevator_sway.fmu.master import cosimulate

ROOT = Path(__file__).resolve().parent.parent
SHOES = ("UL", "UR", "LL", "LR")


def _raw_rms(result, shoe: str, window) -> float:
    t = result.time
    sel = (t >= window[0]) & (t <= window[1])
    return float(np.sqrt(np.mean(result[f"shoe.F_{shoe}"][sel] ** 2)))


def _interval_rms(result, shoe: str, grid: np.ndarray, window) -> float:
    mid, f = measures.interval_mean_force(result, f"shoe.J_{shoe}", grid)
    sel = (mid >= window[0]) & (mid <= window[1])
    return float(np.sqrt(np.mean(f[sel] ** 2)))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fmu-dir", default=str(ROOT / "build" / "fmu"))
    args = ap.parse_args(argv)
    p = es.Parameters()
    for name in ("stationary-bottom", "up-5"):
        mono = es.simulate(name, progress=False)
        finer = es.simulate(name, p.replace(dt_cap=0.5 * p.dt_cap), progress=False)
        co = cosimulate(name, fmu_dir=args.fmu_dir, progress=False)
        peak = np.abs(co["rope.y_mid"]).max() / np.abs(mono["rope.y_mid"]).max() - 1
        print(f"{name}: rope-midpoint peak co-simulation {100 * peak:+.3f} % against monolithic")
        end = co.time[-1]
        if name.startswith("stationary"):
            windows = {"whole run": (0.0, end)}
        else:
            a, b = measures.steady_window(mono)
            windows = {"departure": (0.0, a), "cruise": (a, b), "start to end of cruise": (0.0, b),
                       "deceleration": (b, 41.0), "after arrival": (41.0, end)}
        for label, w in windows.items():
            print(f"  {label} [{w[0]:g}, {w[1]:g}] s: RMS shoe force, co-simulation / monolithic - 1 (raw samples; "
                  "10 ms interval means) and the monolithic run at half its step cap (interval means)")
            for s in SHOES:
                raw = _raw_rms(co, s, w) / _raw_rms(mono, s, w) - 1
                ref = _interval_rms(mono, s, co.time, w)
                mean = _interval_rms(co, s, co.time, w) / ref - 1
                spread = _interval_rms(finer, s, co.time, w) / ref - 1
                print(f"    {s}: {100 * raw:+6.2f} %  {100 * mean:+6.2f} %   half step {100 * spread:+6.2f} %"
                      f"   (monolithic {ref:7.1f} N)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
