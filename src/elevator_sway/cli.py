"""Command line: ``elevator-sway run EXPERIMENT [--out DIR] [--set NAME=VALUE ...] [--duration S]``.

Other subcommands: ``experiments`` (list the named experiments), ``params``
(list every parameter with unit, default and range).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import measures
from .experiments import EXPERIMENTS, SETTING_NAMES
from .parameters import ParameterError, Parameters, parameter_table
from .profile import ProfileError
from .simulate import simulate
from .solver import DivergenceError, InputError

__all__ = ["main", "parse_sets"]


def parse_sets(items: list[str]) -> tuple[dict, dict]:
    """Split ``NAME=VALUE`` strings into (parameter overrides, scenario settings); unknown names raise."""
    params, settings = {}, {}
    for item in items:
        if "=" not in item:
            raise ParameterError(f"--set {item!r}: expected NAME=VALUE")
        name, value = (s.strip() for s in item.split("=", 1))
        if name in Parameters.names():
            params[name] = Parameters.parse_value(name, value)
        elif name in SETTING_NAMES:
            settings[name] = value
        else:
            raise ParameterError(f"--set {name}: unknown name; parameters: {', '.join(Parameters.names())}; "
                                 f"scenario settings: {', '.join(SETTING_NAMES)}")
    return params, settings


def _experiment_list() -> str:
    return "\n".join(f"  {name:<22} {exp.summary}" for name, exp in EXPERIMENTS.items())


def _cmd_run(args: argparse.Namespace) -> int:
    overrides, settings = parse_sets(args.set or [])
    if args.output_interval is not None:
        overrides["output_interval"] = args.output_interval
    params = Parameters(**overrides)
    if args.duration is not None:
        settings["duration"] = args.duration
    result = simulate(args.experiment, params, progress=not args.quiet, **settings)
    out = Path(args.out)
    csv_path = result.save_csv(out / f"{args.experiment}.csv")
    png_path = out / f"{args.experiment}.png"
    result.plot(png_path)
    pk = result.peaks()
    imp = measures.impact_measures(result)
    print(f"{args.experiment}: {result.scenario.description}")
    print(f"  simulated {result.time[-1]:.2f} s in {result.wall_time:.2f} s wall (real-time factor "
          f"{result.real_time_factor:.0f}), dt = {result.dt:.4g} s (stability bound {result.dt_max:.3g} s, "
          f"{result.dt_limiter})")
    print(f"  peak |rope midpoint| {pk['rope.y_mid']:.4f} m, |car y| {1e3 * pk['car.y']:.3f} mm, "
          f"|car a_y| {pk['car.a_y']:.4f} m/s2")
    print("  shoe        F_max [N]   F_lowpass20Hz [N]   P_max [N]   plate impulse [N.s]   min gap [mm]")
    for s in measures.SHOES:
        print(f"  {s:<10} {pk['shoe.F_' + s]:10.1f} {imp['shoe.F_lp_' + s]:16.1f} {pk['plate.P_' + s]:13.1f} "
              f"{imp['plate.impulse_total_' + s]:17.4f} {1e3 * pk['plate.gap_' + s]:16.3f}")
    print(f"  wrote {csv_path} and {png_path}")
    return 0


def _cmd_experiments(args: argparse.Namespace) -> int:
    print(_experiment_list())
    return 0


def _cmd_params(args: argparse.Namespace) -> int:
    print(f"{'name':<26} {'default':>12} {'unit':<8} {'range':<22} description")
    for row in parameter_table():
        rng = "" if row["min"] is None else f"[{row['min']:g}, {row['max']:g}]"
        print(f"{row['name']:<26} {row['default']!s:>12} {row['unit']:<8} {rng:<22} {row['description']}")
    print(f"\nscenario settings (also --set NAME=VALUE): {', '.join(SETTING_NAMES)}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="elevator-sway",
                                     description="Horizontal vibration of a high-speed elevator under building sway.")
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run a named experiment, write CSV + PNG, print the peaks",
                         formatter_class=argparse.RawDescriptionHelpFormatter,
                         description="Run a named experiment.\n\nexperiments:\n" + _experiment_list())
    run.add_argument("experiment", choices=list(EXPERIMENTS), metavar="EXPERIMENT", help="experiment name (below)")
    run.add_argument("--out", default="out", help="output folder (default: out)")
    run.add_argument("--set", action="append", metavar="NAME=VALUE",
                     help="override a parameter or scenario setting (repeatable); see 'elevator-sway params'")
    run.add_argument("--duration", type=float, help="simulated time [s] (default: the experiment's)")
    run.add_argument("--output-interval", type=float, help="sample spacing of the CSV [s] (default 0.005)")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.set_defaults(func=_cmd_run)
    ex = sub.add_parser("experiments", help="list the named experiments")
    ex.set_defaults(func=_cmd_experiments)
    pa = sub.add_parser("params", help="list all parameters with units, defaults and ranges")
    pa.set_defaults(func=_cmd_params)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (ParameterError, ProfileError, InputError, KeyError, ValueError) as e:
        print(f"elevator-sway: error: {e}", file=sys.stderr)
        return 2
    except DivergenceError as e:
        print(f"elevator-sway: diverged: {e}", file=sys.stderr)
        return 3
    except OSError as e:
        print(f"elevator-sway: cannot write output: {e}", file=sys.stderr)
        return 4


if __name__ == "__main__":
    sys.exit(main())
