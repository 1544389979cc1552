"""Command line (cli.py): ``elevator-sway run`` writes the contract CSV and a PNG, prints the peaks, refuses bad input."""
from __future__ import annotations

import csv
import importlib
import os
import re
import shutil
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import elevator_sway as es
from elevator_sway import solver
from helpers import run_main

simulate_module = importlib.import_module("elevator_sway.simulate")  # (es.simulate is the function)

SHOES = ("UL", "UR", "LL", "LR")
# the public contract (../shared/contract/check_contract.py): these columns, in this order, start the CSV
CONTRACT_COLUMNS = (["time", "rope.y_mid", "car.y", "car.theta", "car.a_y"] + [f"shoe.F_{s}" for s in SHOES]
                    + [f"plate.P_{s}" for s in SHOES] + [f"plate.gap_{s}" for s in SHOES] + ["drive.l", "drive.v"])
ALL_EXPERIMENTS = (["stationary-bottom", "stationary-middle", "stationary-top", "up-5", "down-5"]
                   + [f"table2-{c}-{d}" for c in range(1, 11) for d in ("up", "down")])
QUAKE_EXPERIMENTS = ["quake-down-5", "quake-down-5-operated"]  # issue 17, after the contract's 25
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"



def read_csv(path: Path) -> tuple[list[str], np.ndarray]:
    with path.open() as fh:
        header = next(csv.reader(fh))
    return header, np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


def column(header: list[str], data: np.ndarray, name: str) -> np.ndarray:
    return data[:, header.index(name)]


def console_script() -> str:
    exe = Path(sys.executable).with_name("elevator-sway")
    if exe.exists():
        return str(exe)
    found = shutil.which("elevator-sway")
    assert found, "the elevator-sway console script is not installed (pip install -e .)"
    return found


@pytest.fixture(scope="module")
def bottom(tmp_path_factory):
    """``elevator-sway run stationary-bottom --duration 2 --out DIR``: (rc, stdout, stderr, DIR, header, data)."""
    out = tmp_path_factory.mktemp("bottom")
    rc, stdout, stderr = run_main(["run", "stationary-bottom", "--duration", "2", "--out", str(out)])
    assert rc == 0, stderr
    header, data = read_csv(out / "stationary-bottom.csv")
    return {"stdout": stdout, "out": out, "header": header, "data": data}


# --- the main run --------------------------------------------------------------------------------------------


def test_run_csv_header_starts_with_contract_columns(bottom):
    """The CSV header begins with time and the contract columns, in contract order (extra columns may follow)."""
    header = bottom["header"]
    assert header[:len(CONTRACT_COLUMNS)] == CONTRACT_COLUMNS
    assert len(set(header)) == len(header), "duplicate column names"
    assert bottom["data"].shape[1] == len(header)


def test_run_writes_a_real_png_beside_the_csv(bottom):
    """A PNG (valid signature, decodable, not blank, non-trivial size) is written next to the CSV."""
    import matplotlib.image

    png = bottom["out"] / "stationary-bottom.png"
    assert png.read_bytes()[:8] == PNG_SIGNATURE
    assert png.stat().st_size > 10_000
    img = matplotlib.image.imread(png)
    assert img.ndim == 3 and img.shape[0] > 200 and img.shape[1] > 200
    assert float(img[..., :3].std()) > 0.01, "the figure is blank"


def test_run_rows_every_5_ms_up_to_the_duration(bottom):
    """Rows at the default 5 ms output interval, from t = 0 to exactly the requested 2.0 s."""
    t = column(bottom["header"], bottom["data"], "time")
    assert t[0] == 0.0
    assert t[-1] == pytest.approx(2.0, abs=1e-12)
    assert len(t) == 401
    np.testing.assert_allclose(np.diff(t), 0.005, atol=1e-9)


def test_run_prints_the_peaks(bottom):
    """stdout names the rope midpoint and the four shoes, with the peak values of the CSV it wrote."""
    header, data, text = bottom["header"], bottom["data"], bottom["stdout"]
    m = re.search(r"rope midpoint\|?\s+([-0-9.eE+]+)\s*m", text)
    assert m, text
    assert float(m.group(1)) == pytest.approx(np.abs(column(header, data, "rope.y_mid")).max(), abs=6e-5)
    for s in SHOES:
        row = re.search(rf"^\s*{s}\s+([-0-9.eE+]+)", text, re.MULTILINE)
        assert row, f"no line for shoe {s} in\n{text}"
        assert float(row.group(1)) == pytest.approx(column(header, data, f"shoe.F_{s}").max(), abs=0.06)
    assert "stationary-bottom.csv" in text and "stationary-bottom.png" in text


def test_run_csv_agrees_with_the_python_api(bottom):
    """The CSV holds the same numbers as simulate('stationary-bottom', duration=2), to its 9 significant digits."""
    res = es.simulate("stationary-bottom", duration=2)
    assert bottom["header"] == res.columns
    assert bottom["data"].shape == res.data.shape
    np.testing.assert_allclose(bottom["data"], res.data, rtol=6e-9, atol=1e-300)


def test_run_leaves_no_temp_file(bottom):
    """The atomic CSV write leaves only the two outputs in the folder: no ``*.part`` temp file."""
    assert sorted(os.listdir(bottom["out"])) == ["stationary-bottom.csv", "stationary-bottom.png"]


def test_run_csv_has_the_usual_file_mode(bottom):
    """The CSV gets the permissions of any new file (0666 & ~umask), like the PNG written by the same run."""
    umask = os.umask(0)
    os.umask(umask)
    expected = 0o666 & ~umask
    if expected == 0o600:
        pytest.skip("umask 077: a mkstemp file looks like any other file")
    assert stat.S_IMODE((bottom["out"] / "stationary-bottom.png").stat().st_mode) == expected
    assert stat.S_IMODE((bottom["out"] / "stationary-bottom.csv").stat().st_mode) == expected


# --- --set, --output-interval --------------------------------------------------------------------------------


def test_set_parameter_A_roof_halves_the_rope_response(bottom, tmp_path):
    """--set A_roof=0.05 halves the early rope response (the model is linear while the shoes stay linear)."""
    header, data = bottom["header"], bottom["data"]
    # the assumption, from the A_roof = 0.1 output: no roller lifts off (no zero force), no retainer plate touches
    for s in SHOES:
        assert column(header, data, f"shoe.F_{s}").min() > 0.0, s
        assert column(header, data, f"plate.P_{s}").max() == 0.0, s
    rc, _, err = run_main(["run", "stationary-bottom", "--duration", "2", "--set", "A_roof=0.05", "--out", str(tmp_path),
                           "--quiet"])
    assert rc == 0, err
    h2, d2 = read_csv(tmp_path / "stationary-bottom--A_roof=0.05.csv")
    y1, y2 = column(header, data, "rope.y_mid"), column(h2, d2, "rope.y_mid")
    peak1 = np.abs(y1).max()
    assert peak1 > 0.05  # the rope does respond over these 2 s
    assert np.abs(y2).max() / peak1 == pytest.approx(0.5, rel=0.05)
    assert np.abs(2 * y2 - y1).max() < 0.05 * peak1
    np.testing.assert_allclose(column(h2, d2, "building.y_roof"), 0.5 * column(header, data, "building.y_roof"),
                               atol=1e-9)


def test_set_scenario_setting_landing_and_repeated_set(tmp_path):
    """--set landing=28 parks the car at the middle landing (drive.l = 86.4 m); --set is repeatable (A_roof=0)."""
    rc, _, err = run_main(["run", "stationary-bottom", "--duration", "0.5", "--set", "landing=28", "--set", "A_roof=0",
                           "--out", str(tmp_path), "--quiet"])
    assert rc == 0, err
    header, data = read_csv(tmp_path / "stationary-bottom--landing=28--A_roof=0.csv")
    np.testing.assert_allclose(column(header, data, "drive.l"), 86.4, atol=1e-9)
    np.testing.assert_array_equal(column(header, data, "drive.v"), 0.0)
    assert np.abs(column(header, data, "rope.y_mid")).max() < 1e-12  # no sway, no response


@pytest.mark.parametrize("item, bad_name", [("no_such_parameter=1", "no_such_parameter"), ("A_rooof=0.05", "A_rooof"),
                                            ("m_car", "m_car")])
def test_set_unknown_name_is_refused(tmp_path, item, bad_name):
    """An unknown --set name (or one without a value) is refused, non-zero, naming it; nothing is written."""
    rc, _, err = run_main(["run", "stationary-bottom", "--duration", "0.5", "--set", item, "--out", str(tmp_path / "o"),
                           "--quiet"])
    assert rc != 0
    assert bad_name in err
    assert "Traceback" not in err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("item, name", [
    ("m_car=-1", "m_car"),
    ("m_car=abc", "m_car"),
    ("n_rope_segments=2.5", "n_rope_segments"),
    ("rope_hitch_moment=maybe", "rope_hitch_moment"),
    ("d0=nan", "d0"),
    ("landing=0", "landing"),
    ("landing=2.5", "landing"),
    ("landing=abc", "landing"),
])
def test_set_bad_value_is_refused_naming_the_parameter(tmp_path, item, name):
    """A bad value is refused with a non-zero exit and a message naming the parameter (no traceback)."""
    rc, _, err = run_main(["run", "stationary-bottom", "--duration", "0.5", "--set", item, "--out", str(tmp_path / "o"),
                           "--quiet"])
    assert rc != 0
    assert re.search(rf"\b{name}\b", err), err
    assert "Traceback" not in err
    assert not (tmp_path / "o").exists()


def test_unknown_experiment_is_refused(tmp_path):
    """An unknown experiment name exits non-zero and says which name is wrong."""
    rc, _, err = run_main(["run", "no-such-experiment", "--out", str(tmp_path / "o")])
    assert rc != 0
    assert "no-such-experiment" in err
    assert not (tmp_path / "o").exists()


def test_output_interval_changes_the_row_spacing(tmp_path):
    """--output-interval 0.01 gives rows every 10 ms (101 rows over 1 s)."""
    rc, _, err = run_main(["run", "stationary-bottom", "--duration", "1", "--output-interval", "0.01", "--out",
                           str(tmp_path), "--quiet"])
    assert rc == 0, err
    header, data = read_csv(tmp_path / "stationary-bottom.csv")
    t = column(header, data, "time")
    assert len(t) == 101
    np.testing.assert_allclose(np.diff(t), 0.01, atol=1e-9)
    assert t[-1] == pytest.approx(1.0, abs=1e-12)


def test_user_dt_keeps_the_output_interval(tmp_path):
    """A user dt that does not divide the output interval must not silently change the CSV's row spacing."""
    rc, _, err = run_main(["run", "stationary-bottom", "--duration", "0.1", "--set", "dt=0.0003", "--out", str(tmp_path),
                           "--quiet"])
    assert rc == 0, err
    header, data = read_csv(tmp_path / "stationary-bottom--dt=0.0003.csv")
    t = column(header, data, "time")
    np.testing.assert_allclose(np.diff(t), 0.005, atol=1e-9)
    assert t[-1] == pytest.approx(0.1, abs=1e-9)


# --- listing commands ----------------------------------------------------------------------------------------


def test_run_help_lists_all_25_experiments():
    """``run --help`` exits 0 and shows every one of the 25 named experiments."""
    rc, out, _ = run_main(["run", "--help"])
    assert rc == 0
    assert len(ALL_EXPERIMENTS) == 25
    missing = [e for e in ALL_EXPERIMENTS if not re.search(rf"^\s*{re.escape(e)}\s", out, re.MULTILINE)]
    assert missing == []


def test_experiments_command_lists_every_experiment():
    """``elevator-sway experiments`` prints one line per experiment: the 25 of the contract, in their order, then
    the quake experiments of issue 17, and nothing else."""
    rc, out, _ = run_main(["experiments"])
    assert rc == 0
    names = [line.split()[0] for line in out.splitlines() if line.strip()]
    assert names == ALL_EXPERIMENTS + QUAKE_EXPERIMENTS
    assert names == es.experiment_names()


def test_params_command_lists_every_field_with_its_unit():
    """``elevator-sway params`` shows every Parameters field with its unit (third column) and the scenario settings."""
    rc, out, _ = run_main(["params"])
    assert rc == 0
    rows = {line.split()[0]: line.split() for line in out.splitlines()[1:] if line.strip() and not line.startswith(" ")}
    for row in es.parameter_table():
        assert row["name"] in rows, row["name"]
        assert rows[row["name"]][2] == row["unit"], row["name"]
    assert set(es.Parameters.names()) <= set(rows)
    for setting in ("landing", "v_max", "a_max", "t_total", "l_total", "direction", "t_rest"):
        assert setting in out


# --- atomic CSV write ----------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def short_result():
    return es.simulate("stationary-bottom", duration=0.2)


def _broken_write_rows(fh, data):
    fh.write("0.0,1.0,2.")  # a partial row, as a full disk leaves it
    raise OSError("No space left on device (simulated)")


def test_save_csv_failure_leaves_no_file(tmp_path, monkeypatch, short_result):
    """A failure inside Result.save_csv leaves neither the final file nor a temp file."""
    monkeypatch.setattr(simulate_module, "write_rows", _broken_write_rows)
    with pytest.raises(OSError, match="simulated"):
        short_result.save_csv(tmp_path / "run.csv")
    assert os.listdir(tmp_path) == []


def test_save_csv_failure_keeps_the_previous_file(tmp_path, monkeypatch, short_result):
    """A failed save does not clobber an existing CSV of the same name (write to a temp file, then rename)."""
    target = tmp_path / "run.csv"
    short_result.save_csv(target)
    before = target.read_bytes()
    assert before.startswith(b"time,")
    monkeypatch.setattr(simulate_module, "write_rows", _broken_write_rows)
    with pytest.raises(OSError):
        short_result.save_csv(target)
    assert target.read_bytes() == before
    assert os.listdir(tmp_path) == ["run.csv"]


def test_cli_run_failing_in_save_writes_nothing(tmp_path, monkeypatch):
    """The CLI run whose CSV write fails exits 4 with a message and leaves no CSV and no temp file."""
    monkeypatch.setattr(simulate_module, "write_rows", _broken_write_rows)
    out = tmp_path / "o"
    rc, _, err = run_main(["run", "stationary-bottom", "--duration", "0.2", "--out", str(out), "--quiet"])
    assert rc == 4 and "file error" in err and "simulated" in err
    assert [n for n in os.listdir(out) if n.endswith((".csv", ".part"))] == []


# --- unstable step -------------------------------------------------------------------------------------------


def test_dt_above_the_stability_bound_is_refused(tmp_path):
    """--set dt above the stability bound exits non-zero naming dt and the bound, before writing anything."""
    rc, _, err = run_main(["run", "stationary-bottom", "--duration", "1", "--set", "dt=0.002", "--out",
                           str(tmp_path / "o"), "--quiet"])
    assert rc != 0
    assert re.search(r"\bdt = 0\.002\b", err), err
    assert "stability bound" in err
    assert not (tmp_path / "o").exists()


def test_diverging_run_exits_non_zero_naming_dt(tmp_path, monkeypatch):
    """With the bound check defeated, an unstable dt really diverges: exit 3, a message naming dt, no CSV."""
    monkeypatch.setattr(solver, "stability_bound", lambda *args, **kwargs: (1.0, "test bound"))
    rc, _, err = run_main(["run", "stationary-bottom", "--duration", "1", "--set", "dt=0.0025", "--out",
                           str(tmp_path / "o"), "--quiet"])
    assert rc == 3
    assert "diverged" in err
    assert re.search(r"\bdt = 0\.0025\b", err), err
    assert not (tmp_path / "o" / "stationary-bottom.csv").exists()


# --- the installed executable --------------------------------------------------------------------------------


def test_console_script_runs(tmp_path):
    """The installed ``elevator-sway`` executable runs an experiment end to end."""
    r = subprocess.run([console_script(), "run", "stationary-bottom", "--duration", "1", "--out", str(tmp_path),
                        "--quiet"], capture_output=True, text=True, timeout=600, env={**os.environ, "MPLBACKEND": "Agg"})
    assert r.returncode == 0, r.stderr
    assert "rope midpoint" in r.stdout
    header, data = read_csv(tmp_path / "stationary-bottom.csv")
    assert header[:len(CONTRACT_COLUMNS)] == CONTRACT_COLUMNS
    assert column(header, data, "time")[-1] == pytest.approx(1.0, abs=1e-12)
    assert (tmp_path / "stationary-bottom.png").read_bytes()[:8] == PNG_SIGNATURE


def test_console_script_refuses_an_unknown_parameter(tmp_path):
    """The executable refuses an unknown --set name with a non-zero exit and a one-line error, not a traceback."""
    r = subprocess.run([console_script(), "run", "stationary-bottom", "--duration", "1", "--set", "no_such_parameter=1",
                        "--out", str(tmp_path / "o")], capture_output=True, text=True, timeout=600)
    assert r.returncode != 0
    assert "no_such_parameter" in r.stderr
    assert "Traceback" not in r.stderr
    assert not (tmp_path / "o").exists()


def test_streamed_run_writes_the_same_csv_with_flat_memory(tmp_path):
    """--stream writes byte for byte the CSV of an in-memory run, keeps only a thinned copy, leaves no temp file."""
    from elevator_sway.simulate import simulate_to_csv

    rc, out, err = run_main(["run", "stationary-middle", "--duration", "12", "--stream", "--out", str(tmp_path / "s"),
                             "--quiet"])
    assert rc == 0, err
    assert "streamed to disk" in out
    rc, _, err = run_main(["run", "stationary-middle", "--duration", "12", "--out", str(tmp_path / "m"), "--quiet"])
    assert rc == 0, err
    streamed = (tmp_path / "s" / "stationary-middle.csv").read_bytes()
    assert streamed == (tmp_path / "m" / "stationary-middle.csv").read_bytes()
    assert sorted(os.listdir(tmp_path / "s")) == ["stationary-middle.csv", "stationary-middle.png"]
    thin = simulate_to_csv(tmp_path / "t.csv", "stationary-middle", duration=12, keep_rows=100)
    assert thin.rows_written == 2401 and thin.data.shape[0] <= 2 * 100 + 2


def test_interrupted_streamed_run_leaves_no_csv(tmp_path, monkeypatch):
    """A streamed run that dies half-way leaves neither the final CSV nor a temp file."""
    from elevator_sway import solver as solver_mod
    from elevator_sway.simulate import simulate_to_csv

    calls = {"n": 0}
    original = solver_mod.Solver.run

    def dying(self, *a, **k):
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt
        return original(self, *a, **k)

    monkeypatch.setattr(solver_mod.Solver, "run", dying)
    with pytest.raises(KeyboardInterrupt):
        simulate_to_csv(tmp_path / "x.csv", "stationary-middle", duration=30)
    assert os.listdir(tmp_path) == []


def test_a_missing_optional_package_names_the_extra_to_install(monkeypatch):
    import elevator_sway.fmu.master as master

    def no_fmpy(*args, **kwargs):
        raise ModuleNotFoundError("No module named 'fmpy'", name="fmpy")

    monkeypatch.setattr(master, "cosimulate", no_fmpy)
    monkeypatch.setattr(master, "cosimulate_to_csv", no_fmpy)
    rc, _, err = run_main(["cosim", "stationary-bottom", "--duration", "0.1"])
    assert rc == 5 and "needs the package fmpy: pip install 'elevator-sway[fmu]'" in err


def test_a_plate_pressed_deep_into_its_rail_warns(tmp_path):
    rc, out, _ = run_main(["run", "stationary-top", "--set", "A_roof=2", "--duration", "6", "--out", str(tmp_path),
                           "--quiet"])
    assert rc == 0 and "warning: a retainer plate is pressed" in out
    rc, out, _ = run_main(["run", "stationary-top", "--duration", "6", "--out", str(tmp_path), "--quiet"])
    assert rc == 0 and "warning" not in out  # the paper's sway stays a small contact


def test_a_run_with_set_gets_its_own_files_and_a_replaced_file_is_announced(tmp_path):
    """--set names the files after the change; the default run's files stay; re-running says it replaces them."""
    args = ["run", "stationary-bottom", "--duration", "0.2", "--out", str(tmp_path), "--quiet"]
    assert run_main(args)[0] == 0
    before = (tmp_path / "stationary-bottom.csv").read_bytes()
    rc, out, err = run_main(args + ["--set", "A_roof=0.2"])
    assert rc == 0, err
    assert (tmp_path / "stationary-bottom.csv").read_bytes() == before
    assert (tmp_path / "stationary-bottom--A_roof=0.2.csv").exists()
    assert (tmp_path / "stationary-bottom--A_roof=0.2.png").exists()
    assert "replacing" not in err
    rc, _, err = run_main(args + ["--set", "A_roof=0.2"])
    assert rc == 0 and "replacing" in err and "stationary-bottom--A_roof=0.2.csv" in err
    rc, out, err = run_main(args + ["--name", "mine"])
    assert rc == 0 and sorted(p.name for p in tmp_path.glob("mine.*")) == ["mine.csv", "mine.png"]
    assert run_main(args + ["--name", "sub/mine"])[0] == 2


def test_an_out_that_is_a_file_is_refused_in_plain_words(tmp_path):
    target = tmp_path / "file"
    target.write_text("x")
    rc, _, err = run_main(["run", "stationary-bottom", "--duration", "0.1", "--out", str(target), "--quiet"])
    assert rc == 2 and "is a file, not a folder" in err
    assert target.read_text() == "x"


def test_a_mistyped_name_suggests_the_closest_one():
    rc, _, err = run_main(["run", "stationary-botom"])
    assert rc == 2 and "did you mean stationary-bottom?" in err
    rc, _, err = run_main(["run", "stationary-bottom", "--set", "A_rof=0.2"])
    assert rc == 2 and "did you mean A_roof?" in err
    rc, _, err = run_main(["sweep", "up-6", "--out", "unused"])
    assert rc == 2 and "did you mean up-5?" in err


def test_params_lists_parameters_and_scenario_settings_within_the_width():
    rc, out, _ = run_main(["params"])
    assert rc == 0
    assert max(len(line) for line in out.splitlines()) <= 110
    settings = out.split("scenario settings")[1]
    for name in es.experiments.SETTING_NAMES:
        assert re.search(rf"^{name}\s", settings, re.M), name
    assert re.search(r"^v_max\s+5\s+m/s\s", settings, re.M)


def test_the_first_run_says_it_compiles(monkeypatch, tmp_path):
    from elevator_sway import _jitcache

    es.simulate("stationary-bottom", duration=0.05, progress=False)  # compiles and caches, if not yet
    assert _jitcache.will_compile(solver.advance) is False
    monkeypatch.setattr(_jitcache, "will_compile", lambda *f: True)
    rc, _, err = run_main(["run", "stationary-bottom", "--duration", "0.05", "--out", str(tmp_path), "--quiet"])
    assert rc == 0 and "compiling kernels, once per installation" in err


def test_run_and_cosim_print_one_summary_layout(capsys):
    """print_summary is the one layout; a streamed run (no low-passed force) prints '-' in that column."""
    from elevator_sway import cli

    peaks = {"rope.y_mid": 0.5, "car.y": 1e-3, "car.a_y": 0.2}
    for s in SHOES:
        peaks.update({f"shoe.F_{s}": 100.0, f"plate.P_{s}": 0.0, f"plate.gap_{s}": 0.004})
    cli.print_summary("t", "timing", peaks, None, dict.fromkeys(SHOES, 0.0), "wrote x")
    text = capsys.readouterr().out
    assert "F_lowpass20Hz [N]" in text and "min gap [mm]" in text and "|car y| 1.000 mm" in text
    assert re.search(r"^  UL\s+100\.0\s+-\s+0\.0", text, re.M)


def test_build_fmu_without_pythonfmu_exits_5_naming_the_extra(tmp_path):
    code = ("import sys; sys.modules['pythonfmu'] = None; sys.argv = ['build_fmu.py', '--out', sys.argv[1]]; "
            "import runpy; runpy.run_path('build_fmu.py', run_name='__main__')")
    root = Path(__file__).resolve().parents[1]
    r = subprocess.run([sys.executable, "-c", code, str(tmp_path)], capture_output=True, text=True, cwd=root,
                       timeout=300)
    assert r.returncode == 5, r.stderr
    assert "pip install 'elevator-sway[fmu]'" in r.stderr and "Traceback" not in r.stderr


def test_validate_without_pyfunnel_exits_5_naming_the_extra(monkeypatch):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "pyfunnel" else real(name, *a))
    rc, _, err = run_main(["validate", "--fast"])
    assert rc == 5 and "pip install 'elevator-sway[validate]'" in err


@pytest.mark.parametrize("command", [["sweep", "stationary-middle"], ["validate", "--fast"], ["report", "--quick"],
                                     ["resonance-map"], ["cosim", "stationary-middle"]])
def test_every_out_that_is_a_file_is_refused(command, tmp_path):
    target = tmp_path / "file"
    target.write_text("x")
    rc, _, err = run_main(command + ["--out", str(target)])
    assert rc == 2 and "is a file, not a folder" in err, (rc, err)
    assert target.read_text() == "x"
