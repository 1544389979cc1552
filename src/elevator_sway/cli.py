"""Command line: ``elevator-sway run EXPERIMENT [--out DIR] [--set NAME=VALUE ...] [--duration S]``.

Other subcommands: ``experiments`` (list the named experiments), ``params``
(list every parameter with unit, default and range), ``modes`` (linear modes
at one car position), ``resonance-map`` (frequency and response maps along the
hoistway, safe landings).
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


def _params_from(args: argparse.Namespace) -> tuple[Parameters, dict]:
    overrides, settings = parse_sets(getattr(args, "set", None) or [])
    return Parameters(**overrides), settings


def _cmd_modes(args: argparse.Namespace) -> int:
    from . import linear

    params, settings = _params_from(args)
    if settings:
        raise ParameterError(f"modes takes parameters only, not scenario settings {list(settings)}")
    if (args.l is None) == (args.landing is None):
        raise ParameterError("give exactly one of --l (rope length [m]) or --landing")
    l = args.l if args.l is not None else params.rope_length_at_landing(args.landing)
    lin = linear.linear_model(params, l, v=args.v)
    modes = linear.modal_analysis(lin)
    print(f"modes of the coupled system at rope length l = {l:g} m (landing "
          f"{1 + (params.rope_length_max - l) / params.storey_height:.1f}), v = {args.v:g} m/s; "
          f"building: {1 / params.T1:.4f} Hz (T1 = {params.T1:g} s)")
    print(f"{'#':>3} {'f [Hz]':>10} {'zeta':>8} {'rope':>6} {'car y':>6} {'car th':>6} {'rail':>6}  dominant")
    for k, m in enumerate(modes[:args.count], start=1):
        print(f"{k:>3} {m.frequency:>10.4f} {m.damping:>8.4f} {100 * m.rope:>5.1f}% {100 * m.car_y:>5.1f}% "
              f"{100 * m.car_theta:>5.1f}% {100 * m.rail:>5.1f}%  {m.dominant}")
    if args.npz:
        lin.save_npz(args.npz)
        print(f"wrote the state-space model (A, B, C, D, names) to {args.npz}")
    return 0


def _cmd_resonance_map(args: argparse.Namespace) -> int:
    from .resonance_report import write_resonance_map

    params, settings = _params_from(args)
    if settings:
        raise ParameterError(f"resonance-map takes parameters only, not scenario settings {list(settings)}")
    if args.T1 is not None:
        params = params.replace(T1=args.T1)
    write_resonance_map(params, Path(args.out), n_positions=args.positions, f_max=args.fmax, n_freq=args.nfreq,
                        n_modes=args.modes)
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
    mo = sub.add_parser("modes", help="natural frequencies, damping and mode make-up of the linearised system")
    mo.add_argument("--l", type=float, help="rope length [m] (167.4 = bottom landing)")
    mo.add_argument("--landing", type=int, help="or: the landing the car is parked at")
    mo.add_argument("--v", type=float, default=0.0, help="frozen car speed [m/s], > 0 going down (default 0)")
    mo.add_argument("--count", type=int, default=15, help="how many modes to list (default 15)")
    mo.add_argument("--npz", help="also write the state-space model (A, B, C, D, names) to this .npz file")
    mo.add_argument("--set", action="append", metavar="NAME=VALUE", help="override a parameter (repeatable)")
    mo.set_defaults(func=_cmd_modes)
    rm = sub.add_parser("resonance-map", help="natural frequencies and responses along the hoistway, safe landings",
                        description="Frequencies of the rope/car modes against car position with the building's "
                                    "frequency band, |rope.y_mid / y_roof| and |car.a_y / y_roof| heat maps, and a "
                                    "safe-parking table; CSV beside every figure.")
    rm.add_argument("--out", default="out/resonance", help="output folder (default out/resonance)")
    rm.add_argument("--T1", type=float, help="building period [s] (default: the parameter T1)")
    rm.add_argument("--positions", type=int, default=200, help="car positions along the hoistway (default 200)")
    rm.add_argument("--fmax", type=float, default=3.0, help="highest frequency of the response maps [Hz]")
    rm.add_argument("--nfreq", type=int, default=400, help="frequencies of the response maps (default 400)")
    rm.add_argument("--modes", type=int, default=8, help="modes drawn in the frequency map (default 8)")
    rm.add_argument("--set", action="append", metavar="NAME=VALUE", help="override a parameter (repeatable)")
    rm.set_defaults(func=_cmd_resonance_map)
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
