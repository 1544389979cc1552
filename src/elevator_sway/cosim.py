"""``elevator-sway cosim EXPERIMENT [--step S] [--out DIR]``: co-simulate with the three FMUs (fmpy master).

The FMUs come from ``python build_fmu.py`` (``build/fmu``); the master is
:func:`elevator_sway.fmu.master.cosimulate`. Writes ``OUT/<experiment>-cosim.csv`` with the columns of
``elevator-sway run`` and a PNG of the rope midpoint, shoe force and plate gap, and prints the peaks.
"""
from __future__ import annotations

import argparse
from pathlib import Path

from .solver import COLUMNS, UNITS
from .system import SHOES

DESCRIPTION = ("Co-simulate a named experiment with the three FMUs (BuildingSway, ElevatorDrive, "
               "ElevatorRopeCarRail) through fmpy at a fixed communication step; write the CSV (same columns as "
               "'elevator-sway run') and a PNG, print the peaks. Build the FMUs first: python build_fmu.py")

__all__ = ["DESCRIPTION", "add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from .experiments import EXPERIMENTS

    parser.add_argument("experiment", choices=list(EXPERIMENTS), metavar="EXPERIMENT",
                        help="experiment name (elevator-sway experiments)")
    parser.add_argument("--step", type=float, default=0.01, help="communication step [s] (default 0.01)")
    parser.add_argument("--out", default="out", help="output folder (default: out)")
    parser.add_argument("--duration", type=float, help="simulated time [s] (default: the experiment's)")
    parser.add_argument("--output-interval", type=float, help="row spacing of the CSV [s], a multiple of --step")
    parser.add_argument("--set", action="append", metavar="NAME=VALUE",
                        help="override a parameter or scenario setting (repeatable); see 'elevator-sway params'")
    parser.add_argument("--fmu-dir", help="folder of the .fmu files (default: build/fmu)")
    parser.add_argument("--stream", action="store_true",
                        help="stream the CSV to disk piece by piece (automatic above 600 s simulated)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    from .cli import parse_sets
    from .fmu.master import CosimError, cosimulate, cosimulate_to_csv
    from .parameters import Parameters

    values, settings = parse_sets(args.set or [])
    params = Parameters(**values)
    from .experiments import experiment

    if args.duration is not None:
        settings["duration"] = args.duration
    duration = experiment(args.experiment, params, **settings).duration
    out = Path(args.out)
    csv = out / f"{args.experiment}-cosim.csv"
    png = out / f"{args.experiment}-cosim.png"
    common = dict(step=args.step, output_interval=args.output_interval, fmu_dir=args.fmu_dir,
                  progress=False if args.quiet else None, **settings)
    try:
        if args.stream or duration > STREAM_ABOVE:
            res = cosimulate_to_csv(csv, args.experiment, params, **common)
            peaks = {k: max(abs(lo), abs(hi)) for k, (lo, hi) in res.peaks_all.items() if k != "time"}
        else:
            res = cosimulate(args.experiment, params, **common)
            res.save_csv(csv)
            peaks = res.peaks()
    except CosimError as e:
        import sys

        print(f"elevator-sway: co-simulation failed: {e}", file=sys.stderr)
        return 3
    res.plot(png, note=f"co-simulated: three FMUs, {args.step:g} s communication step")
    print(f"{args.experiment}: co-simulated {duration:g} s with a {args.step:g} s communication step in "
          f"{res.wall_time:.2f} s (real-time factor {duration / res.wall_time:.0f}); smallest Zhai step {res.dt:.3g} s")
    units = dict(zip(COLUMNS, UNITS))
    names = ["rope.y_mid", "car.y", "car.a_y"] + [f"{k}_{s}" for k in ("shoe.F", "plate.P") for s in SHOES]
    for name in names:
        print(f"  peak |{name}| {peaks[name]:.6g} {units[name]}")
    print(f"  csv: {csv}\n  png: {png}")
    return 0


STREAM_ABOVE = 600.0
"""Co-simulations longer than this [s simulated] stream their CSV to disk (flat memory)."""
