"""The Zhai solver against scipy's stiff, tight-tolerance solvers (Radau, LSODA) on the same assembly (issue 5).

Prints, per case, the peak / RMS / pointwise differences of Zhai at its default dt against Radau, the
difference at dt, dt/2, dt/4 with the observed order, the Radau-LSODA agreement, and the wall (and CPU)
times of all three. Default: the reduced size of :data:`elevator_sway.validation.stiff.CROSSCHECK_PARAMS`
(40 rope segments, 40 rail modes) for 12 s; ``--full`` uses the default Parameters (200, 138).

    nice -n 10 python benchmarks/stiff_crosscheck.py [--cases stationary-bottom up-5] [--duration 12] [--full]
"""
from __future__ import annotations

import argparse
import math

from elevator_sway.parameters import Parameters
from elevator_sway.validation import stiff


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="+", default=["stationary-bottom", "up-5"])
    ap.add_argument("--duration", type=float, default=None, help="simulated time per case [s] (default 12)")
    ap.add_argument("--full", action="store_true", help="full-size model (default Parameters)")
    ap.add_argument("--methods", nargs="+", default=["Radau", "LSODA"])
    args = ap.parse_args()
    params = Parameters() if args.full else Parameters(**stiff.CROSSCHECK_PARAMS)
    results = {m: stiff.crosscheck(tuple(args.cases), args.duration, m, params) for m in args.methods}
    main_method = args.methods[0]
    out = results[main_method]
    print(f"Zhai against {out['name']}; n_rope_segments = {params.n_rope_segments}, n_rail_modes = {params.n_rail_modes}")
    for case in args.cases:
        print(f"\n{case}")
        print(f"  {'signal':<13}{'peak Zhai':>12}{'peak ref':>12}{'diff %':>9}{'RMS Zhai':>12}{'RMS ref':>12}{'diff %':>9}"
              f"{'max|d| %':>10}")
        for r in (r for r in out["rows"] if r["case"] == case):
            print(f"  {r['signal']:<13}{r['peak_zhai']:>12.5g}{r['peak_ref']:>12.5g}{r['peak_diff_pct']:>+9.4f}"
                  f"{r['rms_zhai']:>12.5g}{r['rms_ref']:>12.5g}{r['rms_diff_pct']:>+9.4f}{r['err_pct']:>10.4f}")
        conv = [c for c in out["convergence"] if c["case"] == case]
        dts = sorted({c["dt"] for c in conv}, reverse=True)
        print("  max|Zhai - ref| in % of the excursion, fixed dt:  " + "".join(f"{dt:>11.4g}" for dt in dts)
              + "   order")
        for s in stiff.SIGNALS:
            errs = [next(c["err_pct"] for c in conv if c["signal"] == s and c["dt"] == dt) for dt in dts]
            orders = [math.log2(a / b) for a, b in zip(errs, errs[1:])]
            print(f"  {s:<49}" + "".join(f"{e:>11.3g}" for e in errs) + "   " + " ".join(f"{o:.2f}" for o in orders))
        for other in args.methods[1:]:
            agree = stiff.compare(results[other]["series"][case]["ref"], out["series"][case]["ref"])
            print(f"  {other} against {main_method}: max|d| % = " + ", ".join(f"{r['signal']} {r['err_pct']:.1e}"
                                                                              for r in agree))
    print(f"\n{'case':<20}{'Zhai wall s':>12}{'(CPU s)':>9}" + "".join(f"{m + ' wall s':>14}{'(CPU s)':>9}{'restarts':>9}"
                                                                 for m in args.methods))
    for case in args.cases:
        t0 = next(t for t in out["timing"] if t["case"] == case)
        cells = ""
        for m in args.methods:
            t = next(t for t in results[m]["timing"] if t["case"] == case)
            cells += f"{t['ref_s']:>14.2f}{t['ref_cpu_s']:>9.2f}{t['ref_segments'] - 1:>9d}"
        print(f"{case:<20}{t0['zhai_s']:>12.3f}{t0['zhai_cpu_s']:>9.3f}" + cells)
    print("\nnotes:")
    for m in args.methods:
        for n in results[m]["notes"]:
            print(f"  [{m}] {n}")


if __name__ == "__main__":
    main()
