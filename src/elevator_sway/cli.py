"""Command line: ``elevator-sway run EXPERIMENT [--out DIR] [--set NAME=VALUE ...] [--duration S]``.

Other subcommands: ``experiments`` (list the named experiments), ``params``
(list every parameter with unit, default and range), ``modes`` (linear modes
at one car position), ``resonance-map`` (frequency and response maps along the
hoistway, safe landings).
"""
from __future__ import annotations

import argparse
import difflib
import sys
import time
from pathlib import Path

from . import measures
from .experiments import EXPERIMENTS, SETTING_NAMES, experiment, setting_table, tabulated_sway_from_csv
from .extras import EXIT_MISSING, missing_message
from .parameters import ParameterError, Parameters, parameter_table
from .profile import ProfileError
from .simulate import simulate
from .solver import DivergenceError, InputError

__all__ = ["main", "parse_sets", "output_stem", "print_summary", "summary_of_result", "summary_of_extremes",
           "announce_compile", "write_plot", "PLOTS", "add_plot_arguments", "plot_paths", "wrote"]


def did_you_mean(name: str, known) -> str:
    """`` (did you mean X?)`` for the known name closest to ``name``, or an empty string."""
    close = difflib.get_close_matches(name, list(known), n=1, cutoff=0.6)
    return f" (did you mean {close[0]}?)" if close else ""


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
            raise ParameterError(f"--set {name}: unknown name{did_you_mean(name, Parameters.names() + SETTING_NAMES)}; "
                                 "'elevator-sway params' lists the parameters and scenario settings")
    return params, settings


def _experiment_arg(name: str) -> str:
    """argparse type of an experiment name: a mistyped one is refused with the closest name."""
    if name not in EXPERIMENTS:
        raise argparse.ArgumentTypeError(f"unknown experiment {name!r}{did_you_mean(name, EXPERIMENTS)}; "
                                         "'elevator-sway experiments' lists them")
    return name


def output_stem(experiment_name: str, sets: list[str] | None = None, sway_csv: str | None = None,
                name: str | None = None, ground_csv: str | None = None, wind_csv: str | None = None) -> str:
    """File name (without suffix) of a run's outputs: ``name`` if given, else the experiment's name followed by
    what changed it, e.g. ``stationary-bottom--A_roof=0.2--landing=28`` (``--sway=FILE`` for a sway record), so
    that a run with ``--set`` does not replace the default run's files. ``--duration`` and
    ``--output-interval`` do not change the name."""
    if name:
        if Path(name).name != name or name in (".", ".."):
            raise ParameterError(f"--name {name!r}: a file name without a folder (the folder is --out)")
        return name
    parts = [experiment_name] + ["".join(item.split()) for item in (sets or [])]
    if sway_csv:
        parts.append(f"sway={Path(sway_csv).stem}")
    if ground_csv:
        parts.append(f"ground={Path(ground_csv).stem}")
    if wind_csv:
        parts.append(f"wind={Path(wind_csv).stem}")
    return "--".join(part.replace("/", "_") for part in parts)


def out_folder(out: str) -> Path:
    """``--out`` as a folder; one that is an existing file is refused in plain words."""
    folder = Path(out)
    if folder.exists() and not folder.is_dir():
        raise ParameterError(f"--out {out}: is a file, not a folder; give a folder (it is created if missing)")
    return folder


def output_paths(out: str, stem: str, suffixes: tuple[str, ...] = (".csv", ".png")) -> list[Path]:
    """The output files ``OUT/STEM.suffix``; refuses an ``--out`` that is a file and says which files a run
    will replace (never silently)."""
    folder = out_folder(out)
    paths = [folder / f"{stem}{suffix}" for suffix in suffixes]
    existing = [str(p) for p in paths if p.exists()]
    if existing:
        print(f"note: replacing {' and '.join(existing)} from an earlier run (--name NAME writes other files)",
              file=sys.stderr)
    return paths


def announce_compile() -> None:
    """Say so on stderr when this run compiles the solver's kernels (the first run of an installation)."""
    from . import solver
    from ._jitcache import will_compile

    if will_compile(solver.advance):
        print("compiling kernels, once per installation, ~20 s ...", file=sys.stderr, flush=True)


def summary_of_result(result) -> tuple[dict, dict | None, dict]:
    """(peaks, low-passed force peaks, plate impulses) of an in-memory result, for :func:`print_summary`."""
    peaks = measures.peaks(result)
    if "rope.y_max" in result.columns:
        peaks.update(measures.clearance_measures(result))
    imp = measures.impact_measures(result)
    lowpass = {s: imp["shoe.F_lp_" + s] for s in measures.SHOES}
    impulse = {s: imp["plate.impulse_total_" + s] for s in measures.SHOES}
    return peaks, lowpass, impulse


def summary_of_extremes(lo_hi: dict) -> tuple[dict, None, dict]:
    """(peaks, None, plate impulses) from a streamed run's per-column (min, max), for :func:`print_summary`."""
    peaks = {k: max(abs(lo_hi[k][0]), abs(lo_hi[k][1])) for k in ("rope.y_mid", "car.y", "car.a_y")}
    for s in measures.SHOES:
        peaks["shoe.F_" + s] = lo_hi["shoe.F_" + s][1]
        peaks["plate.P_" + s] = lo_hi["plate.P_" + s][1]
        peaks["plate.gap_" + s] = lo_hi["plate.gap_" + s][0]
    impulse = {s: lo_hi["plate.J_" + s][1] - lo_hi["plate.J_" + s][0] for s in measures.SHOES}  # J only grows
    if "rope.y_max" in lo_hi:  # (cumulative columns: their range is what the run added)
        peaks["rope.y_max"] = lo_hi["rope.y_max"][1]
        for k in ("rope.exceedances", "rope.exceed_time"):
            peaks[k] = lo_hi[k][1] - lo_hi[k][0]
    return peaks, None, impulse


def print_summary(title: str, timing: str, peaks: dict, lowpass: dict | None, impulse: dict, written: str) -> None:
    """The summary that ``run`` and ``cosim`` print, in one layout and one set of units.

    ``peaks``: |rope.y_mid| [m], |car.y| [m], |car.a_y| [m/s2], max shoe.F_* and plate.P_* [N], min plate.gap_* [m];
    ``lowpass``: per shoe the peak of the 20 Hz low-passed force [N] (None: not available, printed as -);
    ``impulse``: per shoe the total plate impulse [N.s]; with ``rope.y_max`` [m] in ``peaks`` (and
    ``rope.exceedances``, ``rope.exceed_time`` [s], optionally ``rope.x_at_max`` [m] and ``clearance`` [m]) a
    line on the rope along its length.
    """
    print(title)
    print(f"  {timing}")
    print(f"  peak |rope midpoint| {peaks['rope.y_mid']:.4f} m, |car y| {1e3 * peaks['car.y']:.3f} mm, "
          f"|car a_y| {peaks['car.a_y']:.4f} m/s2")
    print("  shoe   F_max [N]   F_lowpass20Hz [N]   P_max [N]   plate impulse [N.s]   min gap [mm]")
    for s in measures.SHOES:
        lp = f"{lowpass[s]:17.1f}" if lowpass is not None else f"{'-':>17}"
        print(f"  {s:<4} {peaks['shoe.F_' + s]:11.1f} {lp} {peaks['plate.P_' + s]:11.1f} "
              f"{impulse[s]:21.4f} {1e3 * peaks['plate.gap_' + s]:14.3f}")
    _warn_deep_contact(min(peaks["plate.gap_" + s] for s in measures.SHOES))
    if "rope.y_max" in peaks:
        where = f" at {peaks['rope.x_at_max']:.1f} m from the sheave" if "rope.x_at_max" in peaks else ""
        clearance = f" {peaks['clearance']:g} m" if "clearance" in peaks else ""
        print(f"  rope along its length: peak |y - hoistway| {peaks['rope.y_max']:.4f} m{where}; clearance"
              f"{clearance} exceeded {peaks['rope.exceedances']:.0f} times, {peaks['rope.exceed_time']:.2f} s in all")
    print(f"  {written}")


def _experiment_list() -> str:
    return "\n".join(f"  {name:<22} {exp.summary}" for name, exp in EXPERIMENTS.items())


def add_sway_file_arguments(parser: argparse.ArgumentParser) -> None:
    """The options that replace the paper's sine by a record: --sway-csv (roof motion), or the modal building
    (Parameters T1, zeta_building, participation, modal_mass) driven by --ground-csv and/or --wind-csv."""
    parser.add_argument("--sway-csv", metavar="FILE",
                        help="roof sway from a CSV with columns time [s], y_roof [m] (optional v_roof [m/s])")
    parser.add_argument("--ground-csv", metavar="FILE",
                        help="ground acceleration record driving the modal building (period T1, damping "
                             "zeta_building, participation): a PEER .AT2 file (by its suffix, in g) or a two-column "
                             "CSV time [s], acceleration")
    parser.add_argument("--ground-units", choices=("m/s2", "g"), default=None,
                        help="units of the --ground-csv CSV's acceleration (default m/s2; an .AT2 file is in g)")
    parser.add_argument("--ground-scale", type=float, default=1.0, metavar="FACTOR",
                        help="scale factor on the ground record (> 0, default 1)")
    parser.add_argument("--baseline", action="store_true",
                        help="subtract the ground record's time-weighted mean (baseline correction)")
    parser.add_argument("--wind-csv", metavar="FILE",
                        help="modal (roof-level) wind force on the modal building (modal_mass): a two-column CSV "
                             "time [s], force [N]")


def sway_from_files(params: Parameters, args: argparse.Namespace):
    """(sway signal, what it is, (t_first, t_last) [s]) from the --sway-csv / --ground-csv / --wind-csv options,
    or None when none is given. Raises ParameterError for a combination that makes no sense."""
    from .building import ModalSway
    from .ground_motion import read_ground_motion, read_wind_csv

    ground, wind = getattr(args, "ground_csv", None), getattr(args, "wind_csv", None)
    if args.sway_csv and (ground or wind):
        raise ParameterError("--sway-csv gives the roof motion itself; it cannot be combined with --ground-csv or "
                             "--wind-csv, which drive the modal building")
    if not ground and (args.ground_units is not None or args.ground_scale != 1.0 or args.baseline):
        raise ParameterError("--ground-units, --ground-scale and --baseline apply to a --ground-csv record")
    if args.sway_csv:
        sway = tabulated_sway_from_csv(args.sway_csv)
        return sway, f"roof sway from {Path(args.sway_csv).name}", (float(sway.t[0]), float(sway.t[-1]))
    if not (ground or wind):
        return None
    rec = read_ground_motion(ground, units=args.ground_units, scale=args.ground_scale,
                             baseline_correct=args.baseline) if ground else None
    force = read_wind_csv(wind) if wind else None
    sway = ModalSway.from_parameters(params, rec, force)
    what = " and ".join(w for w in (f"ground motion {Path(ground).name}" if ground else "",
                                    f"wind force {Path(wind).name}" if wind else "") if w)
    what = (f"modal building (T1 = {params.T1:g} s, zeta = {params.zeta_building:g}) under {what}"
            + (f", PGA {rec.pga:.3g} m/s2" if rec is not None else ""))
    return sway, what, (float(sway.t[0]), float(sway.t[-1]))


def apply_sway_files(scenario, params: Parameters, args: argparse.Namespace) -> None:
    """Put the sway of the --sway-csv / --ground-csv / --wind-csv options into ``scenario`` (in place) and warn
    when the records do not cover the run."""
    got = sway_from_files(params, args)
    if got is None:
        return
    scenario.sway, what, (t0, t1) = got
    kept = scenario.description.split(", sine sway")[0]
    scenario.description = f"{kept}, {what}"
    if t0 > 0.0 or t1 < scenario.duration:
        names = " and ".join(Path(f).name for f in (args.sway_csv, getattr(args, "ground_csv", None),
                                                     getattr(args, "wind_csv", None)) if f)
        held = "holds its first or last value" if args.sway_csv else "is at rest before it and keeps its last forcing"
        print(f"warning: the record {names} covers [{t0:g}, {t1:g}] s and the run [0, {scenario.duration:g}] s: "
              f"outside the record the roof {held}", file=sys.stderr)


def _cmd_run(args: argparse.Namespace) -> int:
    overrides, settings = parse_sets(args.set or [])
    if args.output_interval is not None:
        overrides["output_interval"] = args.output_interval
    params = Parameters(**overrides)
    if args.duration is not None:
        settings["duration"] = args.duration
    scenario = experiment(args.experiment, params, **settings)
    apply_sway_files(scenario, params, args)
    stem = output_stem(args.experiment, args.set, args.sway_csv, args.name, args.ground_csv, args.wind_csv)
    csv_path, png_path = plot_paths(args.out, stem, args.plot)
    announce_compile()
    if args.stream or scenario.duration > STREAM_ABOVE:
        return _run_streamed(args, params, scenario, csv_path, png_path)
    result = simulate(scenario, params, progress=not args.quiet)
    result.save_csv(csv_path)
    write_plot(result, png_path, args.plot)
    print_summary(f"{args.experiment}: {result.scenario.description}",
                  f"simulated {result.time[-1]:.2f} s in {result.wall_time:.2f} s wall (real-time factor "
                  f"{result.real_time_factor:.0f}), dt = {result.dt:.4g} s (stability bound {result.dt_max:.3g} s, "
                  f"{result.dt_limiter})",
                  *summary_of_result(result), wrote(csv_path, png_path))
    return 0


PLOTS = ("fast", "full", "none")
"""``--plot``: the figure drawn by Pillow (:mod:`.quickplot`, the default), by matplotlib, or none."""


def add_plot_arguments(parser: argparse.ArgumentParser) -> None:
    """``--plot fast|full|none`` and ``--no-plot`` (of ``run`` and ``cosim``)."""
    parser.add_argument("--plot", choices=PLOTS, default="fast",
                        help="the PNG: fast (drawn without matplotlib, default), full (matplotlib) or none")
    parser.add_argument("--no-plot", dest="plot", action="store_const", const="none", help="no PNG (--plot none)")


def plot_paths(out: str, stem: str, how: str) -> tuple[Path, Path | None]:
    """(CSV, PNG or None for ``--plot none``) of a run, from :func:`output_paths`."""
    if how == "none":
        return output_paths(out, stem, (".csv",))[0], None
    csv_path, png_path = output_paths(out, stem)
    return csv_path, png_path


def write_plot(result, png_path: Path | None, how: str = "fast", note: str | None = None) -> None:
    """Write the run's figure to ``png_path`` as ``--plot`` says: ``fast`` (:func:`.quickplot.write_png`, no
    matplotlib), ``full`` (:func:`.plot.plot_result`, matplotlib's Agg canvas) or ``none`` (nothing)."""
    if how == "none" or png_path is None:
        return
    if how == "full":
        result.plot(png_path, note=note)
    elif how == "fast":
        from .quickplot import write_png

        write_png(result, png_path, note=note)
    else:
        raise ParameterError(f"--plot {how!r}: one of {', '.join(PLOTS)}")


def wrote(csv_path: Path, png_path: Path | None, plotted: str = "") -> str:
    """The summary's last line: ``wrote CSV and PNG`` (``plotted`` after the PNG), or ``wrote CSV``."""
    return f"wrote {csv_path}" + ("" if png_path is None else f" and {png_path}{plotted}")


DEEP_CONTACT = 1e-3
"""A retainer plate pressed this far [m] into its rail (k_cr x 1 mm = 40 kN at Table 1) is beyond what a penalty
contact stands for: the run warns."""


def _warn_deep_contact(min_gap: float) -> None:
    if min_gap < -DEEP_CONTACT:
        print(f"  warning: a retainer plate is pressed {-1e3 * min_gap:.2f} mm into its rail (more than "
              f"{1e3 * DEEP_CONTACT:g} mm): the penalty contact k_cr stands for a small local deformation, so the "
              "plate forces of this run are outside what the model can claim")


STREAM_ABOVE = 600.0
"""Runs longer than this [s simulated] stream their CSV to disk piece by piece (flat memory)."""


def _run_streamed(args, params, scenario, csv_path: Path, png_path: Path) -> int:
    from .simulate import simulate_to_csv

    result = simulate_to_csv(csv_path, scenario, params, progress=not args.quiet)
    write_plot(result, png_path, args.plot)
    every = max(1, result.rows_written // result.data.shape[0])
    print_summary(f"{args.experiment}: {result.scenario.description} (streamed to disk)",
                  f"simulated {result.scenario.duration:.2f} s in {result.wall_time:.2f} s wall (real-time factor "
                  f"{result.scenario.duration / result.wall_time:.0f}), {result.rows_written} rows; F_lowpass20Hz "
                  "is computed for in-memory runs only",
                  *summary_of_extremes(result.peaks_all),
                  wrote(csv_path, png_path, f" (the plot shows {'every row' if every == 1 else f'1 row in {every}'})"))
    return 0


def _cmd_experiments(args: argparse.Namespace) -> int:
    print(_experiment_list())
    return 0


def _table(rows: list[dict], columns: tuple[str, ...], width: int = 110) -> list[str]:
    """Rows as fixed-width text columns; the last column (the description) wraps under itself."""
    import textwrap

    widths = [max(len(c), *(len(str(r[c])) for r in rows)) for c in columns[:-1]]
    indent = sum(widths) + 2 * len(widths)
    wrap = max(30, width - indent)
    out = ["  ".join(c.ljust(w) for c, w in zip(columns, widths)) + "  " + columns[-1]]
    for r in rows:
        lines = textwrap.wrap(str(r[columns[-1]]), wrap) or [""]
        out.append("  ".join(str(r[c]).ljust(w) for c, w in zip(columns, widths)) + "  " + lines[0])
        out.extend(" " * indent + line for line in lines[1:])
    return out


def _cmd_params(args: argparse.Namespace) -> int:
    def shown(rows):
        return [dict(r, default=f"{r['default']:g}" if isinstance(r["default"], float) else r["default"]) for r in rows]

    print("parameters (Parameters(NAME=...), --set NAME=VALUE, FMU parameters), SI units:")
    print("\n".join(_table(shown(parameter_table()), ("name", "default", "unit", "range", "description"))))
    print("\nscenario settings (--set NAME=VALUE; every named experiment sets its own defaults):")
    print("\n".join(_table(shown(setting_table()), ("name", "default", "unit", "range", "description"))))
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
    if args.landing is not None and not 1 <= args.landing <= params.n_landings:
        raise ParameterError(f"--landing {args.landing}: the landings are 1 ... {params.n_landings}")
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
    model, what = lin, f"the full state-space model ({lin.A.shape[0]} states)"
    if args.reduce is not None or args.tol is not None:
        from . import reduction

        if args.tol is not None and args.method != "modal":
            raise ParameterError("--tol chooses the size of a modal truncation; with --method balanced give --reduce N")
        model = (reduction.reduce(lin, args.reduce, args.method) if args.tol is None
                 else reduction.modal_truncation(lin, tol=args.tol))
        red = model.info["reduction"]
        err = red["error"]
        what = f"the {args.method}-truncated model ({model.A.shape[0]} states)"
        print(f"\nreduced to {model.A.shape[0]} states by {args.method} truncation; frequency-response error over "
              f"{red['band'][0]:g}-{red['band'][1]:g} Hz, max |H_r - H| / max |H| per channel:")
        outs, ins = err["channels"]
        print(f"  {'output':<12}" + "".join(f"{n:>17}" for n in ins))
        for o, name in enumerate(outs):
            print(f"  {name:<12}" + "".join(f"{100 * e:>16.2f}%" for e in err["error"][o]))
        if "bound" in red:
            print(f"  Hankel-singular-value bound (channels scaled to unit peak): {100 * red['bound']:.3g} %")
    for path, save in ((args.npz, model.save_npz), (args.mat, model.save_mat)):
        if path:
            save(path)
            print(f"wrote {what} (A, B, C, D, names, units, operating point) to {path}")
    return 0


def _cmd_resonance_map(args: argparse.Namespace) -> int:
    from .resonance_report import write_resonance_map

    params, settings = _params_from(args)
    if settings:
        raise ParameterError(f"resonance-map takes parameters only, not scenario settings {list(settings)}")
    if args.T1 is not None:
        params = params.replace(T1=args.T1)
    write_resonance_map(params, out_folder(args.out), n_positions=args.positions, f_max=args.fmax, n_freq=args.nfreq,
                        n_modes=args.modes)
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from . import sweep

    base: dict = {}
    for item in args.set or []:
        name, value = item.split("=", 1) if "=" in item else (item, "")
        base[name.strip()] = sweep._parse_value(value.strip())
    grids = dict(sweep.parse_grid(g) for g in args.grid or [])
    if args.table2:
        if "experiment" in grids or args.experiments:
            raise ParameterError("--table2 chooses the experiments; do not also give experiments")
        cases = [dict(c, **rest) for c in sweep.table2_cases() for rest in sweep.expand_grid(grids, base)]
    else:
        experiments = grids.pop("experiment", None) or args.experiments
        if not experiments:
            raise ParameterError("name the experiments (positional or --grid experiment=a,b) or use --table2")
        unknown = [e for e in experiments if e not in EXPERIMENTS]
        if unknown:
            raise ParameterError(f"unknown experiment {unknown[0]!r}{did_you_mean(unknown[0], EXPERIMENTS)}; "
                                 "'elevator-sway experiments' lists them")
        cases = [dict(c, experiment=e) for e in experiments for c in sweep.expand_grid(grids, base)]
    valid = set(Parameters.names()) | set(SETTING_NAMES) | {"experiment"}
    bad = sorted({k for c in cases for k in c if k not in valid})
    if bad:
        raise ParameterError(f"unknown sweep name {bad[0]!r}{did_you_mean(bad[0], valid)}; "
                             "'elevator-sway params' lists the parameters and scenario settings")
    out = out_folder(args.out)
    announce_compile()  # each worker loads the kernels this process would compile
    start = time.perf_counter()
    rows = sweep.run_sweep(cases, out, scheduler=args.scheduler, workers=args.workers, progress=not args.quiet,
                           series=args.series, use_cache=not args.no_cache)
    failed = [r for r in rows if r.get("error")]
    cached = sum(bool(r.get("cached")) for r in rows)
    print(f"{len(rows)} cases ({cached} from the cache, {len(failed)} failed) in {time.perf_counter() - start:.1f} s; "
          f"table: {sweep.write_table(rows, out)}")
    for r in failed:
        print(f"  failed: {({k: v for k, v in r.items() if k in valid})}: {r['error']}")
    if args.table2:
        for f in sweep.table2_figures(rows, out):
            print(f"  figure: {f}")
    return 1 if failed else 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="elevator-sway",
                                     description="Horizontal vibration of a high-speed elevator under building sway.")
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run a named experiment, write CSV + PNG, print the peaks",
                         formatter_class=argparse.RawDescriptionHelpFormatter,
                         description="Run a named experiment.\n\nexperiments:\n" + _experiment_list())
    run.add_argument("experiment", type=_experiment_arg, metavar="EXPERIMENT", help="experiment name (below)")
    run.add_argument("--out", default="out", help="output folder, created if missing (default: out)")
    run.add_argument("--name", help="file name of the CSV and PNG without suffix (default: the experiment's name, "
                                    "followed by the --set values and the sway file, e.g. "
                                    "stationary-bottom--A_roof=0.2)")
    run.add_argument("--set", action="append", metavar="NAME=VALUE",
                     help="override a parameter or scenario setting (repeatable); see 'elevator-sway params'")
    run.add_argument("--duration", type=float, help="simulated time [s] (default: the experiment's)")
    run.add_argument("--output-interval", type=float, help="sample spacing of the CSV [s] (default 0.005)")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    add_plot_arguments(run)
    add_sway_file_arguments(run)
    run.add_argument("--stream", action="store_true",
                     help=f"stream the CSV to disk piece by piece (automatic above {STREAM_ABOVE:g} s simulated)")
    run.set_defaults(func=_cmd_run)
    ex = sub.add_parser("experiments", help="list the named experiments",
                        description="List the named experiments (the names 'run', 'cosim', 'sweep' and 'validate' "
                                    "take) with what each one runs.")
    ex.set_defaults(func=_cmd_experiments)
    pa = sub.add_parser("params", help="list all parameters with units, defaults and ranges",
                        description="List every model parameter and scenario setting with its default, SI unit, "
                                    "allowed range and meaning: the names --set NAME=VALUE, Parameters(NAME=...) "
                                    "and the FMUs take.")
    pa.set_defaults(func=_cmd_params)
    mo = sub.add_parser("modes", help="natural frequencies, damping and mode make-up of the linearised system",
                        description="Linearise the coupled model at one car position (rope length --l or --landing, "
                                    "frozen speed --v) and list its modes: frequency, damping ratio and the share "
                                    "of kinetic energy in the rope, the car's translation and rotation, and the "
                                    "rails; --npz/--mat write the state-space matrices, --reduce N a reduced "
                                    "model for controller design.")
    mo.add_argument("--l", type=float, help="rope length [m], e.g. 167.4 (the bottom landing); give --l or --landing")
    mo.add_argument("--landing", type=int, help="or: the landing the car is parked at")
    mo.add_argument("--v", type=float, default=0.0, help="frozen car speed [m/s], > 0 going down (default 0)")
    mo.add_argument("--count", type=int, default=15, help="how many modes to list (default 15)")
    mo.add_argument("--npz", help="also write the state-space model (A, B, C, D, names, units) to this .npz file")
    mo.add_argument("--mat", help="also write it to this MATLAB .mat file")
    mo.add_argument("--reduce", type=int, metavar="N",
                    help="write a reduced model of N states instead (its frequency-response error is printed)")
    mo.add_argument("--tol", type=float, metavar="E",
                    help="or: the smallest modal truncation whose error is at most E (e.g. 0.02 for 2 %%)")
    mo.add_argument("--method", choices=("modal", "balanced"), default="modal",
                    help="reduction: modal truncation with static correction (default) or balanced truncation "
                         "(needs slycot: pip install 'elevator-sway[control]')")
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
    sw = sub.add_parser("sweep", help="run a grid of cases on Dask; one table row of measures per case",
                        description="Run every combination of the --grid values (parameters, scenario settings, "
                                    "experiments) on a local Dask cluster (all cores) or on --scheduler, cache "
                                    "finished cases, and write one table (Parquet with pyarrow, else CSV).")
    sw.add_argument("experiments", nargs="*", metavar="EXPERIMENT", help="named experiments to sweep")
    sw.add_argument("--grid", action="append", metavar="NAME=VALUES",
                    help="NAME=start:stop:step (inclusive) or NAME=v1,v2,... (repeatable; NAME may be 'experiment')")
    sw.add_argument("--table2", action="store_true", help="the paper's 20 Table 2 runs, with Figures 17-19")
    sw.add_argument("--set", action="append", metavar="NAME=VALUE", help="a fixed value for every case")
    sw.add_argument("--scheduler", help="address of a running Dask scheduler (tcp://HOST:PORT); default: local")
    sw.add_argument("--workers", type=int, help="local worker processes (default: all cores)")
    sw.add_argument("--out", default="out/sweep", help="output folder (default out/sweep)")
    sw.add_argument("--series", action="store_true", help="also keep every case's time series (CSV)")
    sw.add_argument("--no-cache", action="store_true", help="recompute cached cases")
    sw.add_argument("--quiet", action="store_true", help="no progress bar")
    sw.set_defaults(func=_cmd_sweep)
    _add_module_command(sub, "cosim", "elevator_sway.fmu.cli",
                        "co-simulate an experiment with the three FMUs (fmpy master), write CSV + PNG")
    _add_module_command(sub, "validate", "elevator_sway.validation.validate",
                        "re-run the experiments (library and FMUs) against reference/ with tolerance funnels")
    _add_module_command(sub, "report", "elevator_sway.validation.report",
                        "write the validation report: one HTML page with the paper's figures and the cross-checks")
    return parser


def _add_module_command(sub, name: str, module: str, help_text: str) -> None:
    """A subcommand implemented in its own module: ``module.add_arguments(parser)`` and ``module.run(args) -> int``."""
    import importlib

    try:
        mod = importlib.import_module(module)
    except ModuleNotFoundError as e:  # a part not built in this version: no such subcommand
        if e.name != module:
            raise
        return
    parser = sub.add_parser(name, help=help_text, description=getattr(mod, "DESCRIPTION", help_text),
                            formatter_class=argparse.RawDescriptionHelpFormatter)
    mod.add_arguments(parser)
    parser.set_defaults(func=mod.run)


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
    except BrokenPipeError:  # output piped into e.g. `head`: stop quietly
        sys.stderr.close()
        return 0
    except ModuleNotFoundError as e:  # an optional part not installed
        print(f"elevator-sway: error: {missing_message(e.name or '', f'elevator-sway {args.command}')}",
              file=sys.stderr)
        return EXIT_MISSING
    except OSError as e:
        # (a Dask scheduler that does not answer raises a plain OSError "Timed out trying to connect ...")
        network = isinstance(e, (ConnectionError, TimeoutError)) or (e.errno is None and "connect" in str(e).lower())
        print(f"elevator-sway: {'network' if network else 'file'} error: {e}", file=sys.stderr)
        return 4


if __name__ == "__main__":
    sys.exit(main())
