"""``elevator-sway validate``: re-run every reference experiment (library and FMUs) and compare with reference/.

Each experiment in ``reference/`` is re-run from its experiment file (same
parameters, output interval and scenario settings), through the library
(:func:`elevator_sway.simulate`) and through the FMUs
(:func:`elevator_sway.fmu.master.cosimulate`, communication step
:data:`~elevator_sway.validation.reference.FMU_STEP`). Every signal of the
experiment file's ``funnel`` is compared with its reference by a tolerance
funnel (:mod:`.funnel`, pyfunnel; pass/fail read from its errors.csv). The out
folder gets ``summary.csv``, ``summary.json``, ``report.md`` and, per failing
signal, a PNG of the funnel (``plots/<experiment>/<runner>/<signal>.png``)
beside pyfunnel's CSVs (``funnel/...``).

Exit status: 0 every requested comparison ran and passed; 1 some signal left
its funnel or a run failed; 5 everything that ran passed but a requested
runner could not run (FMUs not built, fmpy or the co-simulation module
missing), listed as SKIPPED with the reason; ``--allow-skip`` turns that 5
into 0. Bad arguments or a malformed reference exit 2.

Module imports are cheap; pyfunnel, fmpy and the co-simulation load inside the functions.
"""
from __future__ import annotations

import argparse
import csv
import importlib
import importlib.util
import inspect
import json
import math
import os
import shutil
import sys
import time
from pathlib import Path
from typing import Any

from ..fmu import default_fmu_dir

__all__ = ["DESCRIPTION", "add_arguments", "run", "run_validation", "compare_case", "run_case", "fmu_availability",
           "default_fmu_dir", "exit_status",
           "write_summary", "RUNNERS", "EXIT_PASS", "EXIT_FAIL", "EXIT_SKIPPED", "ROW_FIELDS"]

RUNNERS = ("library", "fmu")
EXIT_PASS, EXIT_FAIL, EXIT_USAGE, EXIT_SKIPPED = 0, 1, 2, 5

DESCRIPTION = """Re-run every experiment of reference/ through the library and through the FMUs and compare each
output with its reference by a tolerance funnel (pyfunnel): relative and absolute tolerance in y, 1 ms in time
(one communication step for the FMU runs), per signal from the experiment file. Raw impact peaks (shoe.F_*,
plate.P_*, car.a_y) do not converge and get a wide funnel; the cumulative impulses (shoe.J_*, plate.J_*) and
the 5 Hz low-passed impact forces (shoe.F_lp_*, plate.P_lp_*) carry the tight check (MODEL.md section 9).

Writes summary.csv, summary.json and report.md to --out, with a plot of the funnel for every failing signal.

exit status:
  0  every requested comparison ran and passed
  1  a signal left its funnel, or a run failed
  2  bad arguments or a malformed reference
  5  all that ran passed, but a runner could not run (e.g. FMUs not built): SKIPPED lines name why;
     --allow-skip makes this 0; or pyfunnel is not installed (pip install 'elevator-sway[validate]')

full run:     elevator-sway validate
fast subset:  elevator-sway validate --fast            (stationary-bottom and up-5)
references:   python -m elevator_sway.validation.reference --regenerate --reason "..."
"""

ROW_FIELDS = ("experiment", "runner", "signal", "kind", "unit", "status", "passed", "max_error", "max_error_rel",
              "max_difference", "max_difference_rel", "t_max_error", "points_outside", "tol_y", "atol_y", "rtol_y",
              "atol_t", "reason", "plot", "funnel_dir", "run_wall_time")
"""Columns of summary.csv (and keys of every row of :func:`run_validation`)."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``elevator-sway validate``."""
    parser.add_argument("--out", default="out/validate", help="output folder (default out/validate)")
    parser.add_argument("--reference", metavar="DIR", help="reference folder (default: reference/ of the source tree)")
    parser.add_argument("--fast", action="store_true", help="only the fast subset (stationary-bottom, up-5)")
    parser.add_argument("--runner", default="library,fmu", metavar="LIST",
                        help="comma-separated runners: library, fmu (default both)")
    parser.add_argument("--fmu-dir", metavar="DIR", help="where the FMUs are (default: build/fmu of the source tree)")
    parser.add_argument("--experiment", action="append", metavar="NAME",
                        help="only this experiment (repeatable; default every reference)")
    parser.add_argument("--allow-skip", action="store_true",
                        help="a runner that cannot run (FMUs not built) does not change the exit status")
    parser.add_argument("--max-plots", type=int, metavar="N",
                        help="at most N funnel plots in all (default: one per failing signal)")
    parser.add_argument("--quiet", action="store_true", help="only the summary line and the failures")


def _parse_runners(text: str) -> tuple[str, ...]:
    runners = tuple(r.strip() for r in text.split(",") if r.strip())
    bad = [r for r in runners if r not in RUNNERS]
    if not runners or bad:
        raise ValueError(f"--runner {text!r}: choose from {', '.join(RUNNERS)} (comma-separated)")
    return tuple(dict.fromkeys(runners))


def fmu_availability(fmu_dir: str | Path | None = None) -> tuple[bool, str]:
    """(True, '') when the FMU runs can go ahead, else (False, why not)."""
    fmu_dir = Path(fmu_dir) if fmu_dir is not None else default_fmu_dir()
    if importlib.util.find_spec("fmpy") is None:
        return False, "fmpy is not installed (pip install fmpy)"
    fmus = sorted(fmu_dir.glob("*.fmu")) if fmu_dir.is_dir() else []
    if not fmus:
        return False, f"no FMUs in {fmu_dir} (build them first)"
    try:
        _cosimulate()
    except ImportError as e:
        return False, str(e)
    return True, ""


def _cosimulate():
    """The co-simulation master, :func:`elevator_sway.fmu.master.cosimulate` (ImportError without fmpy)."""
    from ..fmu.master import cosimulate

    return cosimulate


def run_case(case, runner: str, fmu_dir: str | Path | None = None):
    """Re-run one reference case with ``runner``; returns the Result (columns by name, ``.time``)."""
    from ..parameters import Parameters

    params = Parameters(**case.parameters)
    if runner == "library":
        from ..simulate import simulate

        return simulate(case.experiment, params, duration=case.stop, progress=False, **case.settings)
    if runner == "fmu":
        from ..experiments import EXPERIMENTS
        from .reference import FMU_STEP

        fmu_dir = Path(fmu_dir) if fmu_dir is not None else default_fmu_dir()
        cosimulate = _cosimulate()
        kwargs = {"duration": case.stop, "step": FMU_STEP, "fmu_dir": str(fmu_dir), "progress": False}
        accepted = inspect.signature(cosimulate).parameters
        if "output_interval" in accepted:  # rows on the reference's grid (a multiple of the step)
            kwargs["output_interval"] = case.output_interval
        if any(p.kind is p.VAR_KEYWORD for p in accepted.values()):
            kwargs.update(case.settings)
        else:
            exp = EXPERIMENTS[case.experiment]
            current = {k: getattr(exp.settings, k) for k in case.settings}
            if current != case.settings:
                raise ValueError(f"the reference's scenario settings {case.settings} differ from {case.experiment!r}'s "
                                 f"current ones {current}, and this cosimulate takes no settings")
        return cosimulate(case.experiment, params, **kwargs)
    raise ValueError(f"unknown runner {runner!r}; choose from {', '.join(RUNNERS)}")


FMU_TIMEOUT = 3600.0
"""Wall-time limit of one isolated FMU run [s]."""

_CHILD = "import sys; from elevator_sway.validation.validate import _fmu_child; sys.exit(_fmu_child(sys.argv[1], sys.argv[2]))"


class _Columns:
    """A Result look-alike read back from an isolated run: ``columns``, ``result[name]``, ``time``."""

    def __init__(self, columns: list[str], data) -> None:
        self.columns, self._data = list(columns), data

    def __getitem__(self, name: str):
        return self._data[:, self.columns.index(name)]

    @property
    def time(self):
        return self["time"]


def _fmu_child(spec_path: str, out_path: str) -> int:
    """Child process of an isolated FMU run: run the case described in ``spec_path``, write the columns to ``out_path``."""
    import types

    import numpy as np

    spec = json.loads(Path(spec_path).read_text(encoding="utf-8"))
    case = types.SimpleNamespace(**{k: spec[k] for k in ("experiment", "parameters", "settings", "stop", "output_interval")})
    try:
        result = run_case(case, "fmu", spec["fmu_dir"])
    except Exception as e:  # reported to the parent on the last stderr line
        print(f"{type(e).__name__}: {e}", file=sys.stderr)
        return 1
    part = Path(out_path + ".part")
    with part.open("wb") as fh:
        np.savez(fh, columns=np.array(list(result.columns)), data=np.column_stack([result[c] for c in result.columns]))
    os.replace(part, out_path)
    return 0


def _run_isolated(case, fmu_dir: Path, timeout: float = FMU_TIMEOUT):
    """Run one FMU case in its own process; (result or None, problem ('' if the process ended cleanly)).

    A crash of the FMU runtime (or anything it loads) cannot take the validation down with it, and a process that
    crashes even after writing its result is reported, not hidden.
    """
    import subprocess
    import tempfile

    import numpy as np

    with tempfile.TemporaryDirectory(prefix="validate-fmu-") as tmp:
        spec = Path(tmp) / "case.json"
        out = Path(tmp) / "result.npz"
        spec.write_text(json.dumps({"experiment": case.experiment, "parameters": case.parameters, "settings": case.settings,
                                    "stop": case.stop, "output_interval": case.output_interval,
                                    "fmu_dir": str(fmu_dir)}), encoding="utf-8")
        try:
            proc = subprocess.run([sys.executable, "-c", _CHILD, str(spec), str(out)], capture_output=True, text=True,
                                  timeout=timeout)
        except subprocess.TimeoutExpired:
            return None, f"the FMU run did not finish within {timeout:g} s"
        result = None
        if out.is_file():
            with np.load(out) as z:
                result = _Columns([str(c) for c in z["columns"]], z["data"])
        if proc.returncode == 0 and result is not None:
            return result, ""
        last = (proc.stderr.strip().splitlines() or [""])[-1][:300]
        how = f"signal {-proc.returncode}" if proc.returncode < 0 else f"exit status {proc.returncode}"
        when = "after writing its result" if result is not None else "before writing a result"
        return result, f"the FMU run's process ended with {how} {when}" + (f": {last}" if last else "")


def _columns_of(result) -> tuple[Any, dict[str, Any]]:
    import numpy as np

    names = list(result.columns)
    cols = {n: np.asarray(result[n], dtype=float) for n in names}
    if "time" not in cols:
        raise ValueError("the result has no 'time' column")
    return cols["time"], cols


def _row(case, runner: str, signal: str, **values) -> dict[str, Any]:
    row = {k: "" for k in ROW_FIELDS}
    row.update(experiment=case.experiment if hasattr(case, "experiment") else str(case), runner=runner, signal=signal)
    row.update(values)
    return row


def _safe(name: str) -> str:
    return "".join(c if c.isalnum() or c in "._-" else "_" for c in name)


def compare_case(case, result, runner: str, out: str | Path, keep: str = "failed", wall_time: float = math.nan,
                 plots: bool | int = True) -> list[dict[str, Any]]:
    """Compare every funnel signal of a reference case with ``result``; one row per signal (see :data:`ROW_FIELDS`).

    ``result``: anything with ``columns`` and ``result[name]`` (a library or
    co-simulation Result). A signal the result lacks fails. Failing signals keep
    pyfunnel's CSVs under ``out/funnel/<experiment>/<runner>/<signal>/`` and get
    a PNG under ``out/plots/...`` (``plots=False``: no PNG; an integer: at most that many).
    """
    from .funnel import DERIVED, compare_signal, derived_signals, plot_funnel_png

    out = Path(out)
    columns, data = case.load_csv()
    ref = {n: data[:, i] for i, n in enumerate(columns)}
    t_ref = ref["time"]
    t_test, test = _columns_of(result)
    ref_derived = derived_signals(t_ref, ref)
    test_derived = derived_signals(t_ref, test, t_source=t_test)
    budget = (math.inf if plots else 0) if isinstance(plots, bool) else int(plots)
    rows = []
    for signal, entry in case.funnel.items():
        tol_entry = entry.get(runner) or entry["library"]
        base = {"kind": entry.get("kind", ""), "unit": entry.get("unit", ""), "run_wall_time": wall_time,
                "atol_y": tol_entry["atol_y"], "rtol_y": tol_entry["rtol_y"], "atol_t": tol_entry["atol_t"]}
        if tol_entry.get("compare") is False:
            rows.append(_row(case, runner, signal, status="not-compared", passed=None,
                             reason=tol_entry.get("why", "switched off in the experiment file"), **base))
            continue
        if signal in DERIVED:
            source = DERIVED[signal]
            if signal not in ref_derived:
                raise ValueError(f"{case.csv_path}: no column {source!r} to derive {signal} from")
            if signal not in test_derived:
                rows.append(_row(case, runner, signal, status="fail", passed=False,
                                 reason=f"the {runner} run has no output {source} (needed for {signal})", **base))
                continue
            (t_r, y_r), (t_t, y_t) = ref_derived[signal], test_derived[signal]
        else:
            if signal not in ref:
                raise ValueError(f"{case.csv_path}: no column {signal!r}, which its funnel lists")
            if signal not in test:
                rows.append(_row(case, runner, signal, status="fail", passed=False,
                                 reason=f"the {runner} run has no output {signal}", **base))
                continue
            t_r, y_r, t_t, y_t = t_ref, ref[signal], t_test, test[signal]
        where = Path(_safe(case.experiment)) / runner / _safe(signal)
        res = compare_signal(t_r, y_r, t_t, y_t, case.tolerance(signal, runner), keep_dir=out / "funnel" / where,
                             keep=keep)
        plot = ""
        if not res.passed and res.funnel_dir is not None and budget > 0:
            budget -= 1
            title = (f"{case.experiment} [{runner}] {signal}: {res.points_outside} point(s) outside, max "
                     f"{res.max_error:.3g} {entry.get('unit', '')} beyond a half-width of {res.tol_y:.3g}")
            plot = str(plot_funnel_png(res.funnel_dir, out / "plots" / where.parent / f"{where.name}.png", title,
                                       entry.get("unit", "")))
        rows.append(_row(case, runner, signal, status="pass" if res.passed else "fail", passed=res.passed,
                         max_error=res.max_error, max_error_rel=res.max_error_rel, max_difference=res.max_difference,
                         max_difference_rel=res.max_difference_rel, t_max_error=res.t_max_error,
                         points_outside=res.points_outside, tol_y=res.tol_y, reason=res.reason, plot=plot,
                         funnel_dir=str(res.funnel_dir) if res.funnel_dir else "", **base))
    return rows


def run_validation(out: str | Path, subset: str = "full", runners=RUNNERS, reference_dir: str | Path | None = None,
                   fmu_dir: str | Path | None = None, experiments=None, progress: bool = False,
                   write: bool = True, max_plots: int | None = None, isolate_fmu: bool = True) -> list[dict[str, Any]]:
    """Re-run the reference experiments with each runner and compare; returns one row per (experiment, runner, signal).

    Parameters
    ----------
    out : path
        Output folder: summary.csv, summary.json, report.md, plots/ and funnel/ of the failing signals.
    subset : {"full", "fast"}
        Every reference case, or :data:`~elevator_sway.validation.reference.FAST_CASES`.
    runners : iterable of {"library", "fmu"}
        Which runs to compare. A runner that cannot run gives one row per
        experiment with ``signal`` ``"*"``, ``status`` ``"skipped"`` and the reason.
    reference_dir : path, optional
        Default: ``reference/`` of the source tree.
    fmu_dir : path, optional
        Where the FMUs are (default :func:`default_fmu_dir`).
    experiments : iterable of str, optional
        Only these experiments (within the subset).
    progress : bool
        Print one line per experiment and runner.
    write : bool
        Write the summary files (default true).
    max_plots : int, optional
        At most this many funnel plots in all (default: one per failing signal).
    isolate_fmu : bool
        Run every FMU case in its own Python process (default): a crash of the FMU runtime becomes an
        ``error`` row with the signal or exit status, and cannot end the validation.

    Rows have the keys of :data:`ROW_FIELDS`: ``status`` is ``pass``, ``fail``,
    ``not-compared`` (switched off for that runner, reason given), ``skipped``
    or ``error`` (the run failed; reason given); ``passed`` is True/False, or
    None for the rows that compared nothing.
    """
    from .reference import CASES, FAST_CASES, load_cases

    if subset not in ("full", "fast"):
        raise ValueError(f"subset = {subset!r} must be 'full' or 'fast'")
    runners = tuple(runners)
    bad = [r for r in runners if r not in RUNNERS]
    if bad or not runners:
        raise ValueError(f"runners {runners!r}: choose from {', '.join(RUNNERS)}")
    import pyfunnel  # noqa: F401  (fail early, before any run, when it is missing)

    out = Path(out)
    for sub in ("plots", "funnel"):  # no stale plots of signals that pass now
        shutil.rmtree(out / sub, ignore_errors=True)
    out.mkdir(parents=True, exist_ok=True)
    names = list(FAST_CASES if subset == "fast" else CASES)
    if experiments:
        unknown = [e for e in experiments if e not in CASES]
        if unknown:
            raise ValueError(f"no reference case {unknown}; cases: {', '.join(CASES)}")
        names = [n for n in names if n in set(experiments)]
    cases = load_cases(reference_dir, names if subset == "fast" or experiments else None)
    fmu_dir = Path(fmu_dir) if fmu_dir is not None else default_fmu_dir()
    available = {r: (True, "") for r in runners}
    if "fmu" in runners:
        available["fmu"] = fmu_availability(fmu_dir)
    start = time.perf_counter()
    rows: list[dict[str, Any]] = []
    for case in cases:
        for runner in runners:
            ok, why = available[runner]
            if not ok:
                rows.append(_row(case, runner, "*", status="skipped", passed=None, reason=why))
                if progress:
                    print(f"  {case.experiment:<18} {runner:<7} SKIPPED: {why}")
                continue
            t0 = time.perf_counter()
            problem = ""
            try:
                if runner == "fmu" and isolate_fmu:
                    result, problem = _run_isolated(case, fmu_dir)
                else:
                    result = run_case(case, runner, fmu_dir)
            except Exception as e:  # a run that fails is a failed validation, reported with its reason
                result, problem = None, f"{type(e).__name__}: {e}"
            wall = time.perf_counter() - t0
            if problem:
                rows.append(_row(case, runner, "*", status="error", passed=False, reason=problem, run_wall_time=wall))
                if progress:
                    print(f"  {case.experiment:<18} {runner:<7} ERROR: {problem}")
            if result is None:
                continue
            left = True if max_plots is None else max(0, max_plots - sum(bool(r["plot"]) for r in rows))
            case_rows = compare_case(case, result, runner, out, wall_time=wall, plots=left)
            rows += case_rows
            if progress:
                n_pass = sum(r["status"] == "pass" for r in case_rows)
                n_fail = sum(r["status"] == "fail" for r in case_rows)
                n_off = sum(r["status"] == "not-compared" for r in case_rows)
                print(f"  {case.experiment:<18} {runner:<7} {n_pass} pass, {n_fail} FAIL"
                      + (f", {n_off} not compared" if n_off else "") + f" (run {wall:.2f} s)")
    if write:
        write_summary(rows, out, {"subset": subset, "runners": list(runners), "fmu_dir": str(fmu_dir),
                                  "reference_dir": str(cases[0].folder.parent) if cases else "",
                                  "wall_time": time.perf_counter() - start})
    return rows


def _totals(rows: list[dict]) -> dict[str, int]:
    keys = ("pass", "fail", "error", "skipped", "not-compared")
    return {k: sum(r["status"] == k for r in rows) for k in keys}


def _fmt(value) -> str:
    if isinstance(value, float):
        return "" if math.isnan(value) else f"{value:.6g}"
    return "" if value is None else str(value)


def write_summary(rows: list[dict], out: str | Path, info: dict | None = None) -> dict[str, Path]:
    """Write ``summary.csv``, ``summary.json`` and ``report.md`` of the rows to ``out``; returns their paths."""
    from .funnel import pyfunnel_version

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"csv": out / "summary.csv", "json": out / "summary.json", "report": out / "report.md"}
    with paths["csv"].open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(ROW_FIELDS))
        writer.writeheader()
        for r in rows:
            writer.writerow({k: _fmt(r.get(k, "")) for k in ROW_FIELDS})
    totals = _totals(rows)
    meta = dict(info or {})
    meta.update(totals=totals, pyfunnel=pyfunnel_version(), passed=totals["fail"] == 0 and totals["error"] == 0)

    def clean(v):
        return None if isinstance(v, float) and not math.isfinite(v) else v

    paths["json"].write_text(json.dumps({"info": meta, "rows": [{k: clean(r.get(k)) for k in ROW_FIELDS} for r in rows]},
                                        indent=1) + "\n", encoding="utf-8")
    lines = ["# Validation against reference/", "",
             f"{totals['pass']} pass, {totals['fail']} fail, {totals['error']} run errors, {totals['skipped']} runs "
             f"skipped, {totals['not-compared']} signals not compared (pyfunnel {meta['pyfunnel'] or 'missing'}; "
             f"subset {meta.get('subset', '?')}; runners {', '.join(meta.get('runners', []))}).", ""]
    skipped = [r for r in rows if r["status"] == "skipped"]
    if skipped:
        lines += ["## Skipped", ""] + [f"- SKIPPED {r['experiment']} [{r['runner']}]: {r['reason']}" for r in skipped] + [""]
    bad = [r for r in rows if r["status"] in ("fail", "error")]
    if bad:
        lines += ["## Failures", "", "| experiment | runner | signal | max outside | / range | at t [s] | half-width | why |",
                  "|---|---|---|---|---|---|---|---|"]
        for r in bad:
            lines.append(f"| {r['experiment']} | {r['runner']} | {r['signal']} | {_fmt(r['max_error'])} {r['unit']} | "
                         f"{_fmt(r['max_error_rel'])} | {_fmt(r['t_max_error'])} | {_fmt(r['tol_y'])} | {r['reason']} |")
        lines.append("")
        for r in bad:
            if r["plot"]:
                rel = Path(os.path.relpath(Path(r["plot"]).resolve(), out.resolve())).as_posix()
                lines += [f"![{r['experiment']} {r['runner']} {r['signal']}]({rel})", ""]
    lines += ["## Per experiment", "", "| experiment | runner | pass | fail | not compared | largest difference / range |",
              "|---|---|---|---|---|---|"]
    seen: dict[tuple[str, str], list[dict]] = {}
    for r in rows:
        seen.setdefault((r["experiment"], r["runner"]), []).append(r)
    for (exp, runner), group in seen.items():
        if group[0]["status"] in ("skipped", "error"):
            lines.append(f"| {exp} | {runner} | {group[0]['status'].upper()}: {group[0]['reason']} | | | |")
            continue
        diffs = [(r["max_difference_rel"], r["signal"]) for r in group if isinstance(r["max_difference_rel"], float)]
        worst = max(diffs) if diffs else (math.nan, "")
        lines.append(f"| {exp} | {runner} | {sum(r['status'] == 'pass' for r in group)} | "
                     f"{sum(r['status'] == 'fail' for r in group)} | {sum(r['status'] == 'not-compared' for r in group)} | "
                     f"{_fmt(worst[0])} ({worst[1]}) |")
    lines += ["", "Tolerances: the `funnel` field of each reference/<experiment>/experiment.json; policy in "
              "reference/README.md.", ""]
    paths["report"].write_text("\n".join(lines), encoding="utf-8")
    return paths


def exit_status(rows: list[dict], allow_skip: bool = False) -> int:
    """0 all passed, 1 a failure or run error, 5 all passed but a runner was skipped (0 with ``allow_skip``)."""
    totals = _totals(rows)
    if totals["fail"] or totals["error"]:
        return EXIT_FAIL
    if totals["skipped"] and not allow_skip:
        return EXIT_SKIPPED
    return EXIT_PASS


def run(args: argparse.Namespace) -> int:
    """``elevator-sway validate``: run, print the summary and the failures, return the exit status."""
    runners = _parse_runners(args.runner)
    if importlib.util.find_spec("pyfunnel") is None:
        from ..extras import EXIT_MISSING, missing_message

        print(f"elevator-sway: error: {missing_message('pyfunnel', 'elevator-sway validate')}", file=sys.stderr)
        return EXIT_MISSING
    from ..cli import out_folder

    out_folder(args.out)  # an --out that is a file: refused in plain words (exit 2)
    start = time.perf_counter()
    subset = "fast" if args.fast else "full"
    if not args.quiet:
        print(f"validate ({subset}, runners {', '.join(runners)}) against "
              f"{args.reference or 'reference/'}, writing {args.out}")
    rows = run_validation(args.out, subset=subset, runners=runners, reference_dir=args.reference, fmu_dir=args.fmu_dir,
                          experiments=args.experiment, progress=not args.quiet, max_plots=args.max_plots)
    totals = _totals(rows)
    for r in rows:
        if r["status"] in ("fail", "error"):
            where = f" at t = {_fmt(r['t_max_error'])} s" if r["status"] == "fail" and r["t_max_error"] != "" else ""
            print(f"FAIL {r['experiment']} [{r['runner']}] {r['signal']}: {r['reason']}{where}"
                  + (f"; max {_fmt(r['max_error'])} {r['unit']} outside (half-width {_fmt(r['tol_y'])}); plot {r['plot']}"
                     if r["plot"] else ""))
    skipped = sorted({(r["runner"], r["reason"]) for r in rows if r["status"] == "skipped"})
    for runner, why in skipped:
        n = sum(r["status"] == "skipped" and r["runner"] == runner for r in rows)
        print(f"SKIPPED {runner} runs ({n} experiments): {why}")
    status = exit_status(rows, args.allow_skip)
    verdict = {EXIT_PASS: "PASSED", EXIT_FAIL: "FAILED", EXIT_SKIPPED: "PASSED WITH SKIPPED RUNS"}[status]
    print(f"validate: {verdict}: {totals['pass']} signals pass, {totals['fail']} fail, {totals['error']} run errors, "
          f"{totals['skipped']} runs skipped, {totals['not-compared']} not compared, in {time.perf_counter() - start:.1f} s;"
          f" summary {Path(args.out) / 'summary.csv'}, report {Path(args.out) / 'report.md'}"
          + (" (exit 5: a runner did not run; --allow-skip to accept)" if status == EXIT_SKIPPED else ""))
    return status
