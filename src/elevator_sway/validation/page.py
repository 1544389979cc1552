"""The report's HTML: one self-contained page (figures embedded as base64 PNG), its CSS and its tables."""
from __future__ import annotations

import html
import os
from pathlib import Path
from typing import TYPE_CHECKING

from .findings import SEP

if TYPE_CHECKING:
    from .external import External

__all__ = ["CAPTIONS", "render_page"]

PAPER_FIGURES = tuple(range(8, 20))
"""The paper's figures the report reproduces (one embedded image each)."""


CAPTIONS = {
    8: "Comparison between the proposed method and ANSYS results. (a) Horizontal displacement at the traction rope "
       "midpoint; (b) Contact force between the retainer plate of the upper-left guide shoe and the guide rail.",
    9: "Time histories for the car at the bottom floor. (a) Horizontal displacement at the traction rope midpoint; "
       "(b) Contact force between the upper guide shoe and the guide rail.",
    10: "Time histories for the car at the middle floor. (a) Horizontal displacement at the traction rope midpoint; "
        "(b) Contact force between the upper guide shoe and the guide rail.",
    11: "Time histories for the car at the top floor. (a) Horizontal displacement at the traction rope midpoint; "
        "(b) Contact force between the upper guide shoe and the guide rail.",
    12: "Time histories of the relative displacement between the retainer plate of the upper guide shoe and the "
        "guide rail. (a) Bottom floor; (b) Middle floor; (c) Top floor.",
    13: "Operating profile of elevator.",
    14: "Horizontal displacement at the traction rope midpoint for a maximum velocity of vmax = 5.0 m/s. "
        "(a) Upward motion; (b) Downward motion.",
    15: "Guide shoe-guide rail contact force at a maximum velocity of vmax = 5.0 m/s. (a) Upward motion; "
        "(b) Downward motion.",
    16: "Relative displacement between the retainer plate of the upper guide shoe and the guide rail at a maximum "
        "velocity of vmax = 5.0 m/s. (a) Upward motion; (b) Downward motion.",
    17: "Maximum horizontal displacement at the traction rope midpoint for different maximum operating velocities.",
    18: "Maximum guide shoe-guide rail contact forces for four guide shoes at different maximum operating "
        "velocities. (a) Upward motion; (b) Downward motion.",
    19: "Maximum relative displacement between the retainer plate and the guide rail for four guide shoes at "
        "different maximum operating speeds. (a) Upward motion; (b) Downward motion.",
}
"""The paper's captions of Figures 8-19 (seed text)."""

CSS = """
body { font-family: sans-serif; margin: 1.5em auto; max-width: 1250px; color: #222; background: #fff; }
h1 { font-size: 1.6em; } h2 { border-bottom: 2px solid #446; padding-bottom: 0.2em; margin-top: 2em; }
table { border-collapse: collapse; margin: 0.6em 0; font-size: 0.85em; }
th, td { border: 1px solid #bbb; padding: 0.25em 0.5em; vertical-align: top; text-align: left; }
th { background: #e8eaf2; }
.PASS { background: #d6f5d6; font-weight: bold; } .FAIL { background: #f8d4d4; font-weight: bold; }
.NA { background: #eee; font-weight: bold; color: #555; }
.figure-row { display: flex; gap: 1em; align-items: flex-start; margin: 1em 0; }
.figure-row figure { margin: 0; flex: 0 0 640px; } .figure-row img { width: 640px; border: 1px solid #ccc; }
.findings-box { flex: 1; font-size: 0.85em; } .findings-box p { margin: 0.3em 0 0.8em 0; }
figcaption { font-size: 0.8em; color: #444; margin-top: 0.3em; }
.unavailable { background: #fff4d6; border-left: 5px solid #e0a800; padding: 0.5em 1em; }
pre { white-space: pre-wrap; font-size: 0.8em; background: #f6f6f6; padding: 0.5em; }
.wide img { max-width: 100%; border: 1px solid #ccc; }
"""


def _e(x) -> str:
    return html.escape(str(x))


def _badge(status: str) -> str:
    css = "NA" if status == "N/A" else status
    return f'<span class="{css}">&nbsp;{_e(status)}&nbsp;</span>'


def _table(columns: list, rows: list, table_id: str = "", verdict_col: str | None = None) -> str:
    head = "".join(f"<th>{_e(c)}</th>" for c in columns)
    body = []
    for row in rows:
        cells = []
        for c, v in zip(columns, row):
            if c == verdict_col and v in ("PASS", "FAIL", "N/A"):
                cells.append(f'<td class="{"NA" if v == "N/A" else v}">{_e(v)}</td>')
            else:
                cells.append(f"<td>{_e(_fmt(v))}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    ident = f' id="{table_id}"' if table_id else ""
    return f"<table{ident}><tr>{head}</tr>{''.join(body)}</table>"


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def _img(data: str, cls: str, ident: str = "", alt: str = "") -> str:
    ident = f' id="{ident}"' if ident else ""
    return f'<img class="{cls}"{ident} alt="{_e(alt)}" src="data:image/png;base64,{data}">'


def _unavailable(what: str, reason: str) -> str:
    first, _, rest = reason.partition("\n")
    extra = f"<pre>{_e(rest)}</pre>" if rest.strip() else ""
    return f'<div class="unavailable"><b>not available: {_e(what)}</b>: {_e(first)}{extra}</div>'


def _dict_table(rows: list[dict], table_id: str = "", verdict_col: str | None = None, skip=()) -> str:
    columns: list[str] = []
    for r in rows:
        for k in r:
            if k not in columns and k not in skip:
                columns.append(k)
    return _table(columns, [[r.get(c, "") for c in columns] for r in rows], table_id, verdict_col)


def _crosscheck_section(title: str, ext: External | None, ref_label: str) -> tuple[str, int]:
    """HTML of one cross-check and the number of overlay figures in it."""
    from .figures import crosscheck_overlay, png_base64

    parts = [f"<h3>{_e(title)}</h3>"]
    if ext is None:
        return "".join(parts) + _unavailable(title, "skipped (--skip-crosschecks)"), 0
    if not ext.ok:
        return "".join(parts) + _unavailable(title, ext.reason), 0
    value = ext.value if isinstance(ext.value, dict) else {}
    parts.append(f"<p>{_e(value.get('name', title))}: ran in {ext.wall_time:.1f} s (called with "
                 f"{_e(', '.join(ext.used_kwargs) or 'no arguments')}).</p>")
    rows = value.get("rows", [])
    parts.append("<h4>Peaks and RMS</h4>" + (_dict_table(rows, f"{ref_label.split()[0].lower()}-rows")
                                            if rows else "<p>no rows</p>"))
    timing = value.get("timing", [])
    if timing:
        parts.append("<h4>Run times [s]</h4>" + _dict_table(timing))
    for key, extra in value.items():  # any further table the cross-check returns (e.g. a convergence study)
        if key not in ("rows", "timing", "series", "notes", "name") and isinstance(extra, list) and extra \
                and all(isinstance(r, dict) for r in extra):
            parts.append(f"<h4>{_e(key)}</h4>" + _dict_table(extra))
    for note in value.get("notes", []):
        parts.append(f"<p class='note'>{_e(note)}</p>")
    n = 0
    for case, series in (value.get("series") or {}).items():
        try:
            data = png_base64(crosscheck_overlay(case, series, ref_label))
            parts.append(f'<div class="wide">{_img(data, "crosscheck-figure", alt=str(case))}</div>')
            n += 1
        except Exception as e:  # noqa: BLE001 - a malformed series must not lose the rest of the page
            parts.append(_unavailable(f"overlay of {case}", f"{type(e).__name__}: {e}"))
    return "".join(parts), n


def _validation_section(ext: External | None) -> str:
    from .figures import file_base64

    parts = ["<h2 id='validation'>Validation funnels (elevator-sway validate)</h2>"]
    if ext is None:
        return "".join(parts) + _unavailable("validation", "skipped (--skip-crosschecks)")
    if not ext.ok:
        return "".join(parts) + _unavailable("validation", ext.reason)
    rows = list(ext.value or [])
    compared = [r for r in rows if r.get("passed") is not None]
    n_pass = sum(r.get("passed") is True for r in compared)
    others = {}
    for r in rows:
        if r.get("passed") is None:
            others[str(r.get("status", "not compared"))] = others.get(str(r.get("status", "not compared")), 0) + 1
    parts.append(f"<p>{n_pass} of {len(compared)} compared signals inside their funnels"
                 + "".join(f"; {n} rows {_e(k)}" for k, n in others.items())
                 + f" ({ext.wall_time:.1f} s; called with {_e(', '.join(ext.used_kwargs))}).</p>")
    # one line per experiment and runner; the failing signals in full; every row folded away below
    groups: dict[tuple, dict] = {}
    for r in rows:
        g = groups.setdefault((str(r.get("experiment", "")), str(r.get("runner", ""))),
                              {"compared": 0, "passed": 0, "failed": [], "other": {}})
        if r.get("passed") is None:  # count per status, keep the first reason as the example
            count, first = g["other"].get(str(r.get("status", "-")), (0, str(r.get("reason", ""))))
            g["other"][str(r.get("status", "-"))] = (count + 1, first)
        else:
            g["compared"] += 1
            g["passed"] += r.get("passed") is True
            if r.get("passed") is False:
                g["failed"].append(str(r.get("signal", "")))
    summary = []
    for (experiment, runner), g in groups.items():
        verdict = ("-" if not g["compared"] else "PASS" if g["passed"] == g["compared"] else "FAIL")
        summary.append([experiment, runner, f"{g['passed']} / {g['compared']}", ", ".join(g["failed"]),
                        "; ".join(f"{n} {status} (e.g. {first})" if first else f"{n} {status}"
                                  for status, (n, first) in g["other"].items()), verdict])
    parts.append(_table(["experiment", "runner", "signals inside the funnel", "failing signals",
                         "not compared (reason)", "verdict"], summary, "validation-rows", verdict_col="verdict"))
    wanted = ("experiment", "runner", "signal", "verdict", "status", "max_error", "max_error_rel", "points_outside",
              "tol_y", "reason", "run_wall_time")
    shown = []
    for r in rows:
        verdict = {True: "PASS", False: "FAIL"}.get(r.get("passed"), str(r.get("status", "-")))
        shown.append({k: (verdict if k == "verdict" else r.get(k, "")) for k in wanted if k == "verdict" or k in r})
    failing = [row for row in shown if row.get("verdict") == "FAIL"]
    if failing:
        parts.append("<h4>Failing signals</h4>" + _dict_table(failing, verdict_col="verdict"))
    parts.append(f"<details><summary>all {len(shown)} rows</summary>"
                 f"{_dict_table(shown, 'validation-all-rows', verdict_col='verdict')}</details>")
    embedded = 0
    for r in rows:
        plot = r.get("plot")
        if r.get("passed") is False and plot and str(plot).endswith(".png") and Path(plot).is_file() and embedded < 12:
            parts.append(f"<p>funnel of {_e(r.get('experiment'))} / {_e(r.get('runner'))} / {_e(r.get('signal'))}:</p>"
                         f'<div class="wide">{_img(file_base64(plot), "validation-figure", alt=str(plot))}</div>')
            embedded += 1
    return "".join(parts)


def _git_commit() -> str:
    import subprocess

    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, timeout=5,
                             cwd=Path(__file__).resolve().parent)
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def render_page(quick, found, images, extra_ride, checks, ext, run_times, section_times, start, duration, timeout) -> str:
    import datetime

    import elevator_sway as es

    now = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    tally = {s: sum(f.status == s for f in found) for s in ("PASS", "FAIL", "N/A")}
    h = ["<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
         "<title>elevator-sway validation report</title>", f"<style>{CSS}</style></head><body>",
         "<h1>elevator-sway: validation report</h1>",
         f"<p>Model: the coupled rope-car-shoe-rail model of Wang et al. (Buildings 2025, 15, 3608), docs/model.md; "
         f"elevator-sway {_e(es.__version__)}, commit {_e(_git_commit())}; generated {now} in @@WALL@@ s "
         f"({'quick' if quick else 'full'} report: the paper's cases run in full; cross-checks over "
         f"{f'{duration:g} s' if duration is not None else 'their default durations'} simulated, each external part "
         f"limited to {timeout:g} s; machine load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores at the "
         "end). Table 1 parameters throughout, nothing tuned.</p>",
         f"<p>Findings: {_badge('PASS')} {tally['PASS']} &nbsp; {_badge('FAIL')} {tally['FAIL']} &nbsp; "
         f"{_badge('N/A')} {tally['N/A']}. Every verdict is computed from this run against the criterion shown; "
         "where the model does not reproduce a finding the reason documented in README.md / docs/model.md is given.</p>",
         "<h2 id='findings-summary'>The paper's findings</h2>"]
    labels: dict[str, str] = {}
    for f in found:
        for piece in f.reason.split(SEP) if f.reason else []:
            labels.setdefault(piece, f"R{len(labels) + 1}")

    def refs(f) -> str:
        return ", ".join(labels[piece] for piece in f.reason.split(SEP)) if f.reason else ""

    rows = [[i + 1, f.figures, f.claim, f.criterion, f.evidence, f.status, refs(f)] for i, f in enumerate(found)]
    h.append(_table(["#", "figure", "paper's finding", "criterion (computed)", "this model", "verdict",
                     "reason (when not reproduced)"], rows, "findings", verdict_col="verdict"))
    if labels:
        h.append("<p><b>Reasons</b> (from README.md's findings table and MODEL.md §10, with this run's numbers):</p>"
                 "<ul id='reasons'>" + "".join(f"<li><b>{label}</b>: {_e(piece)}</li>" for piece, label in labels.items())
                 + "</ul>")

    h.append("<h2 id='figures'>Figures 8-19 from this model</h2>")
    for number in PAPER_FIGURES:
        mine = [f for f in found if str(number) == f.figures or
                ("-" in f.figures and int(f.figures.split("-")[0]) <= number <= int(f.figures.split("-")[1]))]
        box = "".join(f"<p>{_badge(f.status)} {_e(f.claim)}<br><i>{_e(f.evidence)}</i>"
                      + (f"<br>Reason ({refs(f)}): {_e(f.reason.replace(SEP, ' '))}" if f.reason else "") + "</p>"
                      for f in mine) or "<p>(no finding attached to this figure)</p>"
        h.append(f"<section id='figure-{number}'><h3>Figure {number}</h3><div class='figure-row'><figure>"
                 f"{_img(images[number], 'paper-figure', f'fig-{number}', f'Figure {number}')}"
                 f"<figcaption>Paper's caption: {_e(CAPTIONS[number])}</figcaption></figure>"
                 f"<div class='findings-box'><b>The paper's findings here</b>{box}</div></div></section>")
    if extra_ride:
        h.append("<h3>Beyond the paper: ride quality over the Table 2 runs (ISO 18738-1, Wd weighted)</h3>"
                 f"<div class='wide'>{_img(extra_ride, 'extra-figure', alt='ride quality')}</div>")

    h.append("<h2 id='crosschecks'>Cross-checks: the same system by other methods</h2>")
    for key, title, label in (("fe", "OpenSees finite-element model (elevator_sway.validation.fe_opensees)",
                               "OpenSees FE"),
                              ("stiff", "Stiff tight-tolerance solver (elevator_sway.validation.stiff)",
                               "stiff solver")):
        section, _ = _crosscheck_section(title, ext.get(key), label)
        h.append(section)

    h.append("<h2 id='analytic'>Analytic checks</h2>")
    for c in checks:
        h.append(f"<h3>{_e(c.title)}</h3><p>{_e(c.note)}</p>")
        if c.rows:
            h.append(_table(c.columns, c.rows, verdict_col="verdict"))

    h.append(_validation_section(ext.get("validate")))

    h.append("<h2 id='run-times'>Run times</h2>")
    h.append("<p>The paper: 6 min 1 s for a stationary case in MATLAB, 21 min 38 s in ANSYS 18.1. Here (one process, "
             "compiled kernel, warm cache; 'wall' is the solver's own time, 'call' includes setting up):</p>")
    h.append(_table(["run", "simulated [s]", "wall [s]", "call [s]", "real-time factor", "smallest dt [s]", "steps"],
                    [[r["run"], f"{r['simulated_s']:.1f}", f"{r['wall_s']:.3f}", f"{r['call_s']:.3f}",
                      f"{r['rtf']:.0f}", f"{r['dt']:.3g}", r["steps"]] for r in run_times], "run-times"))
    total = sum(r["wall_s"] for r in run_times)
    h.append(f"<p>All {len(run_times)} runs: {sum(r['simulated_s'] for r in run_times):.0f} s simulated in "
             f"{total:.1f} s of solver time.</p>")
    h.append(_table(["part of this report", "wall [s]"], [[s["part"], f"{s['wall_s']:.1f}"] for s in section_times]))
    h.append("</body></html>")
    return "\n".join(h)
