"""The independent moving-car check: the library's shoe forces against a direct FE rail driven by the same car motion.

    nice -n 10 python benchmarks/moving_fe.py [--cases up-5 down-5] [--dt 1.25e-4] [--elements 4]
                                              [--damping modal] [--save out.npz]

For each case it runs the library with its defaults, recording every
0.625 ms (the default step cap, so the car motion is resolved), then drives
the two rails of validation/fe_moving.py (Hermite beam elements, bracket
springs, scipy.sparse assembly, implicit Newmark, the MODEL.md §4 shoes
coupled through the shape functions at the moving shoe heights) by the
recorded y_c(t), theta(t), l(t) and roof sway. It prints per window (start,
acceleration, cruise, deceleration, arrival) and shoe: the RMS of the force,
the RMS of its fluctuation about the window mean, the 20 Hz low-passed peak
and the plate impulse, library against FE, and whether RMS agrees within 5 %
and the low-passed peak within 10 %. Then the moving-load benchmark (a
constant force over a simply supported span against the series solution) and
the wall times.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

import elevator_sway as es
from elevator_sway.validation import fe_moving as fm

SHOES = ("UL", "UR", "LL", "LR")
RECORD_INTERVAL = 6.25e-4
"""Output interval of the driving run [s]: the default step cap, so the records resolve the car's motion."""


def compare(zhai: dict[str, np.ndarray], fe: dict[str, np.ndarray]) -> list[dict]:
    """Rows (window, shoe, measure, library, FE, difference %) of the two runs' window measures."""
    windows = fm.travel_windows(zhai["time"], zhai["drive.v"])
    rows = []
    for s in SHOES:
        mz = fm.window_measures(zhai["time"], zhai[f"shoe.J_{s}"], zhai[f"plate.J_{s}"], windows=windows)
        mf = fm.window_measures(fe["time"], fe[f"shoe.J_{s}"], fe[f"plate.J_{s}"], windows=windows)
        for w in fm.WINDOWS:
            for key in ("rms", "fluctuation_rms", "lowpass_peak", "plate_impulse"):
                a, b = mz[w][key], mf[w][key]
                rows.append({"window": w, "shoe": s, "measure": key, "zhai": a, "fe": b,
                             "diff_pct": 100 * (a / b - 1) if abs(b) > 1e-9 else (0.0 if abs(a) < 1e-9 else np.inf)})
    return rows


def print_case(case: str, rows: list[dict]) -> None:
    print(f"\n{case}: library (defaults) against the direct FE rail; difference = library / FE - 1")
    print(f"  {'window':13s} {'measure':16s}" + "".join(f"{s:>26s}" for s in SHOES))
    for w in fm.WINDOWS:
        for key, unit in (("rms", "N"), ("fluctuation_rms", "N"), ("lowpass_peak", "N"), ("plate_impulse", "N s")):
            cells = ""
            for s in SHOES:
                r = next(r for r in rows if r["window"] == w and r["shoe"] == s and r["measure"] == key)
                cells += f"{r['zhai']:9.4g} {r['fe']:9.4g} {r['diff_pct']:+6.2f}%"
            print(f"  {w if key == 'rms' else '':13s} {key + ' [' + unit + ']':16s}{cells}")
    worst_rms = max(abs(r["diff_pct"]) for r in rows if r["measure"] == "rms")
    worst_lp = max(abs(r["diff_pct"]) for r in rows if r["measure"] == "lowpass_peak")
    print(f"  worst RMS difference {worst_rms:.2f} % ({'within' if worst_rms <= 5 else 'NOT within'} 5 %), "
          f"worst low-passed peak difference {worst_lp:.2f} % ({'within' if worst_lp <= 10 else 'NOT within'} 10 %)")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="+", default=["up-5", "down-5"])
    ap.add_argument("--dt", type=float, default=1.25e-4, help="FE Newmark step [s]")
    ap.add_argument("--elements", type=int, default=4, help="FE beam elements per span")
    ap.add_argument("--damping", default="modal", choices=("modal", "rayleigh", "none"))
    ap.add_argument("--save", default=None, help="write both runs' columns to this .npz")
    args = ap.parse_args(argv)
    params = es.Parameters(output_interval=RECORD_INTERVAL)
    values = {k: float(getattr(params, k)) for k in fm.RAIL_PARAMETERS}
    rail = fm.build_rail(values, args.elements, args.damping)
    saved, timing = {}, []
    for case in args.cases:
        start = time.perf_counter()
        r = es.simulate(case, params)
        zhai = {k: np.asarray(r[k]) for k in r.columns}
        zhai_wall = time.perf_counter() - start
        fe = fm.run_rail(zhai, values, dt=args.dt, rail=rail)
        print_case(case, compare(zhai, fe))
        timing.append((case, zhai_wall, float(fe["wall"]), r.dt, float(fe["dt"]), int(fe["unresolved"])))
        saved.update({f"{case}/zhai/{k}": v for k, v in zhai.items()})
        saved.update({f"{case}/fe/{k}": v for k, v in fe.items()})
    print(f"\nFE rail: {rail.n_dof} DOFs per rail ({args.elements} elements per span), {args.damping} damping")
    print(f"{'case':8s} {'library wall':>13s} {'FE wall':>9s} {'library dt':>11s} {'FE dt':>9s} {'unresolved':>10s}")
    for case, zw, fw, zdt, fdt, unres in timing:
        print(f"{case:8s} {zw:12.1f}s {fw:8.1f}s {zdt:11.3g} {fdt:9.3g} {unres:10d}")
    start = time.perf_counter()
    ml = fm.run_moving_load(speed=5.0)
    ml_fast = fm.run_moving_load(speed=50.0)
    print(f"\nmoving constant force over a simply supported span (2.5 m, the Table 1 rail, 16 elements): "
          f"{time.perf_counter() - start:.1f} s")
    for name, m in (("5 m/s", ml), ("50 m/s", ml_fast)):
        peak = np.abs(m["series"]).max()
        err = np.abs(m["fe"] - m["series"]).max() / peak
        err_u = np.abs(m["fe_under"] - m["series_under"]).max() / np.abs(m["series_under"]).max()
        print(f"  {name}: midspan peak {peak * 1e3:.5f} mm (series) {np.abs(m['fe']).max() * 1e3:.5f} mm (FE), "
              f"largest difference {100 * err:.3f} % of the peak; under the load {100 * err_u:.3f} %")
    print(f"\n(machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f})")
    if args.save:
        np.savez_compressed(args.save, **saved)
    return 0


if __name__ == "__main__":
    sys.exit(main())
