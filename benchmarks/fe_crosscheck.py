"""The OpenSees finite-element cross-check: agreement table and wall times (MODEL.md §10, the paper's Figure 8).

    nice -n 10 python benchmarks/fe_crosscheck.py [--duration 30] [--cases stationary-bottom stationary-middle]
                                                  [--dt 1e-3] [--save out.npz]

Prints, per case and signal, the peak and RMS of the library's Zhai run and
of the OpenSees FE run with their differences, then both wall times, then
what differs between the two models. Needs openseespy.
"""
from __future__ import annotations

import argparse
import os
import sys

import numpy as np

from elevator_sway.validation import fe_opensees as fe


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=30.0, help="simulated time per case [s]")
    ap.add_argument("--cases", nargs="+", default=list(fe.DEFAULT_CASES), help="parked named experiments")
    ap.add_argument("--dt", type=float, default=None, help="FE Newmark step [s] (default: run_fe's)")
    ap.add_argument("--save", default=None, help="write the compared series to this .npz")
    args = ap.parse_args(argv)
    out = fe.crosscheck(duration=args.duration, cases=tuple(args.cases), dt=args.dt)
    print(f"{out['name']} cross-check, {args.duration:g} s per case\n")
    head = (f"{'case':18s} {'signal':18s} {'peak zhai':>11s} {'peak FE':>11s} {'diff %':>7s} "
            f"{'rms zhai':>11s} {'rms FE':>11s} {'diff %':>7s} {'rms(d) %':>8s}")
    print(head)
    print("-" * len(head))
    for r in out["rows"]:
        print(f"{r['case']:18s} {r['signal']:18s} {r['peak_zhai']:11.5g} {r['peak_ref']:11.5g} {r['peak_diff_pct']:7.2f} "
              f"{r['rms_zhai']:11.5g} {r['rms_ref']:11.5g} {r['rms_diff_pct']:7.2f} {r['rms_of_difference_pct']:8.2f}")
    print("\nunits: m (rope.y_mid, car.y), rad (car.theta), N (shoe forces), N.s (plate impulse).")
    print("forces: peak = max F, rms of F - F(0); impulse: peak = final value; rms(d) = rms of the pointwise "
          "difference / rms of the Zhai signal\n")
    print(f"{'case':18s} {'Zhai wall':>10s} {'FE wall':>9s} {'ratio':>6s} {'Zhai cpu':>9s} {'FE cpu':>8s} {'ratio':>6s} "
          f"{'Zhai dt':>9s} {'FE dt':>7s} {'FE eqs':>7s}")
    for t in out["timing"]:
        print(f"{t['case']:18s} {t['zhai_s']:10.2f} {t['ref_s']:9.1f} {t['ref_s'] / t['zhai_s']:6.0f} "
              f"{t['zhai_cpu_s']:9.2f} {t['ref_cpu_s']:8.1f} {t['ref_cpu_s'] / t['zhai_cpu_s']:6.0f} "
              f"{t['zhai_dt']:9.3g} {t['ref_dt']:7.3g} {t['ref_equations']:7d}")
    print("(seconds; wall and process CPU time of each run)")
    print(f"(machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}; Zhai wall includes its solver set-up)")
    print("\nwhat differs:")
    for note in out["notes"]:
        print(f"- {note}")
    if args.save:
        arrays = {}
        for case, s in out["series"].items():
            arrays[f"{case}/time"] = s["time"]
            for side in ("zhai", "ref"):
                for name, values in s[side].items():
                    arrays[f"{case}/{side}/{name}"] = values
        np.savez(args.save, **arrays)
    return 0


if __name__ == "__main__":
    sys.exit(main())
