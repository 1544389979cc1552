"""Sweeps (sweep.py): grids, Dask equals serial bit for bit, the cache, failing cases, the CLI."""
import json

import numpy as np
import pytest

from elevator_sway import cli, sweep

pytest.importorskip("dask.distributed")


def test_grid_parsing():
    """Ranges are inclusive, lists keep their types, and the product covers every combination."""
    assert sweep.parse_grid("v_max=1:10:1") == ("v_max", list(range(1, 11)))
    assert sweep.parse_grid("A_roof=0.05:0.15:0.05") == ("A_roof", [0.05, 0.1, 0.15])
    assert sweep.parse_grid("direction=up,down") == ("direction", ["up", "down"])
    cases = sweep.expand_grid({"v_max": [1, 2], "direction": ["up", "down"]}, {"experiment": "up-5"})
    assert len(cases) == 4 and {"experiment": "up-5", "v_max": 2, "direction": "down"} in cases
    assert len(sweep.table2_cases()) == 20
    with pytest.raises(ValueError, match="start:stop:step"):
        sweep.parse_grid("v_max=1:2")


CASES = [{"experiment": "stationary-middle", "duration": 2.0, "A_roof": 0.05},
         {"experiment": "up-5", "duration": 8.0, "v_max": 4.0, "a_max": 0.9, "t_total": 43.0}]


@pytest.fixture(scope="module")
def dask_rows(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep")
    return sweep.run_sweep(CASES, out, workers=2, progress=False), out


def test_dask_sweep_equals_serial_runs_bit_for_bit(dask_rows):
    """Two cases on a local Dask cluster (2 worker processes) give exactly the serial rows."""
    rows, _ = dask_rows
    serial = [sweep.run_case(c) for c in CASES]
    for a, b in zip(rows, serial):
        assert a["error"] == "" and b["error"] == ""
        for key, value in b.items():
            if key in ("wall_time", "cached"):
                continue
            assert a[key] == value, key


def test_rerun_reuses_the_cache(dask_rows):
    """A second sweep into the same folder loads every case from the cache, with identical numbers."""
    rows, out = dask_rows
    again = sweep.run_sweep(CASES, out, workers=1, progress=False)
    assert all(r["cached"] for r in again)
    for a, b in zip(rows, again):
        assert {k: v for k, v in a.items() if k != "cached"} == {k: v for k, v in b.items() if k != "cached"}
    files = list((out / "cache").glob("*.json"))
    assert len(files) == 2 and all(json.loads(f.read_text())["error"] == "" for f in files)
    assert (out / "sweep.parquet").exists() or (out / "sweep.csv").exists()


def test_a_failing_case_is_reported_and_the_rest_go_on(tmp_path):
    """An impossible profile fails with its parameters and error; the other case runs; nothing failed is cached."""
    cases = [{"experiment": "up-5", "t_total": 10.0, "duration": 1.0}, {"experiment": "stationary-top", "duration": 1.0}]
    rows = [sweep.run_case(c, str(tmp_path / "cache")) for c in cases]
    assert "ProfileError" in rows[0]["error"] and "t_j" in rows[0]["error"] and rows[0]["t_total"] == 10.0
    assert rows[1]["error"] == "" and rows[1]["rope_y_mid_peak"] > 0
    assert len(list((tmp_path / "cache").glob("*.json"))) == 1


def test_sweep_cli(tmp_path, capsys):
    """`sweep EXPERIMENT --grid ... --set ...` runs the product, writes the table, exits 1 if a case failed."""
    rc = cli.main(["sweep", "stationary-middle", "--grid", "A_roof=0.02,0.04", "--set", "duration=1",
                   "--workers", "1", "--out", str(tmp_path), "--quiet"])
    assert rc == 0
    out = capsys.readouterr().out
    assert "2 cases (0 from the cache, 0 failed)" in out
    rc = cli.main(["sweep", "stationary-middle", "--grid", "no_such=1,2", "--out", str(tmp_path), "--quiet"])
    assert rc == 2
    assert "no_such" in capsys.readouterr().err


def test_measures_of_a_case_are_consistent():
    """The row's peaks are those of a direct run; ride measures are in both m/s2 and milli-g."""
    import elevator_sway as es

    row = sweep.run_case({"experiment": "stationary-middle", "duration": 2.0})
    res = es.simulate("stationary-middle", duration=2.0)
    assert row["rope_y_mid_peak"] == float(np.abs(res["rope.y_mid"]).max())
    assert row["gap_UL_min"] == float(res["plate.gap_UL"].min())
    assert row["a_y_a95_pp_Wd_mg"] == pytest.approx(row["a_y_a95_pp_Wd"] / 9.80665e-3)


def test_table2_trends_from_the_sweep_table():
    """The Table 2 sweep's own measures show the paper's trends where this model has them (test_findings explains
    the rest): rope peak falls with v_max going up and is larger up than down; the moving contact-force peak and
    plate penetration rise from 1 to 3 m/s going up and then level off (pinned); going down they are flat (pinned)."""
    rows = {r["experiment"]: r for r in (sweep.run_case(c) for c in sweep.table2_cases())}
    assert all(r["error"] == "" for r in rows.values())
    up = [rows[f"table2-{c}-up"] for c in range(1, 11)]
    down = [rows[f"table2-{c}-down"] for c in range(1, 11)]
    rope_up = np.array([r["rope_y_mid_peak"] for r in up])
    assert np.all(np.diff(rope_up) < 0.005) and rope_up[0] > 1.35 * rope_up[-1]
    assert all(u["rope_y_mid_peak"] > d["rope_y_mid_peak"] for u, d in zip(up, down))
    force_up = np.array([max(r[f"F_{s}_lowpass_peak_moving"] for s in ("UL", "UR", "LL", "LR")) for r in up])
    force_down = np.array([max(r[f"F_{s}_lowpass_peak_moving"] for s in ("UL", "UR", "LL", "LR")) for r in down])
    gap_up = np.array([min(r[f"gap_{s}_min_moving"] for s in ("UL", "UR", "LL", "LR")) for r in up])
    assert force_up[2] > 3 * force_up[0] and force_up[3:].min() > 0.6 * force_up[3:].max()
    assert gap_up[2] < 3 * gap_up[0] < 0
    assert force_down.max() < 1.15 * force_down.min()
    # ride quality is reported for every run, in both units
    assert all(r["a_y_a95_pp_Wd_mg"] > 0 and r["a_y_max_pp_Wd"] >= r["a_y_a95_pp_Wd"] for r in up + down)


def test_killed_sweep_resumes_from_its_finished_cases(tmp_path):
    """A sweep process killed after its first finished case: the re-run takes those from the cache and completes."""
    import os
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "s"
    values = [round(0.01 * k, 2) for k in range(1, 31)]
    args = [sys.executable, "-m", "elevator_sway.cli", "sweep", "stationary-middle", "--grid",
            "A_roof=" + ",".join(map(str, values)), "--set", "duration=20", "--workers", "1", "--out", str(out),
            "--quiet"]
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.time() + 120
    while time.time() < deadline and len(list((out / "cache").glob("*.json"))) < 2:
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGKILL)  # the sweep and its Dask workers
    proc.wait()
    finished = len(list((out / "cache").glob("*.json")))
    assert 2 <= finished < len(values)
    assert not (out / "sweep.parquet").exists() and not (out / "sweep.csv").exists()  # no table that looks complete
    rows = sweep.run_sweep(sweep.expand_grid({"A_roof": values}, {"experiment": "stationary-middle", "duration": 20}),
                           out, workers=1, progress=False)
    assert sum(r["cached"] for r in rows) >= finished and all(r["error"] == "" for r in rows)


def test_the_table_carries_units_and_each_named_experiments_settings(tmp_path):
    """Parquet field metadata (and sweep.units.json beside a CSV) give every column's unit; a Table 2 row says
    its v_max and direction, not only the experiment's name."""
    from elevator_sway import sweep

    row = {"experiment": "table2-3-down"}
    sweep._add_settings(row)
    assert row["v_max"] == 3.0 and row["a_max"] == 0.8 and row["t_total"] == 55.0 and row["direction"] == "down"
    assert "landing" not in row
    parked = {"experiment": "stationary-middle", "A_roof": 0.2}
    sweep._add_settings(parked)
    assert parked == {"experiment": "stationary-middle", "A_roof": 0.2, "landing": 28}
    assert {c: sweep.column_unit(c) for c in ("rope_y_mid_peak", "P_UL_impulse", "gap_LR_min_moving", "a_y_max_pp",
                                                 "a_y_a95_pp_Wd_mg", "F_UL_lowpass_peak", "v_max", "T1", "landing",
                                                 "n_rope_segments", "wall_time", "error")} == {
        "rope_y_mid_peak": "m", "P_UL_impulse": "N.s", "gap_LR_min_moving": "m", "a_y_max_pp": "m/s2",
        "a_y_a95_pp_Wd_mg": "milli-g", "F_UL_lowpass_peak": "N", "v_max": "m/s", "T1": "s", "landing": "",
        "n_rope_segments": "", "wall_time": "s", "error": ""}
    rows = [dict(row, rope_y_mid_peak=0.4, error="", wall_time=1.0)]
    path = sweep.write_table(rows, tmp_path)
    if path.suffix == ".parquet":
        import pyarrow.parquet as pq

        schema = pq.read_schema(path)
        assert schema.field("rope_y_mid_peak").metadata[b"unit"] == b"m"
        assert json.loads(schema.metadata[b"units"])["v_max"] == "m/s"
    else:
        assert json.loads((tmp_path / "sweep.units.json").read_text())["v_max"] == "m/s"
