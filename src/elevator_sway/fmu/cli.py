"""``elevator-sway cosim EXPERIMENT [--step S] [--out DIR]``: co-simulate with the FMUs (fmpy master).

The FMUs come from ``python build_fmu.py`` (``build/fmu``); the master is
:func:`elevator_sway.fmu.master.cosimulate`. Writes ``OUT/<experiment>-cosim.csv`` with the columns of
``elevator-sway run`` and a PNG of the rope midpoint, shoe force and plate gap, and prints the peaks.
"""
from __future__ import annotations

import argparse

DESCRIPTION = ("Co-simulate a named experiment with the FMUs (BuildingSway, ElevatorDrive, ElevatorRopeCarRail, "
               "and SwayOperation for an operated experiment) through fmpy at a fixed communication step; write the "
               "CSV (same columns as 'elevator-sway run') and a PNG, print the peaks. Build the FMUs first: "
               "python build_fmu.py")

__all__ = ["DESCRIPTION", "add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from ..cli import _experiment_arg, add_plot_arguments

    parser.add_argument("experiment", type=_experiment_arg, metavar="EXPERIMENT",
                        help="experiment name (elevator-sway experiments)")
    parser.add_argument("--step", type=float, default=0.01, help="communication step [s] (default 0.01)")
    parser.add_argument("--out", default="out", help="output folder, created if missing (default: out)")
    parser.add_argument("--name", help="file name of the CSV and PNG without suffix (default: the experiment's name, "
                                       "the --set values, then -cosim, e.g. up-5--A_roof=0.2-cosim)")
    parser.add_argument("--duration", type=float, help="simulated time [s] (default: the experiment's)")
    parser.add_argument("--output-interval", type=float, help="row spacing of the CSV [s], a multiple of --step")
    parser.add_argument("--set", action="append", metavar="NAME=VALUE",
                        help="override a parameter or scenario setting (repeatable); see 'elevator-sway params'")
    parser.add_argument("--fmu-dir", help="folder of the .fmu files (default: build/fmu)")
    parser.add_argument("--stream", action="store_true",
                        help="stream the CSV to disk piece by piece (automatic above 600 s simulated)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    add_plot_arguments(parser)


def run(args: argparse.Namespace) -> int:
    from ..cli import (
        STREAM_ABOVE,
        output_stem,
        parse_sets,
        plot_paths,
        print_summary,
        summary_of_extremes,
        summary_of_result,
        write_plot,
        wrote,
    )
    from ..experiments import experiment, is_operated
    from ..parameters import Parameters
    from .master import CosimError, cosimulate, cosimulate_to_csv

    values, settings = parse_sets(args.set or [])
    params = Parameters(**values)
    if args.duration is not None:
        settings["duration"] = args.duration
    duration = experiment(args.experiment, params, **settings).duration
    stem = args.name or output_stem(args.experiment, args.set) + "-cosim"
    csv, png = plot_paths(args.out, output_stem(args.experiment, name=stem), args.plot)
    common = dict(step=args.step, output_interval=args.output_interval, fmu_dir=args.fmu_dir,
                  progress=False if args.quiet else None, **settings)
    try:
        streamed = args.stream or duration > STREAM_ABOVE
        if streamed:
            res = cosimulate_to_csv(csv, args.experiment, params, **common)
            summary = summary_of_extremes(res.peaks_all)
        else:
            res = cosimulate(args.experiment, params, **common)
            res.save_csv(csv)
            summary = summary_of_result(res)
    except CosimError as e:
        import sys

        print(f"elevator-sway: co-simulation failed: {e}", file=sys.stderr)
        return 3
    fmus = "four FMUs" if is_operated(args.experiment) else "three FMUs"
    write_plot(res, png, args.plot, note=f"co-simulated: {fmus}, {args.step:g} s communication step")
    print_summary(f"{args.experiment}: {res.scenario.description} (co-simulated: {fmus}"
                  f"{', streamed to disk' if streamed else ''})",
                  f"co-simulated {duration:.2f} s in {res.wall_time:.2f} s wall (real-time factor "
                  f"{duration / res.wall_time:.0f}), communication step {args.step:g} s, smallest Zhai step "
                  f"{res.dt:.4g} s" + ("; F_lowpass20Hz is computed for in-memory runs only" if streamed else ""),
                  *summary, wrote(csv, png))
    return 0

