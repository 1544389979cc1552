"""Issue 17: the modal building driven by records (library, CLI, FMU component alike) and the rope along its
length (rope.y_max, rope.x_at_max, the clearance's exceedances)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

import elevator_sway as es
from elevator_sway import cli, measures
from elevator_sway.building import CUBIC_PARTICIPATION, ModalSway, SwayError, mode_shape, mode_shape_at
from elevator_sway.experiments import ParkedDrive, Scenario
from elevator_sway.ground_motion import GroundMotionError, read_ground_motion, read_wind_csv
from elevator_sway.solver import COLUMNS, Solver

# ---------------------------------------------------------------- the modal building against its closed form

def test_free_decay_matches_the_damped_oscillator():
    """After a short ground pulse the roof decays as exp(-zeta w t) cos(w_d t + phase): the closed form through
    the state at the pulse's end, at 2000 times."""
    T1, zeta, dt = 5.0, 0.03, 0.01
    t = np.arange(0, 60.0 + dt / 2, dt)
    a = np.where(t < 0.5, 1.0, 0.0)
    sway = ModalSway(t, a, T1=T1, zeta=zeta)
    w = 2 * math.pi / T1
    wd = w * math.sqrt(1 - zeta**2)
    t_end = 0.5
    q0, v0 = (x[0] for x in sway.evaluate(np.array([t_end])))
    tt = np.linspace(t_end, 55.0, 2000)
    tau = tt - t_end
    closed = np.exp(-zeta * w * tau) * (q0 * np.cos(wd * tau) + (v0 + zeta * w * q0) / wd * np.sin(wd * tau))
    q, _ = sway.evaluate(tt)
    assert_allclose(q, closed, atol=1e-12 * np.abs(closed).max())


def test_harmonic_steady_state_of_ground_motion_and_wind():
    """a_g = A sin(W t) and F = F0 sin(W t): the steady amplitude is |P A - F0 / M| / sqrt((w^2 - W^2)^2 +
    (2 zeta w W)^2) (the two forcings in phase, opposite signs), within 0.5 % (the hold over 5 ms samples)."""
    T1, zeta, dt, W = 4.0, 0.05, 0.005, 2 * math.pi / 3.0
    t = np.arange(0, 200.0 + dt / 2, dt)
    A, F0, M = 0.2, 1.0e6, 2.0e7
    sway = ModalSway(t, A * np.sin(W * t), T1=T1, zeta=zeta, wind_t=t, wind_force=F0 * np.sin(W * t), modal_mass=M)
    w = 2 * math.pi / T1
    expected = abs(-CUBIC_PARTICIPATION * A + F0 / M) / math.hypot(w * w - W * W, 2 * zeta * w * W)
    q, _ = sway.evaluate(t[t > 150.0])
    assert 0.5 * (q.max() - q.min()) == pytest.approx(expected, rel=5e-3)


def test_ground_and_wind_on_different_grids_hold_each_record():
    """Two records on different grids: the forcing is each one held, added (the same as one merged record)."""
    tg, tw = np.arange(0, 10.01, 0.02), np.arange(0, 10.01, 0.05)
    rng = np.random.default_rng(3)
    ag, fw = rng.normal(size=tg.size), rng.normal(size=tw.size) * 1e6
    both = ModalSway(tg, ag, wind_t=tw, wind_force=fw)
    grid = np.union1d(tg, tw)
    held_g = ag[np.searchsorted(tg, grid, side="right") - 1]
    held_w = fw[np.searchsorted(tw, grid, side="right") - 1]
    merged = ModalSway(grid, held_g - held_w / (CUBIC_PARTICIPATION * 2.0e7))
    assert_allclose(both.evaluate(grid)[0], merged.evaluate(grid)[0], rtol=1e-12, atol=1e-15)


def test_library_and_fmu_component_are_identical_with_ground_and_wind():
    """ModalSway at its samples is the BuildingSway component stepped with ground.a and wind.F, bit for bit
    (both take building.py's modal_forcing and modal_propagate), and a_roof likewise."""
    from elevator_sway.fmu.components import BuildingComponent

    rng = np.random.default_rng(11)
    t = np.arange(400) * 0.01
    a, f = rng.normal(size=t.size), rng.normal(size=t.size) * 5e5
    sway = ModalSway(t, a, T1=3.0, zeta=0.04, participation=1.3, wind_t=t, wind_force=f, modal_mass=1.0e7)
    comp = BuildingComponent("modal", T1=3.0, zeta=0.04, participation=1.3, modal_mass=1.0e7, t0=0.0)
    rows = [[comp.outputs["y_roof"], comp.outputs["v_roof"]]]
    acc = []
    for k in range(t.size - 1):
        out = comp.step(t[k], t[k + 1] - t[k], ground_a=a[k], wind_force=f[k])
        rows.append([out["y_roof"], out["v_roof"]])
        acc.append(out["a_roof"])
    motion = sway.motion(t)
    assert_array_equal(motion[:, :2], np.array(rows))
    # a_roof at t[k+1] is the acceleration with the forcing of the interval that ends there
    from elevator_sway.building import modal_acceleration
    expect = [modal_acceleration(sway.omega, sway.zeta, *motion[k + 1, :2], sway.forcing[k]) for k in range(t.size - 1)]
    assert_array_equal(acc, expect)


def test_modal_sway_bad_input_named():
    with pytest.raises(SwayError, match="wind_force"):
        ModalSway(wind_t=[0.0, 1.0], wind_force=[0.0, np.inf])
    with pytest.raises(SwayError, match="modal_mass"):
        ModalSway([0.0, 1.0], [0.0, 0.0], modal_mass=0.0)
    with pytest.raises(SwayError, match="needs a ground"):
        ModalSway()


# ---------------------------------------------------------------- the records on the command line

AT2 = """PEER NGA STRONG MOTION DATABASE RECORD
synthetic test record
ACCELERATION TIME SERIES IN UNITS OF G
NPTS=  {n}, DT=   .0200 SEC
{values}
"""


def _ground_record(n=101, seed=5):
    rng = np.random.default_rng(seed)
    return np.arange(n) * 0.02, 0.02 * rng.normal(size=n)  # [s], [g]


def _run_and_read(tmp_path, extra, name):
    out = tmp_path / "o"
    assert cli.main(["run", "stationary-middle", "--duration", "1", "--out", str(out), "--quiet", "--name", name]
                    + extra) == 0
    data = np.genfromtxt(out / f"{name}.csv", delimiter=",", names=True)
    return data


def test_cli_ground_record_at2_and_csv_drive_the_modal_building(tmp_path):
    """--ground-csv: an .AT2 (by suffix, in g) and the same record as CSV in g give the same roof motion, which is
    ModalSway of the Parameters on the record read by read_ground_motion (scale and baseline applied)."""
    t, a_g = _ground_record()
    at2 = tmp_path / "rec.at2"
    at2.write_text(AT2.format(n=t.size, values="\n".join(f"{v:.7E}" for v in a_g)))
    csv = tmp_path / "rec.csv"
    csv.write_text("time,a\n" + "\n".join(f"{ti:.2f},{v:.7E}" for ti, v in zip(t, a_g)) + "\n")
    opts = ["--ground-scale", "2.5", "--baseline", "--set", "T1=2.0", "--set", "zeta_building=0.05"]
    d1 = _run_and_read(tmp_path, ["--ground-csv", str(at2)] + opts, "at2")
    d2 = _run_and_read(tmp_path, ["--ground-csv", str(csv), "--ground-units", "g"] + opts, "csv")
    assert_array_equal(d1["buildingy_roof"], d2["buildingy_roof"])
    rec = read_ground_motion(at2, scale=2.5, baseline_correct=True)
    sway = ModalSway.from_parameters(es.Parameters(T1=2.0, zeta_building=0.05), rec)
    expected, _ = sway.evaluate(d1["time"])
    assert np.abs(expected).max() > 1e-4
    assert_allclose(d1["buildingy_roof"], expected, rtol=1e-8, atol=1e-12)


def test_cli_wind_record_drives_the_modal_building(tmp_path):
    t = np.arange(0, 1.001, 0.01)
    wind = tmp_path / "wind.csv"
    wind.write_text("time,F\n" + "\n".join(f"{ti:.2f},{2e6 * math.sin(3 * ti):.6f}" for ti in t) + "\n")
    d = _run_and_read(tmp_path, ["--wind-csv", str(wind), "--set", "modal_mass=1e7"], "wind")
    sway = ModalSway.from_parameters(es.Parameters(modal_mass=1e7), wind=read_wind_csv(wind))
    assert_allclose(d["buildingy_roof"], sway.evaluate(d["time"])[0], rtol=1e-8, atol=1e-12)


def test_cli_refuses_mixed_or_orphan_record_options(tmp_path, capsys):
    rec = tmp_path / "a.csv"
    rec.write_text("0,0\n1,0.1\n")
    base = ["run", "stationary-middle", "--duration", "1", "--out", str(tmp_path / "o"), "--quiet"]
    assert cli.main(base + ["--sway-csv", str(rec), "--ground-csv", str(rec)]) == 2
    assert "cannot be combined" in capsys.readouterr().err
    assert cli.main(base + ["--ground-scale", "2"]) == 2
    assert "apply to a --ground-csv" in capsys.readouterr().err
    bad = tmp_path / "bad.csv"
    bad.write_text("time,a\n0,0\n0.5,nan\n")
    assert cli.main(base + ["--ground-csv", str(bad)]) == 2
    assert "bad.csv:3: field 'acceleration'" in capsys.readouterr().err
    at2 = tmp_path / "rec.AT2"
    at2.write_text(AT2.format(n=2, values="0.1 0.2"))
    assert cli.main(base + ["--ground-csv", str(at2), "--ground-units", "m/s2"]) == 2
    assert "is in g" in capsys.readouterr().err


@pytest.mark.parametrize("text, where", [
    ("time,F\n0,0\n0,1\n", ":3: field 'time'"),
    ("time,F\n0,0\n1,x\n", ":3: field 'force' = 'x'"),
    ("time,F\n0,0\n1,2,3\n", ":3: 3 fields"),
])
def test_wind_csv_malformed_refused(tmp_path, text, where):
    path = tmp_path / "w.csv"
    path.write_text(text)
    with pytest.raises(GroundMotionError, match=where):
        read_wind_csv(path)


# ---------------------------------------------------------------- the rope along its length

def test_mode_shape_at_is_mode_shape():
    z = np.linspace(0, 171.0, 37)
    assert_allclose([mode_shape_at(v, 171.0) for v in z], mode_shape(z, 171.0), rtol=1e-15, atol=1e-16)


def test_rope_y_max_against_the_rope_state():
    """rope.y_max and rope.x_at_max of the last record are the max over the rope nodes of |u_i - psi(H - x_i) Y|,
    computed here from the solver's state with numpy."""
    p = es.Parameters(n_rope_segments=40, clearance=0.05)
    l = p.rope_length_at_landing(1)
    scen = es.experiment("stationary-bottom", p, duration=6.0)
    solver = Solver(p, l, (l, l), inputs0=scen.inputs(np.array([0.0]))[0])
    rows = solver.run(6.0, scen.inputs)
    last = dict(zip(COLUMNS, rows[-1]))
    N = p.n_rope_segments
    x = np.arange(1, N) * l / N
    y_roof = scen.inputs(np.array([solver.time]))[0, 0]
    rel = np.abs(solver.X[:N - 1] - mode_shape(p.H - x, p.H) * y_roof)
    assert last["rope.y_max"] == pytest.approx(rel.max(), rel=1e-12)
    assert last["rope.x_at_max"] == pytest.approx(x[np.argmax(rel)], rel=1e-12)
    assert 0.0 < last["rope.x_at_max"] < l
    # the solver's cumulative exceedance columns are measures.clearance_measures' count from the y_max column
    res = es.simulate(scen, p, progress=False)
    m = measures.clearance_measures(res)
    assert m["rope.exceedances"] >= 1 and m["rope.exceed_time"] > 0
    assert res["rope.exceedances"][-1] == m["rope.exceedances"]
    assert res["rope.exceed_time"][-1] == pytest.approx(m["rope.exceed_time"], rel=1e-9)
    assert m["rope.y_max"] == res["rope.y_max"].max() and m["rope.first_exceedance"] > 0


def test_clearance_counting_rule():
    """Episodes of consecutive samples above the clearance, and the intervals that end above it."""

    class R:
        columns = ["time", "rope.y_max", "rope.x_at_max"]

        def __init__(self, y):
            self.data = np.c_[np.arange(len(y)) * 0.5, y, np.full(len(y), 3.0)]
            self.params = es.Parameters(clearance=1.0)

        def __getitem__(self, k):
            return self.data[:, self.columns.index(k)]

    m = measures.clearance_measures(R([0.0, 1.5, 2.0, 0.5, 0.9, 1.2, 0.0]))
    assert (m["rope.exceedances"], m["rope.exceed_time"], m["rope.first_exceedance"]) == (2.0, 1.5, 0.5)
    assert (m["rope.y_max"], m["rope.t_at_max"]) == (2.0, 1.0)
    assert measures.clearance_measures(R([0.0, 0.5]))["rope.exceedances"] == 0.0
    with pytest.raises(ValueError, match="clearance"):
        measures.clearance_measures(R([0.0, 0.5]), clearance=-1.0)


def test_run_summary_reports_the_rope_and_clearance(tmp_path, capsys):
    assert cli.main(["run", "stationary-bottom", "--duration", "2", "--out", str(tmp_path), "--quiet",
                     "--set", "clearance=0.05"]) == 0
    out = capsys.readouterr().out
    assert "rope along its length: peak |y - hoistway|" in out and "clearance 0.05 m exceeded" in out


def test_modal_sway_in_a_scenario_runs():
    t = np.arange(0, 2.01, 0.01)
    sway = ModalSway(t, 0.5 * np.sin(2 * np.pi * t / 4.0))
    p = es.Parameters()
    res = es.simulate(Scenario(sway, ParkedDrive(p.rope_length_at_landing(28)), 1.0), p, progress=False)
    assert_allclose(res["building.y_roof"], sway.evaluate(res.time)[0], rtol=1e-12, atol=1e-15)


def test_a_record_in_the_wrong_units_is_refused(tmp_path):
    """A record whose values, read in the units given, exceed 10 g is refused naming the file and the sample
    (here cm/s2 read as m/s2, and m/s2 read as g); the modal building refuses such an array too."""
    cm = tmp_path / "cm.csv"
    cm.write_text("time,a\n0,0\n0.01,150.0\n0.02,-320.0\n")
    with pytest.raises(GroundMotionError, match=r"cm.csv: sample 2 \(t = 0.01 s\).*wrong units"):
        read_ground_motion(cm)
    ms2 = tmp_path / "ms2.csv"
    ms2.write_text("time,a\n0,0\n0.01,3.5\n0.02,12.0\n")
    read_ground_motion(ms2)  # 12 m/s2 is a (strong) record
    with pytest.raises(GroundMotionError, match="sample 3"):
        read_ground_motion(ms2, units="g")
    with pytest.raises(SwayError, match=r"ground_a: sample 2 \(t = 1 s\).*wrong units"):
        ModalSway([0.0, 1.0], [0.0, 150.0])


# ---------------------------------------------------------------- the ground record inside BuildingSway

def test_the_building_component_holds_a_record_as_modal_sway_does():
    """BuildingComponent(record=...) stepped at the record's own spacing is ModalSway at its samples bit for bit
    (y, v and a_roof from the left); at other communication steps, cut at the samples inside each step, it is
    ModalSway's exact solution to rounding (the measured worst 5e-13 m on 0.44 m)."""
    from elevator_sway.fmu.components import BuildingComponent
    from elevator_sway.ground_motion import synthetic_ground_motion

    rec = synthetic_ground_motion(30.0, 0.01, T_g=4.0, seed=5, pga=0.4)
    sway = ModalSway(rec.t, rec.a, T1=4.0, zeta=0.02)
    comp = BuildingComponent("modal", T1=4.0, zeta=0.02, record=rec)
    rows, acc = [[comp.outputs["y_roof"], comp.outputs["v_roof"]]], []
    for k in range(2000):
        out = comp.step(k * 0.01, 0.01)
        rows.append([out["y_roof"], out["v_roof"]])
        acc.append(out["a_roof"])
    t = np.arange(2001) * 0.01
    assert_array_equal(np.array(rows), sway.motion(t)[:, :2])
    assert_array_equal(acc, sway.acceleration(t[1:], left=True))
    for h in (0.03, 0.007):  # steps across samples and inside intervals
        comp = BuildingComponent("modal", T1=4.0, zeta=0.02, record=rec)
        n = int(25.0 / h)
        y = [comp.step(k * h, h)["y_roof"] for k in range(n)]
        assert_allclose(y, sway.evaluate((np.arange(n) + 1) * h)[0], rtol=0, atol=2e-12)
    with pytest.raises(es.ParameterError, match="excitation = 'modal'"):
        BuildingComponent("sine", record=rec)


def _write_csv(path, t, a):
    path.write_text("time,acceleration\n" + "".join(f"{x!r},{y!r}\n" for x, y in zip(t.tolist(), a.tolist())))
    return path


def test_the_building_fmu_reads_its_ground_record_from_a_file(fmu_dir, tmp_path):
    """ground.file: a CSV in m/s2 read back bit for bit gives ModalSway's roof motion bit for bit on the compiled
    fast path; an AT2 in g with ground.scale and ground.baseline is read as read_ground_motion reads it."""
    from elevator_sway.fmu.master import FMUInstance
    from elevator_sway.ground_motion import read_at2, synthetic_ground_motion

    rec = synthetic_ground_motion(20.0, 0.01, T_g=4.0, seed=8, pga=0.5)
    csv = _write_csv(tmp_path / "rec.csv", rec.t, rec.a)
    at2 = tmp_path / "rec.AT2"
    values = rec.a[:1000] / 9.80665
    at2.write_text("PEER NGA STRONG MOTION DATABASE RECORD\nsynthetic, seed 8\nACCELERATION TIME SERIES IN UNITS OF G\n"
                   f"NPTS= {values.size}, DT= .0100 SEC\n" + "\n".join(f"{v:.7E}" for v in values) + "\n")
    for path, extra, want in [(csv, {}, rec), (at2, {"ground.scale": 2.0, "ground.baseline": True},
                                                read_at2(at2, scale=2.0, baseline_correct=True))]:
        sway = ModalSway(want.t, want.a, T1=4.0, zeta=0.02)
        with FMUInstance(fmu_dir / "BuildingSway.fmu", "b") as b:
            b.initialise(0.0, {"excitation": 2, "zeta": 0.02, "ground.file": str(path), **extra})
            read = b.reader(("y_roof",))
            y = [read()[0]]
            for k in range(1200):
                b.do_step(k * 0.01, 0.01)
                y.append(read()[0])
            assert b.fmu.getInteger([b.variables["fmu.python_steps"].valueReference]) == [0]  # the fast path
        expect = sway.evaluate(np.arange(1201) * 0.01)[0]
        inside = np.arange(1201) < want.t.size  # (after the record's end its last value is held: ModalSway takes
        assert_array_equal(np.array(y)[inside], expect[inside])  # that time in one step, the FMU in steps of h)
        assert_allclose(y, expect, rtol=0, atol=1e-12)
        assert np.abs(y).max() > 0.05


@pytest.mark.parametrize("text, match", [
    (None, r"ground.file = '.*nowhere.csv': no file .*nowhere.csv"),
    ("time,a\n0,0\n0.01,0.5\n0.02,nan\n", r"bad.csv:4: field 'acceleration' = 'nan' is not a number"),
    ("time,a\n0,0\n0.02,0.5\n0.01,0.2\n", r"bad.csv:4: field 'time' = '0.01' does not increase"),
    ("time,a\n0,0\n0.01,150\n", r"bad.csv: sample 2 .* wrong units"),
])
def test_the_building_fmu_refuses_a_missing_or_malformed_record(fmu_dir, tmp_path, text, match):
    """fmi2Error at initialisation, the logged message naming the file and its line (or the file missing)."""
    from elevator_sway.fmu.master import CosimError, FMUInstance

    path = tmp_path / ("nowhere.csv" if text is None else "bad.csv")
    if text is not None:
        path.write_text(text)
    with FMUInstance(fmu_dir / "BuildingSway.fmu", "b") as b:
        with pytest.raises(CosimError, match=match):
            b.initialise(0.0, {"excitation": 2, "ground.file": str(path)})
    with FMUInstance(fmu_dir / "BuildingSway.fmu", "b") as b:
        with pytest.raises(CosimError, match=r"drives the modal building only \(excitation = 2\)"):
            b.initialise(0.0, {"excitation": 1, "ground.file": str(tmp_path / "x.csv")})


@pytest.mark.parametrize("name", ["quake-down-5", "quake-down-5-operated"])
def test_the_quake_experiments_cosimulate_as_the_library_runs_them(fmu_dir, name):
    """The fmpy master on the quake experiments (four FMUs when operated, connected as the operated SSP connects
    them; BuildingSway reading the seeded record from a file): the roof motion at the communication points is
    the library's ModalSway bit for bit, the drive (and so the operation's command) the library's OperatedDrive
    to 1e-12 m (the drive's time is accumulated step by step, as in up-5), and the rope and shoes agree with the
    monolithic run as the three-FMU experiments do (tests/test_fmu.py: peak within 1 %)."""
    from elevator_sway.fmu.master import cosimulate

    T = 25.0  # the operation trips at 15.7 s (during the run)
    co = cosimulate(name, duration=T, fmu_dir=fmu_dir, progress=False)
    sc = es.experiment(name, duration=T)
    assert_array_equal(co["building.y_roof"], sc.sway.evaluate(co.time)[0])
    assert_allclose(co["drive.l"], sc.drive.evaluate(co.time)[0], rtol=0, atol=1e-12)
    mono = es.simulate(name, duration=T, progress=False)
    for col in ("rope.y_mid", "rope.y_max", "car.y"):
        assert np.abs(co[col]).max() == pytest.approx(np.abs(mono[col]).max(), rel=0.01), col
    assert np.abs(co["rope.y_mid"]).max() > 0.2


def test_a_quake_checkpoint_restores_after_its_cosimulation_closed(fmu_dir, tmp_path, monkeypatch):
    """The building's FMU state names its ground.file: the record outlives the Cosimulation that wrote it (a file
    named by its hash in the cache), so a checkpoint continues in a new Cosimulation after the first has closed,
    bit for bit as one run."""
    from elevator_sway.fmu.master import Cosimulation

    monkeypatch.setenv("ELEVATOR_SWAY_CACHE", str(tmp_path / "cache"))
    name, n = "quake-down-5-operated", 400  # 4 s
    with Cosimulation(name, fmu_dir=fmu_dir) as whole:
        straight = whole.advance(n)
    with Cosimulation(name, fmu_dir=fmu_dir) as first:
        head = first.advance(n // 2)
        blob = first.checkpoint()
    with Cosimulation(name, fmu_dir=fmu_dir) as second:
        second.restore(blob)
        tail = second.advance(n // 2)
    assert np.array_equal(np.vstack([head, tail]), straight)
    assert len(list((tmp_path / "cache" / "ground-records").glob("*.csv"))) == 1  # one record, shared
