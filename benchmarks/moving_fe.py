"""The independent moving-car check: the library's shoe forces against a direct FE rail driven by the same car motion.

    nice -n 10 python benchmarks/moving_fe.py [--cases up-5 down-5] [--dt 1.25e-4] [--elements 4]
                                              [--damping modal] [--t-end T] [--save out.npz] [--load out.npz]
                                              [--bands]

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
the wall times. ``--bands`` adds the force RMS per frequency band (0-20, 20-150, 150-400, 400-800 Hz) of the
library, the FE rail, the library with every rail mode kept and the library at a quarter of its step;
``--load`` reprints from saved runs.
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
    # a run cut short (--t-end) has windows of no length at its end: left out
    windows = {w: (a, b) for w, (a, b) in windows.items() if b - a > 4 * RECORD_INTERVAL}
    rows = []
    for s in SHOES:
        mz = fm.window_measures(zhai["time"], zhai[f"shoe.J_{s}"], zhai[f"plate.J_{s}"], windows=windows)
        mf = fm.window_measures(fe["time"], fe[f"shoe.J_{s}"], fe[f"plate.J_{s}"], windows=windows)
        for w in windows:
            for key in ("rms", "fluctuation_rms", "lowpass_peak", "plate_impulse"):
                a, b = mz[w][key], mf[w][key]
                rows.append({"window": w, "shoe": s, "measure": key, "zhai": a, "fe": b,
                             "diff_pct": 100 * (a / b - 1) if abs(b) > 1e-9 else (0.0 if abs(a) < 1e-9 else np.inf)})
    return rows


BANDS = ((0.0, 20.0), (20.0, 150.0), (150.0, 400.0), (400.0, 799.0))
"""Frequency bands [Hz] of the band table (the last one ends just below the records' Nyquist frequency, 800 Hz)."""


def band_rms(cols: dict[str, np.ndarray], shoe: str, window: tuple[float, float]) -> list[float]:
    """RMS about the mean [N] of the interval-mean force of ``shoe`` in ``window`` [s], per band of BANDS
    (zero-phase 4th-order Butterworth low- or band-pass), then unfiltered."""
    from scipy.signal import butter, sosfiltfilt

    t = cols["time"]
    tm, f = 0.5 * (t[1:] + t[:-1]), np.diff(cols[f"shoe.J_{shoe}"]) / np.diff(t)
    fs = 1.0 / float(np.median(np.diff(tm)))
    m = (tm >= window[0]) & (tm <= window[1])
    out = []
    for a, b in BANDS:
        sos = butter(4, b, fs=fs, output="sos") if a == 0 else butter(4, [a, b], btype="band", fs=fs, output="sos")
        out.append(float(np.std(sosfiltfilt(sos, f)[m])))
    return out + [float(np.std(f[m]))]


def print_bands(case: str, runs: dict[str, dict[str, np.ndarray]]) -> None:
    """Band RMS of the upper-left and lower-right forces per window, for each run of ``runs``."""
    windows = fm.travel_windows(runs["library"]["time"], runs["library"]["drive.v"])
    bands = "".join(f"{f'{a:g}-{b:g} Hz':>11s}" for a, b in BANDS) + f"{'all':>11s}"
    print(f"\n{case}: RMS of the force fluctuation per frequency band [N]")
    print(f"  {'window':13s} {'shoe':5s} {'run':22s}{bands}")
    for w in [w for w in fm.WINDOWS if windows[w][1] - windows[w][0] > 4 * RECORD_INTERVAL]:
        for s in ("UL", "LR"):
            for name, cols in runs.items():
                cells = "".join(f"{v:11.1f}" for v in band_rms(cols, s, windows[w]))
                print(f"  {w:13s} {s:5s} {name:22s}{cells}")


def print_case(case: str, rows: list[dict]) -> None:
    print(f"\n{case}: library (defaults) against the direct FE rail; difference = library / FE - 1")
    print(f"  {'window':13s} {'measure':16s}" + "".join(f"{s:>26s}" for s in SHOES))
    for w in [w for w in fm.WINDOWS if any(r["window"] == w for r in rows)]:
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
    ap.add_argument("--t-end", type=float, default=None, help="stop both runs here [s] (default: the whole case)")
    ap.add_argument("--save", default=None, help="write both runs' columns to this .npz")
    ap.add_argument("--load", default=None, help="reuse the library and FE runs of a file written by --save")
    ap.add_argument("--bands", action="store_true",
                    help="also print the force RMS per frequency band, with a library run keeping every rail mode")
    args = ap.parse_args(argv)
    params = es.Parameters(output_interval=RECORD_INTERVAL)
    values = {k: float(getattr(params, k)) for k in fm.RAIL_PARAMETERS}
    rail = fm.build_rail(values, args.elements, args.damping)
    saved, timing = {}, []
    stored = dict(np.load(args.load)) if args.load else {}
    for case in args.cases:
        if stored:
            zhai = {k.split("/", 2)[2]: v for k, v in stored.items() if k.startswith(f"{case}/zhai/")}
            fe = {k.split("/", 2)[2]: v for k, v in stored.items() if k.startswith(f"{case}/fe/")}
            zhai_wall, zhai_dt = float("nan"), float("nan")
        else:
            start = time.perf_counter()
            r = es.simulate(case, params, duration=args.t_end)
            zhai = {k: np.asarray(r[k]) for k in r.columns}
            zhai_wall, zhai_dt = time.perf_counter() - start, r.dt
            fe = fm.run_rail(zhai, values, dt=args.dt, rail=rail)
        print_case(case, compare(zhai, fe))
        if args.bands:
            every = es.Parameters(output_interval=RECORD_INTERVAL, n_rail_modes=2 * rail.node_z.size)
            quarter = es.Parameters(output_interval=RECORD_INTERVAL, dt=RECORD_INTERVAL / 8)
            runs = {"library": zhai, "FE rail": fe}
            for name, extra in ((f"library, all {every.n_rail_modes} modes", every), ("library, dt 78 us", quarter)):
                r_extra = es.simulate(case, extra, duration=args.t_end)
                runs[name] = {k: np.asarray(r_extra[k]) for k in r_extra.columns}
            print_bands(case, runs)
        timing.append((case, zhai_wall, float(fe["wall"]), zhai_dt, float(fe["dt"]), int(fe["unresolved"])))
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
