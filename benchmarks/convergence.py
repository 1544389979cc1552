"""Convergence of the default numerics over the named experiments (issue 15, MODEL.md §9).

For each experiment: the run at its defaults and three refined runs (dt/2: half the smallest automatic step,
held for the whole run; 2N: twice the rope segments; 2 modes: twice the rail modes), and the relative change
of each measure. The measures:

- ``rope``: peak |rope midpoint| [m];
- ``F_XX steady``: steady contact-force amplitude of shoe XX [N] (sqrt 2 x RMS of the interval-mean force in
  the steady window: the cruise of a run, the last half of a parked run; MODEL.md §9);
- ``F_XX lp``: peak of the 20 Hz low-passed contact force of shoe XX [N] while the car moves (a parked car:
  the whole run);
- ``A95 Wd``, ``max pp Wd``: the ISO 18738-1 A95 and largest peak-to-peak of the Wd-weighted car acceleration
  [m/s2] (the cruise of a run, the whole record of a parked car);
- ``impulse``: total plate impulse of the four shoes [N.s] (shown, not held to a tolerance).

A measure converges where no refinement moves it by more than its tolerance (:data:`TOLERANCE`: 1 % for the
rope, 2 % for the forces; the ride measures and the impulse have none and are only shown).

    nice -n 10 python benchmarks/convergence.py [--only NAME ...] [--jobs 2] [--markdown] [--json PATH]
                                                [--set dt_cap=1e-4 n_rail_modes=275]
    nice -n 10 python benchmarks/convergence.py --explain-down-5
    nice -n 10 python benchmarks/convergence.py --dt-sequence down-5
    nice -n 10 python benchmarks/convergence.py --candidates --jobs 2

Without ``--only``, all 25 named experiments. Prints per experiment each measure at the defaults and its change
[%] under each refinement (``--markdown``: the table of docs/convergence.md), then the wall time and the measures
that did not converge. ``--explain-down-5`` prints instead, per down-5 variant (plates removed, no rest, lower
start), the peak rope midpoint under the refinements and at dt = 0.1 ms, the plate impulse by phase and the
rope's drift from the dt = 0.1 ms run; ``--dt-sequence NAME`` the measures of NAME at fixed steps for 138 and
276 rail modes; ``--candidates`` per candidate measure in how many experiments it converges (1 %, 2 %), its
median and largest change and the worst experiments.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from elevator_sway.validation.findings import REFINEMENTS, refined_parameters

TOLERANCE = {"rope": 0.01, "force": 0.02}
"""Largest relative change [-] under any refinement for a converged measure: rope midpoint, shoe forces."""


def measure_names() -> list[str]:
    """Names of the measures, in table order."""
    from elevator_sway.measures import SHOES

    return (["rope"] + [f"F_{s} steady" for s in SHOES] + [f"F_{s} lp" for s in SHOES]
            + ["A95 Wd", "max pp Wd", "impulse"])


def tolerance(measure: str) -> float | None:
    """Convergence tolerance of a measure (relative), or None for a measure that is only shown."""
    if measure == "rope":
        return TOLERANCE["rope"]
    if measure.startswith("F_"):
        return TOLERANCE["force"]
    return None


def summary(result) -> dict[str, float]:
    """The measures of one run (see the module docstring), SI units."""
    from elevator_sway import measures, ride

    drive = result.scenario.drive
    moving = hasattr(drive, "times")
    out = {"rope": float(np.abs(result["rope.y_mid"]).max())}
    for s in measures.SHOES:
        out[f"F_{s} steady"] = measures.steady_force_amplitude(result, s)
    for s in measures.SHOES:
        t, f = measures.low_passed(result, f"shoe.J_{s}")
        m = measures.moving_mask(t, drive) if moving else np.ones(t.size, bool)
        out[f"F_{s} lp"] = float(f[m].max())
    rm = ride.ride_measures(result.time, result["car.a_y"], measures.steady_window(result) if moving else None)
    out["A95 Wd"] = rm["a_y_a95_pp_Wd"]
    out["max pp Wd"] = rm["a_y_max_pp_Wd"]
    out["impulse"] = sum(float(result[f"plate.J_{s}"][-1] - result[f"plate.J_{s}"][0]) for s in measures.SHOES)
    return out


def study(name: str, params=None, duration: float | None = None, measure=None) -> dict:
    """Run experiment ``name`` at ``params`` (default the defaults) and refined; returns a dict with ``values``
    (measure -> value at the defaults), ``change`` (refinement -> measure -> relative change [-]), ``dt`` [s],
    ``wall`` (seconds of wall time of all four runs) and the numerics used. ``measure``: the function of a run
    that gives the measures (default :func:`summary`)."""
    import elevator_sway as es

    measure = measure or summary
    start = time.perf_counter()
    base = es.simulate(name, params, duration=duration, progress=False)
    ref = measure(base)
    change = {}
    for refinement in REFINEMENTS:
        p = refined_parameters(refinement, base.dt, base.params)
        new = measure(es.simulate(name, p, duration=duration, progress=False))
        change[refinement] = {k: (new[k] / v - 1.0) if v else float("nan") for k, v in ref.items()}
    return {"name": name, "values": ref, "change": change, "dt": base.dt, "N": base.params.n_rope_segments,
            "modes": base.params.n_rail_modes, "wall": time.perf_counter() - start}


def unconverged(row: dict) -> list[tuple[str, str, float]]:
    """(measure, refinement, change) of every change beyond its measure's tolerance in a :func:`study` row."""
    out = []
    for refinement, changes in row["change"].items():
        for k, c in changes.items():
            tol = tolerance(k)
            if tol is not None and not abs(c) < tol:
                out.append((k, refinement, c))
    return out


def spread(row: dict, measure: str) -> float:
    """Spread of a measure over the default and the three refined runs: (max - min) / default [-]."""
    values = [1.0] + [1.0 + row["change"][r][measure] for r in REFINEMENTS]
    return max(values) - min(values)


def _fmt_value(k: str, v: float) -> str:
    if k == "rope":
        return f"{v:.4f} m"
    if k in ("A95 Wd", "max pp Wd"):
        return f"{1e3 * v:.1f} mm/s²"
    if k == "impulse":
        return f"{v:.4g} N s"
    return f"{v:.1f} N"


def _fmt_change(k: str, c: float, markdown: bool) -> str:
    if not np.isfinite(c):
        return "-"
    text = f"{100 * c:+.2f}"
    tol = tolerance(k)
    if tol is not None and not abs(c) < tol:
        text = f"**{text}**" if markdown else text + "!"
    return text


def print_table(rows: list[dict], markdown: bool) -> None:
    keys = measure_names()
    if markdown:
        print("| experiment | run | " + " | ".join(keys) + " |")
        print("|---|---|" + "---|" * len(keys))
        for row in rows:
            print(f"| {row['name']} | default | " + " | ".join(_fmt_value(k, row["values"][k]) for k in keys) + " |")
            for r in REFINEMENTS:
                print(f"| | {r} % | " + " | ".join(_fmt_change(k, row["change"][r][k], True) for k in keys) + " |")
        return
    width = 11
    for row in rows:
        print(f"\n{row['name']}: dt = {row['dt']:.4g} s (smallest automatic), N = {row['N']}, "
              f"modes = {row['modes']}, wall {row['wall']:.1f} s")
        print(f"  {'measure':<12}{'default':>14}" + "".join(f"{r:>{width}}" for r in REFINEMENTS) + "   (% change)")
        for k in keys:
            print(f"  {k:<12}{_fmt_value(k, row['values'][k]):>14}"
                  + "".join(f"{_fmt_change(k, row['change'][r][k], False):>{width}}" for r in REFINEMENTS))


DOWN5_CASES = {
    "down-5": ({}, {}),
    "plates removed (k_cr = 1 N/m)": ({"k_cr": 1.0}, {}),
    "no rest before the start (t_rest = 0, 5 s after arrival)": ({}, {"t_rest": 0.0, "duration": 41.0}),
    "start below the lift-off zone (l_total = 110 m, t_total = 28 s)": ({}, {"l_total": 110.0, "t_total": 28.0}),
}
"""The down-5 variants of :func:`explain_down5`: label -> (parameter changes, scenario settings)."""


def explain_down5(cases: dict | None = None) -> list[dict]:
    """Why down-5's peak rope midpoint moves under refinement: for each variant of :data:`DOWN5_CASES`, the peak
    [m] at the defaults, dt/2, 2N, 2 modes and dt = 0.1 ms, its spread [-], its time [s], the plate impulse [N.s]
    by phase (parked before the start, acceleration, cruise, deceleration, parked after arrival) and how far
    the rope midpoint of the default run has drifted from the dt = 0.1 ms run by the end of each phase [m]."""
    import elevator_sway as es
    from elevator_sway.measures import SHOES

    out = []
    for label, (changes, settings) in (cases or DOWN5_CASES).items():
        p = es.Parameters(**changes)
        base = es.simulate("down-5", p, progress=False, **settings)
        runs = {"default": base}
        for refinement in REFINEMENTS:
            runs[refinement] = es.simulate("down-5", refined_parameters(refinement, base.dt, p),
                                           progress=False, **settings)
        runs["dt = 0.1 ms"] = es.simulate("down-5", p.replace(dt=1e-4), progress=False, **settings)
        peaks = {k: float(np.abs(r["rope.y_mid"]).max()) for k, r in runs.items()}
        d = base.scenario.drive
        tt = d.times
        ends = {"parked before": d.t_start, "acceleration": d.t_start + 2 * tt.t_j + tt.t_a,
                "cruise": d.t_start + 2 * tt.t_j + tt.t_a + tt.t_v, "deceleration": d.t_end, "parked after": base.time[-1]}
        t = base.time
        jt = sum(base[f"plate.J_{s}"] for s in SHOES)
        impulse, drift, t0 = {}, {}, 0.0
        gap = np.abs(base["rope.y_mid"] - runs["dt = 0.1 ms"]["rope.y_mid"])
        for phase, t1 in ends.items():
            impulse[phase] = float(np.interp(t1, t, jt) - np.interp(t0, t, jt))
            drift[phase] = float(gap[t <= t1 + 1e-9].max())
            t0 = t1
        values = np.array(list(peaks.values()))
        out.append({"case": label, "peaks": peaks, "spread": float((values.max() - values.min()) / values[0]),
                    "t_peak": float(t[np.argmax(np.abs(base["rope.y_mid"]))]), "t_end": d.t_end,
                    "impulse": impulse, "drift": drift})
    return out


def print_down5(rows: list[dict]) -> None:
    for row in rows:
        print(f"\n{row['case']}: peak rope midpoint at t = {row['t_peak']:.2f} s (arrival {row['t_end']:g} s), "
              f"spread {100 * row['spread']:.2f} %")
        print("  " + ", ".join(f"{k} {v:.4f} m" for k, v in row["peaks"].items()))
        print("  plate impulse [N s] by phase: " + ", ".join(f"{k} {v:.0f}" for k, v in row["impulse"].items()))
        print("  max |rope midpoint, default - dt 0.1 ms| [mm] up to the end of: "
              + ", ".join(f"{k} {1e3 * v:.1f}" for k, v in row["drift"].items()))


def candidates(result) -> dict[str, float]:
    """Other measures tried as converging replacements (``--candidates``), SI units: ``rope RMS`` (RMS of the rope
    midpoint over the run [m]); per shoe ``roller`` (the steady amplitude over the output intervals without plate
    contact at that shoe [N]), ``MAD`` (median |F - median F| / sin 45° in the steady window: a sine's amplitude,
    blind to rare impacts [N]) and ``lp q95`` (95th percentile of the 20 Hz low-passed force while moving [N]);
    ``impulse moving`` (plate impulse of the four shoes while moving [N.s])."""
    from elevator_sway import measures

    drive = result.scenario.drive
    moving = hasattr(drive, "times")
    t = result.time
    y = result["rope.y_mid"]
    out = {"rope RMS": float(np.sqrt(np.mean(y**2)))}
    a, b = measures.steady_window(result)
    for s in measures.SHOES:
        tm, f = measures.interval_mean_force(result, f"shoe.J_{s}")
        m = (tm >= a) & (tm <= b)
        free = m & (np.diff(result[f"plate.J_{s}"]) == 0)
        out[f"F_{s} roller"] = float(np.sqrt(2.0) * np.std(f[free])) if free.sum() > 1 else float("nan")
        out[f"F_{s} MAD"] = float(np.median(np.abs(f[m] - np.median(f[m]))) / np.sin(np.pi / 4))
        tl, fl = measures.low_passed(result, f"shoe.J_{s}")
        ml = measures.moving_mask(tl, drive) if moving else np.ones(tl.size, bool)
        out[f"F_{s} lp q95"] = float(np.quantile(fl[ml], 0.95))
    t0, t1 = (drive.t_start, drive.t_end) if moving else (t[0], t[-1])
    out["impulse moving"] = sum(float(np.interp(t1, t, result[f"plate.J_{s}"]) - np.interp(t0, t, result[f"plate.J_{s}"]))
                                for s in measures.SHOES)
    return out


def _study_candidates(name: str) -> dict:
    return study(name, measure=candidates)


def print_candidates(rows: list[dict]) -> None:
    """Per candidate (all shoes together): how many experiments it converges in (1 % and 2 %), the median and
    largest change, and the worst experiments."""
    groups: dict[str, list[str]] = {}
    for k in rows[0]["values"]:
        groups.setdefault(k.split(" ", 1)[1] if k.startswith("F_") else k, []).append(k)
    print(f"{'candidate':<16}{'< 1 %':>7}{'< 2 %':>7}{'median %':>10}{'max %':>8}   worst")
    for g, keys in groups.items():
        worst = [(r["name"], 100 * max(abs(r["change"][x][k]) for x in r["change"] for k in keys)) for r in rows]
        worst = [(n, w if np.isfinite(w) else np.inf) for n, w in worst]
        ws = np.array([w for _, w in worst])
        print(f"{g:<16}{int((ws < 1).sum()):>7}{int((ws < 2).sum()):>7}{np.median(ws):>10.2f}{ws.max():>8.2f}   "
              + ", ".join(f"{n} {w:.1f}" for n, w in sorted(worst, key=lambda x: -x[1])[:3]))


def dt_sequence(name: str, dts=(0.0, 2e-4, 1e-4, 5e-5), modes=(138, 276)) -> list[dict]:
    """The measures of experiment ``name`` at fixed steps ``dts`` [s] (0 = automatic) for each rail mode count:
    rows of (modes, dt used [s], measures)."""
    import warnings

    import elevator_sway as es

    rows = []
    for m in modes:
        for dt in dts:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # "dt does not divide output_interval": the step used is printed
                r = es.simulate(name, es.Parameters(n_rail_modes=m, dt=dt), progress=False)
            rows.append({"modes": m, "dt": r.dt, "values": summary(r)})
    return rows


def map_experiments(fn, names: list[str], jobs: int) -> list:
    """``[fn(name) for name in names]``, in ``jobs`` parallel processes when jobs > 1."""
    if jobs == 1:
        return [fn(n) for n in names]
    with ProcessPoolExecutor(min(jobs, len(names))) as pool:
        return list(pool.map(fn, names))


def main(argv: list[str] | None = None) -> int:
    from elevator_sway.experiments import EXPERIMENTS, experiment_names

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="+", metavar="NAME", help="these experiments only (default: all 25)")
    ap.add_argument("--jobs", type=int, default=1, help="experiments run in parallel processes (default 1)")
    ap.add_argument("--markdown", action="store_true", help="print the table as markdown (docs/convergence.md)")
    ap.add_argument("--json", metavar="PATH", help="also write the rows to this JSON file")
    ap.add_argument("--set", nargs="+", metavar="NAME=VALUE", default=[],
                    help="other base numerics (e.g. dt_cap=1e-4 n_rail_modes=275); the refinements start from them")
    ap.add_argument("--explain-down-5", action="store_true",
                    help="instead: why down-5's peak rope midpoint moves (plates removed, no rest, lower start)")
    ap.add_argument("--dt-sequence", metavar="NAME",
                    help="instead: the measures of NAME at dt = auto, 0.2, 0.1, 0.05 ms with 138 and 276 rail modes")
    ap.add_argument("--candidates", action="store_true",
                    help="instead: how well the other measures tried (rope RMS, roller-only, MAD, q95) converge")
    args = ap.parse_args(argv)
    if args.jobs < 1:
        ap.error(f"--jobs = {args.jobs} must be >= 1")
    if args.candidates:
        start = time.perf_counter()
        rows = map_experiments(_study_candidates, args.only or experiment_names(), args.jobs)
        print_candidates(rows)
        print(f"\n{len(rows)} experiments in {time.perf_counter() - start:.1f} s wall")
        return 0
    if args.dt_sequence:
        keys = measure_names()
        print(f"{args.dt_sequence}\n{'modes':>6}{'dt [ms]':>9}" + "".join(f"{k:>12}" for k in keys))
        for row in dt_sequence(args.dt_sequence):
            print(f"{row['modes']:>6}{1e3 * row['dt']:>9.4f}" + "".join(f"{row['values'][k]:>12.5g}" for k in keys))
        return 0
    if args.explain_down_5:
        start = time.perf_counter()
        print_down5(explain_down5())
        print(f"\n{time.perf_counter() - start:.1f} s wall")
        return 0
    # all 25 of the paper (the sine and the runs), not the quake experiments of issue 17
    names = args.only or [n for n in experiment_names() if EXPERIMENTS[n].has_fmu_equivalent]
    unknown = [n for n in names if n not in experiment_names()]
    if unknown:
        ap.error(f"unknown experiment(s) {unknown}; known: {', '.join(experiment_names())}")
    import functools

    from elevator_sway.cli import parse_sets
    from elevator_sway.parameters import ParameterError, Parameters

    try:
        changes, settings = parse_sets(args.set)
        if settings:
            raise ParameterError(f"--set {', '.join(settings)}: a scenario setting; the study varies parameters only")
        base_params = Parameters(**changes)
    except ParameterError as exc:
        ap.error(str(exc))
    run = functools.partial(study, params=base_params) if changes else study
    start = time.perf_counter()
    rows = map_experiments(run, names, args.jobs)
    wall = time.perf_counter() - start
    if args.json:
        import json

        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1)
    print_table(rows, args.markdown)
    print(f"\n{len(rows)} experiments, 4 runs each, in {wall:.1f} s wall ({args.jobs} job(s), "
          f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f})")
    bad = [(row["name"], *u) for row in rows for u in unconverged(row)]
    if bad:
        print(f"not converged (rope {100 * TOLERANCE['rope']:g} %, forces {100 * TOLERANCE['force']:g} %):")
        for name, k, r, c in bad:
            print(f"  {name:<18} {k:<12} {r:<8} {100 * c:+.2f} %")
    else:
        print("every rope and force measure converged")
    return 0


if __name__ == "__main__":
    sys.exit(main())
