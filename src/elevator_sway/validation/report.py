"""``elevator-sway report``: one self-contained HTML page with the paper's Figures 8-19, findings and cross-checks.

The page (``OUT/report.html``, every figure embedded as a base64 PNG) holds:

1. the paper's findings (MODEL.md §10, the captions of Figs 8-19), each with the
   numbers this model gives and a PASS/FAIL computed from the runs here, never
   written in; where the model does not reproduce a finding the page says so and
   gives the reason documented in README.md / docs/model.md;
2. Figures 8-19 drawn from this model (8: against the OpenSees FE cross-check
   when that is available; 17-19: :func:`elevator_sway.sweep.table2_figures`);
3. the cross-checks (OpenSees FE, stiff scipy solver), analytic checks (Bessel
   string, rigid car on its shoe springs, static rail deflection), the
   validation funnels, and the run times.

This module is the command and the order of work (:func:`build_report`); the parts are modules of their own:

- :mod:`.external`: each cross-check and the validation in its own process with a time limit; a missing
  module, an error or a timeout becomes a "not available: <reason>" section;
- :mod:`.findings`: one function per paper figure in a registry, computing that figure's findings with the
  criteria that ``tests/test_findings.py`` uses too;
- :mod:`.checks`: the analytic checks;
- :mod:`.page`: the HTML.

Module-level imports stay cheap: the command line imports this module to build
its parser; numpy, matplotlib and the simulations load inside :func:`run`.
"""
from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

from .checks import CheckTable, check_car, check_rail, check_rope
from .external import ExternalJob
from .findings import Finding, findings
from .page import PAPER_FIGURES, render_page

__all__ = ["DESCRIPTION", "add_arguments", "run", "build_report", "model_runs", "Finding", "PAPER_FIGURES"]

DESCRIPTION = ("Write one self-contained HTML page (figures embedded as PNG) that reproduces the paper's Figures "
               "8-19 from this model, states each of the paper's findings with a PASS/FAIL computed from the runs, "
               "and renders the cross-checks (OpenSees FE, stiff solver), the analytic checks, the validation "
               "funnels and the run times.\n\n"
               "--quick runs the paper's cases in full (they take seconds) but shortens the cross-checks, uses the "
               "fast validation subset with the library runner only, and limits every external part to "
               "--timeout seconds (default 45 s quick, 3600 s full).")

def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``elevator-sway report``."""
    parser.add_argument("--out", default="out/report",
                        help="output folder (default out/report); writes report.html and findings.json")
    parser.add_argument("--quick", action="store_true",
                        help="short cross-checks, fast validation subset (for tests, about a minute)")
    parser.add_argument("--skip-crosschecks", action="store_true",
                        help="leave out the OpenSees and stiff-solver cross-checks and the validation funnels")
    parser.add_argument("--timeout", type=float,
                        help="time limit of each cross-check and of the validation [s] (default 45 quick, 3600 full)")
    parser.add_argument("--crosscheck-duration", type=float,
                        help="simulated time of the cross-checks [s] (default 8 quick; full: each one's own default)")


def run(args: argparse.Namespace) -> int:
    """Build the report; prints where it is and the findings' tally. Returns the exit status (0)."""
    from ..cli import out_folder

    path, summary = build_report(out_folder(args.out), quick=args.quick, skip_crosschecks=args.skip_crosschecks,
                                 timeout=args.timeout, crosscheck_duration=args.crosscheck_duration)
    print(f"wrote {path} in {summary['wall_time']:.1f} s: findings {summary['PASS']} pass, {summary['FAIL']} fail, "
          f"{summary['N/A']} not available; sections not available: {', '.join(summary['unavailable']) or 'none'}")
    return 0


def model_runs() -> tuple[dict, list[dict]]:
    """Every run the figures and findings need, with their run times."""
    import elevator_sway as es

    runs, times = {}, []

    def go(key, name, params=None, note=""):
        start = time.perf_counter()
        r = es.simulate(name, params, progress=False)
        runs[key] = r
        times.append({"run": name + note, "simulated_s": float(r.time[-1] - r.time[0]), "wall_s": r.wall_time,
                      "call_s": time.perf_counter() - start, "rtf": r.real_time_factor, "dt": r.dt,
                      "steps": r.steps})
        return r

    for where in ("bottom", "middle", "top"):
        go(where, f"stationary-{where}")
    go("up-5", "up-5")
    go("down-5", "down-5")
    go("up-5 without sway", "up-5", es.Parameters(A_roof=0.0), " (A_roof = 0: no sway)")
    for case in range(1, 11):
        for d in ("up", "down"):
            go(f"table2-{case}-{d}", f"table2-{case}-{d}")
    return runs, times


def build_report(out: Path, quick: bool = False, skip_crosschecks: bool = False, timeout: float | None = None,
                 crosscheck_duration: float | None = None) -> tuple[Path, dict]:
    """Run everything and write ``out/report.html``; returns (path, summary counts and wall time)."""
    import tempfile

    import elevator_sway as es
    from elevator_sway import sweep

    from . import figures

    start = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    timeout = timeout if timeout is not None else (45.0 if quick else 3600.0)
    # quick: 8 s simulated; full: each cross-check's own default duration, unless given
    duration = crosscheck_duration if crosscheck_duration is not None else (8.0 if quick else None)
    section_times: list[dict] = []

    jobs = {}
    if not skip_crosschecks:  # start the external parts first: they run beside the model's runs
        logs = out / "logs"
        logs.mkdir(exist_ok=True)
        few = {"cases": ("stationary-bottom",)} if quick else {}  # quick: the paper's Figure 8 case only
        if duration is not None:
            few["duration"] = duration
        from ..fmu import default_fmu_dir

        fmu_dir = default_fmu_dir()  # the source tree's FMUs, wherever we run
        # quick: the FE model needs about 8 ms of CPU per simulated ms, so it gets 3 s to finish in its limit
        fe = dict(few, **({"duration": 3.0} if quick and crosscheck_duration is None else {}))
        parts = (("fe", "OpenSees FE cross-check", "elevator_sway.validation.fe_opensees", "crosscheck", fe),
                 ("stiff", "stiff-solver cross-check", "elevator_sway.validation.stiff", "crosscheck",
                  dict(few, **({"refinements": 0} if quick else {}))),
                 ("validate", "validation", "elevator_sway.validation.validate", "run_validation",
                  dict({"out": str(out / "validation"), "subset": "fast" if quick else "full",
                        "runners": ("library",) if quick else ("library", "fmu"), "max_plots": 12},
                       **({"fmu_dir": str(fmu_dir)} if fmu_dir.is_dir() else {}))))
        for key, name, module, function, kwargs in parts:
            jobs[key] = ExternalJob(name, module, function, kwargs, timeout, str(logs / f"{key}.log"))

    t0 = time.perf_counter()
    runs, run_times = model_runs()
    section_times.append({"part": "model runs (paper's cases, full durations)", "wall_s": time.perf_counter() - t0})

    t0 = time.perf_counter()
    table2_rows = [dict(sweep.case_measures(runs[f"table2-{c}-{d}"]), experiment=f"table2-{c}-{d}")
                   for c in range(1, 11) for d in ("up", "down")]
    images: dict[int, str] = {}
    for number, where in ((9, "bottom"), (10, "middle"), (11, "top")):
        images[number] = figures.png_base64(figures.figure_parked(runs[where], number, where))
    images[12] = figures.png_base64(figures.figure12(runs))
    images[13] = figures.png_base64(figures.figure13(runs["up-5"].scenario.drive, t_rest=2.0))
    images[14] = figures.png_base64(figures.figure14(runs["up-5"], runs["down-5"]))
    images[15] = figures.png_base64(figures.figure15(runs["up-5"], runs["down-5"]))
    images[16] = figures.png_base64(figures.figure16(runs["up-5"], runs["down-5"]))
    with tempfile.TemporaryDirectory() as tmp:
        files = sweep.table2_figures(table2_rows, Path(tmp))
        for number, f in zip((17, 18, 19), files[:3]):
            images[number] = figures.file_base64(f)
        extra_ride = figures.file_base64(files[3]) if len(files) > 3 else ""
    section_times.append({"part": "figures 9-19", "wall_s": time.perf_counter() - t0})

    t0 = time.perf_counter()
    p = es.Parameters()
    checks = []
    from threadpoolctl import threadpool_limits

    linear_models: dict = {}
    # one BLAS thread: on a shared machine a threaded eigensolver can run ten times slower than a single thread
    with threadpool_limits(limits=1, user_api="blas"):
        for make in (lambda: check_rope(p, quick, linear_models), lambda: check_car(p, linear_models),
                     lambda: check_rail(p)):
            try:
                checks.append(make())
            except Exception as e:  # noqa: BLE001 - one broken check must not lose the page
                checks.append(CheckTable("analytic check failed to run", f"{type(e).__name__}: {e}", [], []))
    section_times.append({"part": "analytic checks", "wall_s": time.perf_counter() - t0})

    t0 = time.perf_counter()
    ext = {k: j.result() for k, j in jobs.items()}
    section_times.append({"part": "waiting for the cross-checks and the validation (they ran beside the above)",
                          "wall_s": time.perf_counter() - t0})
    for e in ext.values():
        section_times.append({"part": f"{e.name} (own process)", "wall_s": e.wall_time})

    fe = ext.get("fe")
    fe_series = None
    if fe is not None and fe.ok and isinstance(fe.value, dict):
        series = fe.value.get("series") or {}
        key = next((k for k in series if "bottom" in str(k)), None)
        fe_series = series.get(key) if key else None
    images[8] = figures.png_base64(figures.figure8(runs["bottom"], fe_series, "OpenSees FE"))

    t0 = time.perf_counter()
    found = findings(runs, table2_rows, fe)
    section_times.append({"part": "findings", "wall_s": time.perf_counter() - t0})

    t0 = time.perf_counter()
    page = render_page(quick, found, images, extra_ride, checks, ext, run_times, section_times, start, duration, timeout)
    path = out / "report.html"
    tmp_path = path.with_suffix(".html.part")
    tmp_path.write_text(page.replace("@@WALL@@", f"{time.perf_counter() - start:.1f}"), encoding="utf-8")
    os.replace(tmp_path, path)
    import dataclasses
    import json

    (out / "findings.json").write_text(json.dumps([dataclasses.asdict(f) for f in found], indent=1), encoding="utf-8")
    summary = {s: sum(f.status == s for f in found) for s in ("PASS", "FAIL", "N/A")}
    summary["unavailable"] = [e.name for e in ext.values() if not e.ok]
    if skip_crosschecks:
        summary["unavailable"].append("cross-checks and validation (skipped)")
    summary["wall_time"] = time.perf_counter() - start
    return path, summary
