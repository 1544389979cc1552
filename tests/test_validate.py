"""Validation (validation/validate.py, funnel.py, reference.py): references, tolerance funnels, ``elevator-sway validate``.

The default run checks the fast subset (stationary-bottom, up-5) against
reference/ and shows that a perturbed result (scaled by 2-3 %, shifted in
time, or from a 5 % stiffer roller spring) fails; ``-m slow`` runs every
reference case.
"""
from __future__ import annotations

import csv
import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import elevator_sway as es
from elevator_sway.validation import funnel, reference, validate
from helpers import run_main

pyfunnel = pytest.importorskip("pyfunnel")

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
SMOOTH = ("rope.y_mid", "car.y", "car.theta", "rope.F_car")





@pytest.fixture(scope="module")
def reference_dir(tmp_path_factory) -> Path:
    """The committed reference/ when it holds the fast cases, else the fast cases generated into a scratch folder."""
    committed = reference.default_reference_dir()
    if all((committed / n / "experiment.json").is_file() for n in reference.FAST_CASES):
        return committed
    scratch = tmp_path_factory.mktemp("reference")
    reference.generate(scratch, "test fixture", reference.FAST_CASES)
    return scratch


@pytest.fixture(scope="module")
def up5(reference_dir):
    case = reference.load_case(reference_dir / "up-5")
    return case, validate.run_case(case, "library")


class Perturbed:
    """A Result look-alike: the same columns with some replaced."""

    def __init__(self, result, **replace):
        self.columns = list(result.columns)
        self._data = {n: np.asarray(result[n], dtype=float) for n in self.columns}
        self._data.update(replace)

    def __getitem__(self, name):
        return self._data[name]


def by_signal(rows):
    return {r["signal"]: r for r in rows}


# --- the funnel ---------------------------------------------------------------------------------------------------

def test_compare_and_report_returns_zero_even_when_the_curve_leaves_the_funnel(tmp_path):
    t = np.linspace(0.0, 10.0, 501)
    y = np.sin(t)
    rc = pyfunnel.compareAndReport(t.tolist(), y.tolist(), t.tolist(), (1.1 * y).tolist(), str(tmp_path),
                                   atolx=1e-3, atoly=1e-3)
    assert rc == 0  # the pitfall: the return value says nothing about pass/fail
    errors = np.loadtxt(tmp_path / "errors.csv", delimiter=",", skiprows=1)
    assert errors[:, 1].max() > 0
    res = funnel.compare_signal(t, y, t, 1.1 * y, funnel.Tolerance(1e-3, 0.0, 1e-3))
    assert not res.passed and res.points_outside > 0 and res.max_error == pytest.approx(errors[:, 1].max())


def test_funnel_passes_identical_and_fails_scaled_shifted_nan_short():
    t = np.arange(0.0, 60.0 + 1e-9, 0.02)
    y = 0.3 * np.sin(2 * np.pi * t / 4.0)
    tol = funnel.Tolerance(atol_y=1e-6, rtol_y=2e-3, atol_t=1e-3)
    same = funnel.compare_signal(t, y, t, y.copy(), tol)
    assert same.passed and same.max_error == 0 and same.tol_y == pytest.approx(2e-3 * 0.6)
    assert not funnel.compare_signal(t, y, t, 1.02 * y, tol).passed
    delayed = 0.3 * np.sin(2 * np.pi * (t - 0.05) / 4.0)
    assert not funnel.compare_signal(t, y, t, delayed, tol).passed
    bad = y.copy()
    bad[100] = np.nan
    res = funnel.compare_signal(t, y, t, bad, tol)
    assert not res.passed and "non-finite" in res.reason
    res = funnel.compare_signal(t, y, t[:1000], y[:1000], tol)
    assert not res.passed and "covers" in res.reason
    # a finer test grid (an FMU's 0.01 s) holding the reference's times passes
    t2 = np.arange(0.0, 60.0 + 1e-9, 0.01)
    assert funnel.compare_signal(t, y, t2, 0.3 * np.sin(2 * np.pi * t2 / 4.0), tol).passed


@pytest.mark.parametrize("kwargs", [dict(atol_y=-1.0, rtol_y=0.0, atol_t=1e-3), dict(atol_y=1.0, rtol_y=np.nan, atol_t=1e-3),
                                    dict(atol_y=1.0, rtol_y=0.0, atol_t=0.0), dict(atol_y=0.0, rtol_y=0.0, atol_t=1e-3),
                                    dict(atol_y=True, rtol_y=0.0, atol_t=1e-3)])
def test_tolerance_refuses_bad_values(kwargs):
    with pytest.raises(ValueError):
        funnel.Tolerance(**kwargs)


def test_failing_signal_gets_a_funnel_plot(tmp_path):
    t = np.arange(0.0, 10.0, 0.02)
    y = np.cos(t)
    res = funnel.compare_signal(t, y, t, y + 0.05, funnel.Tolerance(1e-3, 0.0, 1e-3), keep_dir=tmp_path / "f")
    assert not res.passed and (res.funnel_dir / "errors.csv").is_file()
    png = funnel.plot_funnel_png(res.funnel_dir, tmp_path / "p.png", "test", "m")
    assert png.read_bytes().startswith(PNG_SIGNATURE)


# --- references -----------------------------------------------------------------------------------------------------

def test_reference_folders_hold_csv_experiment_file_readme(reference_dir):
    for name in reference.FAST_CASES:
        case = reference.load_case(reference_dir / name)
        columns, data = case.load_csv()
        assert columns[0] == "time" and columns[1:] == reference.output_names()
        assert data[0, 0] == 0.0 and data[-1, 0] == pytest.approx(case.stop)
        assert np.allclose(np.diff(data[:, 0]), case.output_interval)
        assert case.csv_path.stat().st_size < 2.5e6
        assert (case.folder / "README.md").read_text().startswith(f"# Reference: {name}")
        assert case.meta["producer"]["runner"] == "library" and "tolerance" in case.meta
        for signal, entry in case.funnel.items():
            assert entry["kind"] in ("smooth", "impulse", "low-passed", "raw-impact"), signal
        assert case.funnel["rope.y_mid"]["library"]["rtol_y"] <= 2e-3  # converging signals: tight
        assert case.funnel["plate.P_UL"]["kind"] == "raw-impact"


def test_committed_reference_folder_is_complete_and_untouched():
    root = reference.default_reference_dir()
    if not root.is_dir():
        pytest.skip("reference/ not generated in this tree yet")
    assert reference.check(root) == []
    assert {p.name for p in root.iterdir() if p.is_dir()} >= set(reference.CASES)
    sizes = [p.stat().st_size for p in root.rglob("*.csv")]
    assert len(sizes) >= 11 and max(sizes) < 2.5e6 and sum(sizes) < 25e6
    assert "generated" in (root / "CHANGELOG.md").read_text()


def test_generator_refuses_to_overwrite_and_logs_every_change(tmp_path):
    root = tmp_path / "ref"
    with pytest.raises(reference.ReferenceError, match="reason"):
        reference.generate(root, "", ["table2-10-down"])
    reference.generate(root, "first", ["table2-10-down"])
    csv_path = root / "table2-10-down" / "reference.csv"
    before = csv_path.read_bytes()
    with pytest.raises(reference.ReferenceError, match="--regenerate"):
        reference.generate(root, "again", ["table2-10-down"])
    assert csv_path.read_bytes() == before
    assert reference.main(["--dir", str(root), "--only", "table2-10-down", "--reason", "x"]) == 1
    reference.generate(root, "on purpose", ["table2-10-down"], regenerate=True)
    assert csv_path.read_bytes() == before  # deterministic
    log = (root / "CHANGELOG.md").read_text().splitlines()
    entries = [line for line in log if line.startswith("- ")]
    assert len(entries) == 2 and entries[0].endswith(": first") and entries[1].endswith(": on purpose")
    assert "regenerated table2-10-down" in entries[1]
    assert reference.check(root) == []
    # a hand edit of the experiment file (here: a loosened funnel) is refused
    path = root / "table2-10-down" / "experiment.json"
    text = path.read_text()
    meta = json.loads(text)
    meta["funnel"]["rope.y_mid"]["library"]["rtol_y"] = 0.5
    path.write_text(json.dumps(meta, indent=1))
    with pytest.raises(reference.ReferenceError, match="edited outside the generator"):
        reference.load_case(root / "table2-10-down")
    path.write_text(text)
    # a hand edit of the CSV is caught by its hash
    text = csv_path.read_text().splitlines()
    text[5] = text[5].replace(",", ",1", 1)
    csv_path.write_text("\n".join(text) + "\n")
    problems = reference.check(root)
    assert problems and "SHA-256" in problems[0]
    assert reference.main(["--dir", str(root), "--check"]) == 1


@pytest.mark.parametrize("edit, field", [
    (lambda m: m.update(stop="120"), "stop"),
    (lambda m: m.update(output_interval=-0.02), "output_interval"),
    (lambda m: m.pop("tolerance"), "tolerance"),
    (lambda m: m.update(start=True), "start"),
    (lambda m: m["parameters"].update(k_sr=-5.0), "parameters"),
    (lambda m: m["parameters"].update(no_such_name=1.0), "parameters"),
    (lambda m: m["settings"].update(landing=3), "settings"),
    (lambda m: m.update(experiment="nope"), "experiment"),
    (lambda m: m["funnel"]["car.y"]["library"].update(rtol_y="0.1"), "rtol_y"),
    (lambda m: m["funnel"]["car.y"]["library"].update(atol_t=0.0), "car.y"),
])
def test_malformed_experiment_file_is_refused_naming_the_field(reference_dir, tmp_path, edit, field):
    folder = tmp_path / "up-5"
    shutil.copytree(reference_dir / "up-5", folder)
    meta = json.loads((folder / "experiment.json").read_text())
    edit(meta)
    (folder / "experiment.json").write_text(json.dumps(meta))
    with pytest.raises(reference.ReferenceError, match=field):
        reference.load_case(folder)


def test_experiment_file_that_is_not_json_is_refused_with_its_line(reference_dir, tmp_path):
    folder = tmp_path / "up-5"
    shutil.copytree(reference_dir / "up-5", folder)
    (folder / "experiment.json").write_text('{"schema": "elevator-sway-reference/1",\n "stop": __import__("os")}\n')
    with pytest.raises(reference.ReferenceError, match=r"experiment.json:2:"):
        reference.load_case(folder)


# --- validate: the fast subset and perturbations ----------------------------------------------------------------------

def test_fast_subset_passes_quickly_and_writes_the_summary(reference_dir, tmp_path):
    start = time.perf_counter()
    rows = validate.run_validation(tmp_path, subset="fast", runners=("library",), reference_dir=reference_dir)
    elapsed = time.perf_counter() - start
    assert elapsed < 40, f"fast subset took {elapsed:.1f} s"
    assert {r["experiment"] for r in rows} == set(reference.FAST_CASES)
    failed = [(r["experiment"], r["signal"], r["reason"]) for r in rows if r["status"] != "pass"]
    assert not failed
    assert all(set(validate.ROW_FIELDS) <= set(r) for r in rows)
    # the re-run reproduces the reference to the CSV's 7 digits
    assert max(r["max_difference_rel"] for r in rows if r["signal"] in SMOOTH) < 1e-5
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["info"]["passed"] and summary["info"]["totals"]["pass"] == len(rows)
    assert (tmp_path / "summary.csv").read_text().splitlines()[0].split(",") == list(validate.ROW_FIELDS)
    assert "0 fail" in (tmp_path / "report.md").read_text()


@pytest.mark.parametrize("factor", [1.02, 1.03, 0.95])
def test_scaled_result_fails_with_a_plot_per_failing_signal(up5, tmp_path, factor):
    case, result = up5
    scaled = Perturbed(result, **{n: factor * np.asarray(result[n]) for n in result.columns if n != "time"})
    rows = by_signal(validate.compare_case(case, scaled, "library", tmp_path, plots=2 if factor == 1.03 else False))
    for signal in SMOOTH + ("shoe.J_UL", "plate.J_UL", "shoe.F_lp_UL"):
        assert rows[signal]["status"] == "fail", (signal, rows[signal])
    plotted = [r for r in rows.values() if r["plot"]]
    assert len(plotted) == (2 if factor == 1.03 else 0)
    assert all(Path(r["plot"]).read_bytes().startswith(PNG_SIGNATURE) for r in plotted)


def test_time_shifted_result_fails(up5, tmp_path):
    case, result = up5
    t = np.asarray(result.time)
    delayed = {n: np.interp(t - 0.05, t, np.asarray(result[n])) for n in result.columns if n != "time"}
    rows = by_signal(validate.compare_case(case, Perturbed(result, **delayed), "library", tmp_path, plots=False))
    assert all(rows[s]["status"] == "fail" for s in ("rope.y_mid", "car.y", "shoe.F_lp_UL"))


def test_unperturbed_rerun_passes_and_a_stiffer_roller_spring_fails(reference_dir, tmp_path):
    case = reference.load_case(reference_dir / "stationary-bottom")
    rows = validate.compare_case(case, validate.run_case(case, "library"), "library", tmp_path / "same")
    assert all(r["passed"] for r in rows) and len(rows) == 38
    case.parameters = dict(case.parameters, k_sr=1.05 * case.parameters["k_sr"])  # a 5 % regression of the physics
    rows = by_signal(validate.compare_case(case, validate.run_case(case, "library"), "library", tmp_path / "stiff",
                                           plots=False))
    failed = sorted(s for s, r in rows.items() if r["status"] == "fail")
    assert {"car.y", "shoe.F_lp_UL", "plate.J_UL"} <= set(failed), failed


def test_missing_output_fails(up5, tmp_path):
    case, result = up5

    class Fewer(Perturbed):
        def __init__(self, result):
            super().__init__(result)
            self.columns = [c for c in self.columns if c not in ("car.y", "shoe.J_UL")]

    rows = by_signal(validate.compare_case(case, Fewer(result), "library", tmp_path))
    assert rows["car.y"]["status"] == "fail" and "no output car.y" in rows["car.y"]["reason"]
    assert rows["shoe.F_lp_UL"]["status"] == "fail" and "shoe.J_UL" in rows["shoe.F_lp_UL"]["reason"]


# --- validate: runners, the command, the exit status --------------------------------------------------------------------

def test_fmu_runs_are_skipped_with_the_reason_when_there_are_no_fmus(reference_dir, tmp_path):
    empty = tmp_path / "no-fmus"
    empty.mkdir()
    ok, why = validate.fmu_availability(empty)
    assert not ok and why
    rows = validate.run_validation(tmp_path / "out", subset="fast", runners=("fmu",), reference_dir=reference_dir,
                                   fmu_dir=empty)
    assert [r["status"] for r in rows] == ["skipped"] * len(reference.FAST_CASES)
    assert all(r["reason"] == why and r["passed"] is None for r in rows)
    assert validate.exit_status(rows) == validate.EXIT_SKIPPED
    assert validate.exit_status(rows, allow_skip=True) == validate.EXIT_PASS
    assert "SKIPPED" in (tmp_path / "out" / "report.md").read_text()


def test_isolated_fmu_run_reports_a_crash_of_its_process(monkeypatch, tmp_path):
    import types

    case = types.SimpleNamespace(experiment="up-5", parameters={}, settings={}, stop=1.0, output_interval=0.02)
    monkeypatch.setattr(validate, "_CHILD", "import os; os.abort()")
    result, problem = validate._run_isolated(case, tmp_path)
    assert result is None and "signal 6 before writing a result" in problem
    writes_then_aborts = ("import os, sys, numpy as np; fh = open(sys.argv[2], 'wb'); "
                          "np.savez(fh, columns=np.array(['time', 'car.y']), data=np.zeros((3, 2))); fh.close(); os.abort()")
    monkeypatch.setattr(validate, "_CHILD", writes_then_aborts)
    result, problem = validate._run_isolated(case, tmp_path)
    assert result.columns == ["time", "car.y"] and "after writing its result" in problem
    monkeypatch.setattr(validate, "_CHILD", "import sys; print('ValueError: no such FMU', file=sys.stderr); sys.exit(1)")
    result, problem = validate._run_isolated(case, tmp_path)
    assert result is None and problem.endswith("exit status 1 before writing a result: ValueError: no such FMU")


def test_validate_command_exit_status(reference_dir, tmp_path):
    empty = tmp_path / "no-fmus"
    empty.mkdir()
    common = ["validate", "--fast", "--reference", str(reference_dir), "--fmu-dir", str(empty), "--quiet"]
    rc, out, _ = run_main(common + ["--runner", "library", "--out", str(tmp_path / "a")])
    assert rc == 0 and "PASSED" in out
    rc, out, _ = run_main(common + ["--experiment", "up-5", "--out", str(tmp_path / "b")])
    assert rc == validate.EXIT_SKIPPED and "SKIPPED fmu runs" in out
    rc, out, _ = run_main(common + ["--experiment", "up-5", "--allow-skip", "--out", str(tmp_path / "c")])
    assert rc == 0
    rc, _, err = run_main(common + ["--runner", "library,opensees", "--out", str(tmp_path / "d")])
    assert rc == 2 and "--runner" in err


def test_validate_command_fails_on_a_regression(reference_dir, tmp_path, monkeypatch):
    """End to end: the model under test has a 5 % stiffer roller spring than the one that made the reference."""
    original = validate.run_case

    def regressed(case, runner, fmu_dir=None):
        case.parameters = dict(case.parameters, k_sr=1.05 * case.parameters["k_sr"])
        return original(case, runner, fmu_dir)

    monkeypatch.setattr(validate, "run_case", regressed)
    out = tmp_path / "out"
    rc, stdout, _ = run_main(["validate", "--reference", str(reference_dir), "--runner", "library", "--experiment",
                              "up-5", "--out", str(out), "--quiet", "--max-plots", "3"])
    assert rc == validate.EXIT_FAIL and "FAIL up-5 [library] car.y" in stdout
    pngs = list((out / "plots").rglob("*.png"))
    assert len(pngs) == 3 and all(p.read_bytes().startswith(PNG_SIGNATURE) for p in pngs)
    rows = list(csv.DictReader((out / "summary.csv").open()))
    assert rows and all(r["experiment"] == "up-5" for r in rows) and any(r["passed"] == "False" for r in rows)
    assert "## Failures" in (out / "report.md").read_text()


def test_module_contract_and_cheap_import():
    assert isinstance(validate.DESCRIPTION, str) and callable(validate.add_arguments) and callable(validate.run)
    code = ("import sys, elevator_sway.validation.validate, elevator_sway.validation.funnel, "
            "elevator_sway.validation.reference; print(sorted(m for m in ('pyfunnel', 'fmpy', 'matplotlib.pyplot') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
    rc, out, _ = run_main(["validate", "--help"])
    assert rc == 0 and "--runner" in out and "--fast" in out and "exit status" in out


@pytest.mark.slow
def test_full_validation_of_every_reference_case(tmp_path):
    root = reference.default_reference_dir()
    if not root.is_dir():
        pytest.skip("reference/ not generated in this tree yet")
    rows = validate.run_validation(tmp_path, subset="full", runners=("library",), reference_dir=root)
    assert {r["experiment"] for r in rows} >= set(reference.CASES)
    assert [(r["experiment"], r["signal"]) for r in rows if r["status"] != "pass"] == []


def test_simulate_output_interval_sets_the_reference_grid():
    res = es.simulate("up-5", es.Parameters(output_interval=reference.OUTPUT_INTERVAL), duration=1.0, progress=False)
    assert np.allclose(np.diff(res.time), reference.OUTPUT_INTERVAL)


@pytest.mark.slow
def test_fmu_runs_of_the_fast_subset_stay_in_their_funnels(fmu_dir, tmp_path):
    """The FMU runner through the real co-simulation master (FMUs built by tests/conftest.py)."""
    root = reference.default_reference_dir()
    if not root.is_dir():
        pytest.skip("reference/ not generated in this tree yet")
    assert validate.fmu_availability(fmu_dir) == (True, "")
    rows = validate.run_validation(tmp_path, subset="fast", runners=("fmu",), reference_dir=root, fmu_dir=fmu_dir)
    assert {r["experiment"] for r in rows} == set(reference.FAST_CASES)
    assert [(r["experiment"], r["signal"], r["reason"]) for r in rows if r["status"] in ("fail", "error")] == []
    compared = by_signal([r for r in rows if r["experiment"] == "stationary-bottom"])
    assert compared["rope.y_mid"]["status"] == "pass" and compared["shoe.J_UL"]["status"] == "pass"
