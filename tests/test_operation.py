"""The sway-control operation (issue 17): its logic, its bad input, the commanded drive, the quake experiments."""
from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_array_equal

import elevator_sway as es
from elevator_sway.fmu.components import DriveComponent
from elevator_sway.operation import (
    DEFAULT_PARK_SCORE,
    NORMAL,
    TRIPPED,
    OperatedDrive,
    SwayOperation,
    safe_landings,
)
from elevator_sway.parameters import ParameterError

P = es.Parameters()
H = 0.01


def _drive_signal(op, y, l_stop=None, t0=0.0):
    """Step ``op`` over the samples ``y`` (one per H); returns the outputs after each step."""
    l_stop = P.rope_length_at_landing(1) if l_stop is None else l_stop
    out = []
    for k, yk in enumerate(y):
        out.append(op.step(t0 + k * H, H, float(yk), 0.0, l_stop))
    return out


def test_trip_needs_the_level_for_the_hold_time():
    """A level above trip_level for 1.99 s does not trip (hold 2 s); for 2 s it does, at 2 s after it rose."""
    op = SwayOperation(P, [10, 20], trip_level=0.1, hold_time=2.0, reset_level=0.05, reset_time=5.0, window=H)
    short = np.r_[np.full(199, 0.2), np.zeros(300)]
    assert all(o["tripped"] == NORMAL for o in _drive_signal(op, short))
    op = SwayOperation(P, [10, 20], trip_level=0.1, hold_time=2.0, reset_level=0.05, reset_time=5.0, window=H)
    outs = _drive_signal(op, np.r_[np.zeros(100), np.full(400, 0.2)])
    first = next(k for k, o in enumerate(outs) if o["tripped"] == TRIPPED)
    assert (first + 1) * H == pytest.approx(1.0 + 2.0)  # the level rose at t = 1 s (the sample at 1 s)
    assert outs[-1]["trips"] == 1 and outs[-1]["command.landing"] == 10


def test_peak_hold_reads_an_oscillation_as_its_amplitude():
    """A sine of amplitude 0.15 m and period T1 trips (its level stays near 0.15 m); the same sine with a 0.5 s
    window does not (|y| falls below the trip level every half period)."""
    t = np.arange(0, 20, H)
    y = 0.15 * np.sin(2 * np.pi * t / P.T1)
    op = SwayOperation(P, [10], trip_level=0.1, hold_time=3.0, reset_level=0.05, reset_time=5.0)
    assert _drive_signal(op, y)[-1]["tripped"] == TRIPPED
    op = SwayOperation(P, [10], trip_level=0.1, hold_time=3.0, reset_level=0.05, reset_time=5.0, window=0.5)
    assert _drive_signal(op, y)[-1]["tripped"] == NORMAL


def test_nearest_safe_landing_to_where_the_car_stops():
    op = SwayOperation(P, [6, 20, 36], trip_level=0.1, hold_time=0.0, reset_level=0.05, reset_time=5.0)
    l = P.rope_length_at_landing
    assert op.nearest_safe(l(1)) == 6 and op.nearest_safe(l(27)) == 20 and op.nearest_safe(l(50)) == 36
    assert op.nearest_safe(l(28)) == 20  # 28 is 8 from 20 and 8 from 36: the lower
    out = _drive_signal(op, [0.2], l_stop=l(30))[-1]
    assert out["command.landing"] == 36 and out["command.l"] == pytest.approx(l(36))


def test_reset_after_the_level_stays_below_for_the_reset_time():
    """Tripped, the level must stay below reset_level for reset_time (a rise above it restarts the clock); then
    the command is withdrawn, and a new sway trips again."""
    op = SwayOperation(P, [10], trip_level=0.1, hold_time=0.5, reset_level=0.05, reset_time=3.0, window=H)
    y = np.r_[np.full(100, 0.2), np.zeros(200), [0.07] * 5, np.zeros(299), np.zeros(2), np.full(100, 0.2)]
    outs = _drive_signal(op, y)
    state = np.array([o["tripped"] for o in outs])
    reset = int(np.flatnonzero(np.diff(state) < 0)[0]) + 1
    # the last sample above reset_level is at index 304 (t = 3.04 s): 3 s below from 3.05 s, reset at 6.05 s
    assert (reset + 1) * H == pytest.approx(3.05 + 3.0, abs=H / 2)
    assert outs[reset]["command.l"] == 0.0 and outs[reset]["command.landing"] == 0
    assert outs[-1]["tripped"] == TRIPPED and outs[-1]["trips"] == 2


@pytest.mark.parametrize("kw, match", [
    (dict(trip_level=0.0), "trip_level"), (dict(trip_level=-1.0), "trip_level"),
    (dict(reset_level=0.2, trip_level=0.1), "reset_level = 0.2 m must not exceed trip_level"),
    (dict(hold_time=-1.0), "hold_time"), (dict(sensor="wind"), "sensor"),
    (dict(window=0.0), "window"),
])
def test_bad_operation_parameters_are_named(kw, match):
    with pytest.raises(ParameterError, match=match):
        SwayOperation(P, [10], **kw)


def test_an_empty_safe_landing_table_is_refused():
    with pytest.raises(ParameterError, match="safe-landing table is empty"):
        SwayOperation(P, [])
    with pytest.raises(ParameterError, match="empty for T1 = 4 s"):
        safe_landings(P, max_score=0.01)
    with pytest.raises(ParameterError, match="not a landing"):
        SwayOperation(P, [0, 10])


def test_the_operation_parks_only_with_a_margin_below_the_safe_limit():
    """The rule of issue 17 part 4: the operation's targets score <= 0.3 (DEFAULT_PARK_SCORE), a margin of 0.2
    below the map's 0.5; from landing 1 it picks 13 (0.29), not 6 (0.48, the nearest below 0.5)."""
    from elevator_sway.resonance import safe_parking

    scores = {r["landing"]: r["score"] for r in safe_parking(P)}
    park = safe_landings(P, max_score=DEFAULT_PARK_SCORE)
    assert park == sorted(k for k, s in scores.items() if s <= 0.3) == list(range(13, 28))
    op = SwayOperation(P, park, trip_level=0.1, hold_time=0.0, reset_level=0.05, reset_time=5.0)
    assert op.target(P.rope_length_at_landing(1)) == 13 and scores[13] <= 0.3 < scores[6] <= 0.5
    wide = SwayOperation(P, safe_landings(P), trip_level=0.1, hold_time=0.0, reset_level=0.05, reset_time=5.0)
    assert wide.target(P.rope_length_at_landing(1)) == 6  # the threshold is a parameter (max_score)
    # in flight (l_brake before l_stop): the nearest ahead of the brake point, not the nearest to the run's end
    l = P.rope_length_at_landing
    assert op.target(l(1), l(40)) == 27 and op.target(l(55), l(20)) == 20 and op.target(l(1), l(10)) == 13


def test_safe_landings_are_the_calm_ones_of_the_resonance_map():
    from elevator_sway.resonance import safe_parking

    safe = safe_landings(P)
    scores = {r["landing"]: r["score"] for r in safe_parking(P)}
    assert safe == sorted(k for k, s in scores.items() if s <= 0.5) and 1 not in safe


def test_the_drive_takes_a_command_once_at_rest():
    """A command behind the brake point during a run waits for its end; before the run it cancels it; the run
    it starts reaches the target with the seven-stage rules and stops; a withdrawn command leaves the car there."""
    l1, l51, l20 = (P.rope_length_at_landing(k) for k in (1, 51, 20))
    d = DriveComponent(l1, 150.0, 36.0, 5.0, 1.0, "up", 5.0)
    t, outs = 0.0, []
    for k in range(9000):
        t = k * H
        outs.append(d.step(t, H, l20 if k >= 3000 else 0.0))  # (at 30 s landing 20 is behind the brake point)
    ls = np.array([o["l"] for o in outs])
    assert ls[4099] == pytest.approx(l51)            # the run went on to landing 51 (t = 41 s)
    assert len(d.history) == 2 and d.history[1][0] == pytest.approx(41.0)
    assert ls[-1] == pytest.approx(l20, abs=1e-9) and outs[-1]["v"] == 0.0 and outs[-1]["l_stop"] == l20
    v = np.array([o["v"] for o in outs])
    assert v.max() <= 5.0 + 1e-12 and np.abs(np.array([o["a"] for o in outs])).max() <= 1.0 + 1e-12
    # before its run: the command replaces it
    d = DriveComponent(l1, 150.0, 36.0, 5.0, 1.0, "up", 5.0)
    for k in range(3000):
        d.step(k * H, H, l20 if k < 1000 else 0.0)
    assert d.outputs["l"] == pytest.approx(l20) and d.history[1][0] == 0.0
    with pytest.raises(ValueError, match="command.l"):
        d.step(30.0, H, -1.0)


def test_operated_quake_experiment_stops_the_car_in_flight_at_the_nearest_safe_landing_ahead():
    """quake-down-5-operated: the operation trips during the down run; the car, which cannot reverse, is stopped
    in flight at the nearest landing ahead of its brake point that scores <= 0.3 (computed here from the
    resonance map itself), within the run's own limits (v_max, a_max, jerk) and without reversing; the plain
    experiment has the same sway and runs on to landing 1."""
    from elevator_sway.resonance import safe_parking

    plain = es.experiment("quake-down-5", duration=60.0)
    oper = es.experiment("quake-down-5-operated", duration=60.0)
    t = np.arange(0, 60.0, 0.01)
    assert_array_equal(plain.sway.evaluate(t)[0], oper.sway.evaluate(t)[0])
    log = oper.drive.log
    k = int(np.argmax(log[:, 2] > 0))
    t_trip = oper.drive.t[k]
    assert 5.0 < t_trip < 41.0
    # the rule, independently: the brake point of the plain run at the trip (the end of its own deceleration,
    # begun then: the distance it covers from the start of stage 5 to the stop), then the first calm landing
    run = plain.drive
    t_dec = run.t_start + run.t_total - (2 * run.times.t_j + run.times.t_a)
    decel = run.l_end - run.evaluate(t_dec)[0][0]
    brake = run.evaluate(t_trip - 0.01)[0][0] + decel  # (the operation reads the drive at the step's start)
    calm = sorted(r["landing"] for r in safe_parking(P) if r["score"] <= 0.3)
    ahead = [n for n in calm if P.rope_length_at_landing(n) >= brake - 1e-9]  # down: the rope lengthens
    assert log[k, 1] == max(ahead) == 27
    l, v, a, j = oper.drive.evaluate(t)
    assert l[-1] == pytest.approx(P.rope_length_at_landing(27), abs=1e-9) and v[-1] == 0.0
    stopped = t[np.flatnonzero(v)[-1]]
    assert stopped < 41.0 - 10.0  # it did not run on to landing 1 (41 s) and come back
    assert v.min() >= 0.0 and v.max() <= 5.0 + 1e-12  # never reversed, never faster than the run
    jp = np.abs(plain.drive.evaluate(t)[3]).max()
    assert np.abs(a).max() <= 1.0 + 1e-12 and np.abs(j).max() <= jp * (1 + 1e-9)
    assert plain.drive.evaluate(59.0)[0][0] == pytest.approx(P.rope_length_at_landing(1))
    # up to the trip both drives are the same run
    tt = t[t < t_trip]
    for x, y in zip(plain.drive.evaluate(tt), oper.drive.evaluate(tt)):
        np.testing.assert_allclose(x, y, rtol=0, atol=1e-9)


def test_the_drive_replans_in_flight_by_its_cruise():
    """A command at or beyond l_brake in the direction of travel stops the car there (or runs it on) with the
    run's own acceleration, deceleration and jerk; l_brake is the stop of a deceleration begun now; a target
    behind it waits for the end of the run."""
    l1, l51, l30, l20 = (P.rope_length_at_landing(k) for k in (1, 51, 30, 20))
    plain = es.Profile(l1, 150.0, 36.0, 5.0, 1.0, "up", 5.0)
    t_dec = plain.t_start + plain.t_total - (2 * plain.times.t_j + plain.times.t_a)
    decel = plain.evaluate(t_dec)[0][0] - plain.l_end  # up: the rope shortens by this while it stops
    d = DriveComponent(l1, 150.0, 36.0, 5.0, 1.0, "up", 5.0)
    outs = [d.step(k * H, H, l30 if k >= 1200 else 0.0) for k in range(6000)]
    # at 11.99 s the car cruises: it could stop `decel` beyond where it is
    assert outs[1198]["l_brake"] == pytest.approx(outs[1198]["l"] - decel, abs=1e-9)
    assert l30 <= outs[1199]["l_brake"]  # (landing 30 is ahead of it)
    l, v, a, j = (np.array([o[c] for o in outs]) for c in ("l", "v", "a", "jerk"))
    assert l[-1] == pytest.approx(l30, abs=1e-9) and v[-1] == 0.0 and len(d.history) == 2
    assert v.max() <= 0.0 and v.min() >= -5.0 - 1e-12 and np.abs(a).max() <= 1.0 + 1e-12
    jp = np.abs(plain.evaluate(np.arange(6000) * H)[3]).max()
    assert np.abs(j).max() <= jp * (1 + 1e-9)
    assert np.abs(np.diff(l)).max() <= 5.0 * H + 1e-12  # no jump at the re-plan
    # the cruise shortened by the distance not travelled: the stop comes (150 m - (l1 - l30)) / 5 m/s earlier
    stop = (np.flatnonzero(v)[-1] + 1) * H
    assert stop == pytest.approx(41.0 - (150.0 - (l1 - l30)) / 5.0, abs=H)
    # behind the brake point: the run goes on to landing 51, then to the target
    d = DriveComponent(l1, 150.0, 36.0, 5.0, 1.0, "up", 5.0)
    for k in range(9000):
        out = d.step(k * H, H, l20 if k >= 3000 else 0.0)
    assert [round(h[0], 6) for h in d.history] == [0.0, 41.0] and out["l"] == pytest.approx(l20, abs=1e-9)
    # beyond the end of the run: it runs on at its cruise speed and stops there
    l55 = P.rope_length_at_landing(55)
    d = DriveComponent(l1, 150.0, 36.0, 5.0, 1.0, "up", 5.0)
    vs = [d.step(k * H, H, l55 if k >= 1500 else 0.0)["v"] for k in range(6000)]
    assert d.outputs["l"] == pytest.approx(l55, abs=1e-9) and len(d.history) == 2 and max(vs) <= 0.0


def test_quake_settings_are_checked():
    with pytest.raises(ParameterError, match="seed"):
        es.experiment("quake-down-5", seed=1.5)
    with pytest.raises(ParameterError, match="pga"):
        es.experiment("quake-down-5", pga=0.0)
    with pytest.raises(ParameterError, match="do not apply"):
        es.experiment("up-5", seed=3)


@pytest.mark.parametrize("sensor, trip, reset", [("displacement", 0.1, 0.05), ("acceleration", 0.4, 0.2)])
def test_library_and_fmus_identical_for_the_operated_drive(fmu_dir, sensor, trip, reset):
    """BuildingSway (modal, ground.a held per 0.01 s), SwayOperation and ElevatorDrive as FMUs, connected as the
    master connects them (every input the others' output at the step's start): the drive's l and the command at
    every communication point are the library's OperatedDrive's, bit for bit."""
    from elevator_sway.building import ModalSway
    from elevator_sway.experiments import QUAKE_OPERATION
    from elevator_sway.fmu.master import FMUInstance
    from elevator_sway.ground_motion import synthetic_ground_motion

    T, h = 40.0, 0.01
    rec = synthetic_ground_motion(T, h, T_g=4.0, seed=5, pga=0.4)
    sway = ModalSway.from_parameters(P, rec)
    l1 = P.rope_length_at_landing(1)
    kw = dict(QUAKE_OPERATION, sensor=sensor, trip_level=trip, reset_level=reset)
    op = SwayOperation(P, safe_landings(P, max_score=DEFAULT_PARK_SCORE), **kw)
    lib = OperatedDrive(DriveComponent(l1 - 150.0, 150.0, 36.0, 5.0, 1.0, "down", 5.0), op, sway, T, h)
    assert lib.log[:, 2].max() == 1  # it trips
    with FMUInstance(fmu_dir / "BuildingSway.fmu", "b") as b, FMUInstance(fmu_dir / "ElevatorDrive.fmu", "d") as d, \
            FMUInstance(fmu_dir / "SwayOperation.fmu", "o") as o:
        b.initialise(0.0, {"excitation": 2})
        d.initialise(0.0, {"parked": False, "l_start": l1 - 150.0, "direction": -1, "t_start": 5.0})
        o.initialise(0.0, {"sensor": 1 if sensor == "displacement" else 2, "trip_level": trip, "hold_time": 2.0,
                           "reset_level": reset, "reset_time": 30.0})
        read_b, read_o = b.reader(("y_roof", "a_roof")), o.reader(("command.l",))
        read_d = d.reader(("l", "l_stop", "l_brake"))
        set_b, set_d = b.writer(("ground.a",)), d.writer(("command.l",))
        set_o = o.writer(("y_roof", "a_roof", "l_stop", "l_brake"))
        ls, commands = [read_d()[0]], [read_o()[0]]
        for k in range(int(round(T / h))):
            t = k * h
            yb, (_, l_stop, l_brake), (command,) = read_b(), read_d(), read_o()
            set_b([rec.a[k]])
            set_o([yb[0], yb[1], l_stop, l_brake])
            set_d([command])
            for inst in (b, d, o):
                inst.do_step(t, h)
            ls.append(read_d()[0])
            commands.append(read_o()[0])
    assert_array_equal(commands, lib.log[:, 0])
    n = int(round(T / h))
    at = np.r_[0.0, np.arange(n) * h + h]  # the drive's own time after each step: t + h
    assert_array_equal(ls, lib.evaluate(at)[0])


def test_ecos_runs_the_four_fmu_ssp_and_the_operation_moves_the_car(built, tmp_path):
    """ElevatorInBuildingOperated.ssp in Ecos (an independent C++ master): the default experiment's sine trips the
    operation (0.05 m for 2 s), which sends the parked car from landing 1 to landing 13 through the drive."""
    pytest.importorskip("ecospy")
    import zipfile

    from elevator_sway.fmu.ecos import run_ecos
    from elevator_sway.fmu.ssp import OPERATED_CONNECTIONS

    ssp = built / "ssp" / "ElevatorInBuildingOperated.ssp"
    with zipfile.ZipFile(ssp) as z:
        assert sum(n.endswith(".fmu") for n in z.namelist()) == 4
        ssd = z.read("SystemStructure.ssd").decode()
    for a, out, b, inp, _ in OPERATED_CONNECTIONS:
        assert f'startElement="{a}" startConnector="{out}" endElement="{b}" endConnector="{inp}"' in ssd
    res = run_ecos(ssp, "stationary-bottom-operated", 22.0, 0.01, tmp_path,
                   columns=[("drive", "l"), ("operation", "command.landing"), ("operation", "tripped"),
                            ("elevator", "drive.l")])
    tripped = res["operation::tripped"] > 0
    assert tripped.any() and 2.0 < res["time"][np.argmax(tripped)] < 4.0
    assert res["operation::command.landing"][-1] == 13  # the nearest scoring <= 0.3 (DEFAULT_PARK_SCORE)
    assert res["drive::l"][0] == pytest.approx(P.rope_length_at_landing(1))
    assert res["drive::l"][-1] == pytest.approx(P.rope_length_at_landing(13), abs=1e-5)
    assert res["elevator::drive.l"][-1] == pytest.approx(P.rope_length_at_landing(13), abs=1e-5)


def test_sweep_cases_over_seeds_and_files_have_clearance_and_trip_measures(tmp_path):
    """A sweep case of a quake experiment per synthetic seed or motion file: its row has the rope's peak, the
    clearance exceedances and (operated) the trip; a file counts in the cache key by its content."""
    from elevator_sway import sweep

    rows = [sweep.run_case({"experiment": "quake-down-5-operated", "seed": seed, "duration": 25.0,
                            "n_rope_segments": 40, "clearance": 0.05}) for seed in (17, 18)]
    for row in rows:
        assert row["error"] == "", row["error"]
        for key in ("rope_y_max_peak", "rope_x_at_max", "clearance_exceedances", "clearance_exceed_time",
                    "trips", "trip_time", "trip_landing"):
            assert key in row, key
        assert row["clearance"] == 0.05 and row["rope_y_max_peak"] > 0
    assert rows[0]["rope_y_max_peak"] != rows[1]["rope_y_max_peak"]  # another seed, another motion
    rec = tmp_path / "rec.csv"
    t = np.arange(0, 20.001, 0.01)
    rec.write_text("time,a\n" + "\n".join(f"{a:.2f},{0.3 * math.sin(2 * math.pi * a / 4):.6f}" for a in t) + "\n")
    case = {"experiment": "quake-down-5", "ground_csv": str(rec), "duration": 10.0, "n_rope_segments": 40}
    row = sweep.run_case(case)
    assert row["error"] == "" and "trips" not in row and row["rope_y_max_peak"] > 0
    key = sweep.case_key(case, "v")
    rec.write_text(rec.read_text().replace("0.000000", "0.000001", 1))
    assert sweep.case_key(case, "v") != key


@pytest.mark.parametrize("values, match", [
    ({"reset_level": 0.2, "trip_level": 0.1}, "must not exceed trip_level"),
    ({"max_score": 0.01}, "safe-landing table is empty for T1"),
    ({"trip_level": 0.0}, "trip_level"),
])
def test_the_sway_operation_fmu_refuses_bad_parameters_with_a_message(fmu_dir, values, match):
    from elevator_sway.fmu.master import CosimError, FMUInstance

    with FMUInstance(fmu_dir / "SwayOperation.fmu", "o") as o:
        with pytest.raises(CosimError, match=match):
            o.initialise(0.0, values)
