"""``elevator-sway report --quick``: one self-contained HTML page with Figures 8-19, the findings and the checks.

The page is built once (module fixture) through the command line, then read as
text (embedded figures, the findings table, the sections) and rendered in a
real browser (headless Chromium, skipped with its reason where it is absent).
"""
import base64
import html
import re
import shutil
import subprocess
import time

import numpy as np
import pytest

from elevator_sway import cli
from elevator_sway.validation import report

DATA_URI = re.compile(r'<img class="([^"]+)"(?: id="([^"]*)")? alt="[^"]*" src="data:image/png;base64,([A-Za-z0-9+/=]+)">')
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    start = time.perf_counter()
    status = cli.main(["report", "--out", str(out), "--quick"])
    wall = time.perf_counter() - start
    assert status == 0
    path = out / "report.html"
    return path, path.read_text(encoding="utf-8"), wall


def _findings_rows(page: str) -> list[list[str]]:
    table = re.search(r'<table id="findings">(.*?)</table>', page, re.S)
    assert table, "no findings table"
    rows = re.findall(r"<tr>(.*?)</tr>", table.group(1), re.S)[1:]
    return [[html.unescape(re.sub(r"<[^>]+>", "", c)) for c in re.findall(r"<td[^>]*>(.*?)</td>", r, re.S)]
            for r in rows]


def test_module_is_cheap_to_import_and_wired_into_the_cli():
    assert report.DESCRIPTION and callable(report.add_arguments) and callable(report.run)
    code = ("import sys, elevator_sway; before = set(sys.modules); import elevator_sway.validation.report; "
            "print(sorted(m.split('.')[0] for m in set(sys.modules) - before if not m.startswith('elevator_sway')))")
    out = subprocess.run(["python", "-c", code], capture_output=True, text=True, check=True).stdout
    added = set(eval(out))  # noqa: S307 - our own subprocess's repr of a list of names
    assert not added & {"matplotlib", "openseespy", "fmpy", "dask", "distributed", "pandas"}, added
    helptext = subprocess.run(["elevator-sway", "report", "--help"], capture_output=True, text=True, check=True).stdout
    for option in ("--out", "--quick", "--skip-crosschecks", "--timeout"):
        assert option in helptext


def test_quick_report_has_one_embedded_image_per_paper_figure(built):
    path, page, wall = built
    images = DATA_URI.findall(page)
    paper = {ident: data for cls, ident, data in images if cls == "paper-figure"}
    assert sorted(paper) == sorted(f"fig-{n}" for n in report.PAPER_FIGURES)  # Figures 8-19, once each
    for ident, data in paper.items():
        raw = base64.b64decode(data)
        assert raw.startswith(PNG_SIGNATURE) and len(raw) > 5000, ident
    assert page.count("src=\"data:image/png;base64,") == len(images)  # every image inline, none by file
    assert "<img" not in DATA_URI.sub("", page)  # and no image that is not a data URI
    for number in report.PAPER_FIGURES:
        assert f"id='figure-{number}'" in page
    assert wall < 120  # aim 60 s; the bound allows for a loaded shared machine


def test_findings_table_has_a_computed_verdict_for_every_finding(built):
    _, page, _ = built
    rows = _findings_rows(page)
    assert len(rows) >= 20
    verdicts = [r[5] for r in rows]
    assert set(verdicts) <= {"PASS", "FAIL", "N/A"}
    assert "PASS" in verdicts and "FAIL" in verdicts  # the model reproduces some findings and honestly not others
    for r in rows:
        assert r[4] and r[3], r  # each states its criterion and this model's numbers
        if r[5] != "PASS":
            assert r[6], f"finding {r[0]} ({r[2]}) is {r[5]} without a reason"
    figures = {r[1] for r in rows}
    for fig in ("8", "9-11", "12", "13", "14", "15", "16", "17", "18", "19"):
        assert fig in figures
    # the README's headline results: rope resonance at the bottom and the Table 2 rope trends are reproduced
    by_claim = {r[2]: r[5] for r in rows}
    assert by_claim[next(c for c in by_claim if c.startswith("Parked, the rope resonates"))] == "PASS"
    assert by_claim["Upward travel shakes the rope more than downward travel"] == "PASS"


def test_report_sections_are_present_or_marked_not_available(built):
    _, page, _ = built
    for anchor in ("findings-summary", "figures", "crosschecks", "analytic", "validation", "run-times"):
        assert f"id='{anchor}'" in page
    for title in ("OpenSees finite-element model", "Stiff tight-tolerance solver"):
        i = page.index(title)
        section = page[i:i + 4000]
        assert "Peaks and RMS" in section or "not available:" in section, title
    validation = page[page.index("id='validation'"):]
    assert "validation-rows" in validation or "not available:" in validation
    analytic = page[page.index("id='analytic'"):page.index("id='validation'")]
    for title in ("Bessel string", "Rigid car", "static deflection"):
        assert title in analytic
    assert analytic.count("<td class=\"PASS\">") >= 6  # rope, car and rail checks pass against their references
    assert "<td class=\"FAIL\">" not in analytic
    assert "6 min 1 s" in page and "stationary-bottom" in page[page.index("id='run-times'"):]


def test_report_renders_in_a_real_browser(built, tmp_path):
    path, _, _ = built
    browser = next((shutil.which(b) for b in ("chromium", "chromium-browser", "google-chrome") if shutil.which(b)), None)
    if browser is None:
        pytest.skip("no Chromium on this machine (Debian: apt-get install -y chromium)")
    shot = tmp_path / "report.png"
    width, height = 1280, 4000
    subprocess.run([browser, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
                    f"--screenshot={shot}", f"--window-size={width},{height}", path.as_uri()],
                   capture_output=True, timeout=120, check=False)
    assert shot.is_file(), "Chromium wrote no screenshot"
    from matplotlib import image

    pixels = image.imread(str(shot))
    assert pixels.shape[:2] == (height, width)
    grey = pixels[..., :3].mean(axis=2)
    assert grey.std() > 0.05  # not blank: text, tables and figures
    rows_with_ink = np.mean(grey.min(axis=1) < 0.5)
    assert rows_with_ink > 0.3  # content down the page, not one line at the top
    # the figures drew: many distinct colours (a text-only page has a handful)
    colours = np.unique((pixels[..., :3] * 255).astype(np.uint8).reshape(-1, 3), axis=0)
    assert len(colours) > 500


def test_verdicts_follow_the_runs_not_the_page():
    """Swap the up and down runs, and the bottom and top landings: the verdicts that depend on them flip."""
    from elevator_sway import sweep

    runs, _ = report.model_runs()
    rows = [dict(sweep.case_measures(runs[f"table2-{c}-{d}"]), experiment=f"table2-{c}-{d}")
            for c in range(1, 11) for d in ("up", "down")]

    def verdicts(runs, rows):
        return {f.claim: f.status for f in report.findings(runs, rows, None)}

    plain = verdicts(runs, rows)
    swapped_runs = dict(runs, **{"up-5": runs["down-5"], "down-5": runs["up-5"], "bottom": runs["top"],
                                 "top": runs["bottom"]})
    flip = {"up": "down", "down": "up"}
    swapped_rows = [dict(r, experiment=r["experiment"].rsplit("-", 1)[0] + "-" + flip[r["experiment"].rsplit("-", 1)[1]])
                    for r in rows]
    swapped = verdicts(swapped_runs, swapped_rows)
    for claim in ("Upward travel shakes the rope more than downward travel",
                  "The rope vibrates more going up than going down (5 m/s)"):
        assert plain[claim] == "PASS" and swapped[claim] == "FAIL", claim
    resonance = next(c for c in plain if c.startswith("Parked, the rope resonates"))
    assert plain[resonance] == "PASS" and swapped[resonance] == "FAIL"
    figure8 = [f.status for f in report.findings(runs, rows, None) if f.figures == "8"]
    assert figure8 and set(figure8) == {"N/A"}  # no FE cross-check given: not available, never passed
