"""The Python API (simulate.py, experiments.py, measures.py): Result, custom Scenarios, settings, errors, measures, docs."""
from __future__ import annotations

import inspect
import math

import numpy as np
import pytest

import elevator_sway as es
from elevator_sway import elementary, measures

SHOES = ("UL", "UR", "LL", "LR")
CONTRACT_COLUMNS = (["time", "rope.y_mid", "car.y", "car.theta", "car.a_y"] + [f"shoe.F_{s}" for s in SHOES]
                    + [f"plate.P_{s}" for s in SHOES] + [f"plate.gap_{s}" for s in SHOES] + ["drive.l", "drive.v"])
CONTRACT_OUTPUTS = [c for c in CONTRACT_COLUMNS if c not in ("time", "drive.l", "drive.v")]


@pytest.fixture(scope="module")
def bottom():
    return es.simulate("stationary-bottom", duration=2)


# --- Result --------------------------------------------------------------------------------------------------


def test_result_columns_units_and_indexing(bottom):
    """result[name] is the named column; .time, .columns and .units (one per column, SI) line up with .data."""
    res = bottom
    assert res.columns[:len(CONTRACT_COLUMNS)] == CONTRACT_COLUMNS
    assert len(res.units) == len(res.columns) == res.data.shape[1]
    units = dict(zip(res.columns, res.units))
    assert (units["time"], units["rope.y_mid"], units["car.theta"], units["car.a_y"]) == ("s", "m", "rad", "m/s2")
    assert units["shoe.F_UL"] == units["plate.P_LR"] == "N"
    assert units["plate.gap_UL"] == units["drive.l"] == "m" and units["drive.v"] == "m/s"
    np.testing.assert_array_equal(res["rope.y_mid"], res.data[:, res.columns.index("rope.y_mid")])
    np.testing.assert_array_equal(res.time, res.data[:, 0])
    assert res.time[-1] == pytest.approx(2.0, abs=1e-12)
    with pytest.raises(KeyError, match="no.such"):
        res["no.such"]


def test_result_peaks_cover_every_contract_output(bottom):
    """peaks() has a key for each contract output: max |.| of motions, max of forces, min of gaps."""
    pk = bottom.peaks()
    assert set(CONTRACT_OUTPUTS) <= set(pk)
    assert pk["rope.y_mid"] == np.abs(bottom["rope.y_mid"]).max() > 0.05
    assert pk["car.a_y"] == np.abs(bottom["car.a_y"]).max()
    for s in SHOES:
        assert pk[f"shoe.F_{s}"] == bottom[f"shoe.F_{s}"].max() > 0
        assert pk[f"plate.gap_{s}"] == bottom[f"plate.gap_{s}"].min()


def test_result_step_and_speed(bottom):
    """dt <= dt_max (the stability bound), the automatic dt divides the output interval, real_time_factor > 0."""
    res = bottom
    assert 0 < res.dt <= res.dt_max
    assert math.isfinite(res.dt_max)
    assert isinstance(res.dt_limiter, str) and res.dt_limiter
    k = res.params.output_interval / res.dt
    assert k == pytest.approx(round(k), abs=1e-9)
    assert res.real_time_factor > 0
    assert res.wall_time > 0


def test_result_to_dataframe(bottom):
    """to_dataframe() has the same columns, in order, and the same values."""
    pytest.importorskip("pandas")
    df = bottom.to_dataframe()
    assert list(df.columns) == bottom.columns
    np.testing.assert_array_equal(df.to_numpy(), bottom.data)
    np.testing.assert_array_equal(df["shoe.F_LR"].to_numpy(), bottom["shoe.F_LR"])


# --- custom scenarios ----------------------------------------------------------------------------------------


@pytest.mark.parametrize("with_velocity", [False, True])
def test_tabulated_sine_sway_reproduces_stationary_middle(with_velocity):
    """A TabulatedSway of the paper's sine (1 ms samples) on a ParkedDrive at landing 28 = stationary-middle."""
    D = 3.0
    p = es.Parameters()
    ref = es.simulate("stationary-middle", duration=D)
    t = np.arange(0.0, D + 0.5, 0.001)
    w = 2 * np.pi / p.T1
    sway = es.TabulatedSway(t, p.A_roof * np.sin(w * t), p.A_roof * w * np.cos(w * t) if with_velocity else None)
    scenario = es.Scenario(sway=sway, drive=es.ParkedDrive(p.rope_length_at_landing(28)), duration=D)
    res = es.simulate(scenario, p)
    assert res.data.shape == ref.data.shape
    pk = ref.peaks()
    assert pk["rope.y_mid"] > 0.05
    assert np.abs(res["rope.y_mid"] - ref["rope.y_mid"]).max() < 1e-3 * pk["rope.y_mid"]
    assert np.abs(res["car.y"] - ref["car.y"]).max() < 1e-3 * pk["car.y"]
    for s in SHOES:  # impacts happen here (plate contact), so the forces get a looser band
        assert np.abs(res[f"shoe.F_{s}"] - ref[f"shoe.F_{s}"]).max() < 1e-2 * pk[f"shoe.F_{s}"], s


def _up5_profile(p: es.Parameters) -> es.Profile:
    """Table 2 case 5 up, from the bottom landing, after 5 s at rest (the up-5 experiment, built by hand)."""
    return es.Profile(p.rope_length_at_landing(1), 150.0, 36.0, 5.0, 1.0, "up", t_start=5.0)


def test_tabulated_drive_reproduces_up5():
    """A TabulatedDrive through 10 ms samples of Profile(...) reproduces the up-5 experiment over its first 10 s."""
    p = es.Parameters()
    profile = _up5_profile(p)
    t = np.arange(0.0, 46.0 + 1e-9, 0.01)
    drive = es.TabulatedDrive(t, profile.evaluate(t)[0])
    res = es.simulate(es.Scenario(es.SineSway(p.A_roof, p.T1), drive, 10.0), p)
    ref = es.simulate("up-5", duration=10)
    assert res.data.shape == ref.data.shape
    assert ref["drive.l"][-1] < 160.0  # the car has moved 10 m: the drive matters
    np.testing.assert_allclose(res["drive.l"], ref["drive.l"], atol=1e-6)
    np.testing.assert_allclose(res["drive.v"], ref["drive.v"], atol=1e-4)
    pk = ref.peaks()
    for name in ("rope.y_mid", "car.y", "car.theta"):
        assert np.abs(res[name] - ref[name]).max() < 1e-3 * pk[name], name
    for s in SHOES:
        assert np.abs(res[f"shoe.F_{s}"] - ref[f"shoe.F_{s}"]).max() < 1e-2 * pk[f"shoe.F_{s}"], s


def test_tabulated_drive_from_coarse_samples_inside_the_hoistway_runs():
    """Samples every 0.1 s (a plausible recorder rate), all within [l_min, l_max], must be accepted."""
    p = es.Parameters()
    t = np.arange(0.0, 46.0 + 1e-9, 0.1)
    l = _up5_profile(p).evaluate(t)[0]
    assert l.max() <= p.rope_length_max and l.min() >= p.rope_length_min
    res = es.simulate(es.Scenario(es.SineSway(p.A_roof, p.T1), es.TabulatedDrive(t, l), 46.0), p, duration=6.0)
    assert res.time[-1] == pytest.approx(6.0)


def _ramped(value: float, t_ramp: float = 2.0):
    return lambda t: value * np.where(t < t_ramp, 0.5 * (1 - np.cos(np.pi * np.asarray(t) / t_ramp)), 1.0)


def test_actuator_force_and_moment_move_the_car():
    """A slowly applied actuator force F shifts car.y by about F / (4 k_e); a moment M turns it by about M / (4 k_e h^2)."""
    p = es.Parameters(A_roof=0.0)
    drive = es.ParkedDrive(p.rope_length_at_landing(28))
    sway = es.SineSway(0.0, p.T1)
    F0, M0 = 200.0, 500.0
    zero = _ramped(0.0)
    quiet = es.simulate(es.Scenario(sway, drive, 4.0), p)
    assert np.abs(quiet["car.y"]).max() < 1e-12  # nothing moves without sway or actuator
    runs = {}
    for label, act in (("+F", lambda t: (_ramped(F0)(t), zero(t))), ("-F", lambda t: (_ramped(-F0)(t), zero(t))),
                       ("M", lambda t: (zero(t), _ramped(M0)(t)))):
        res = es.simulate(es.Scenario(sway, drive, 4.0, actuator=act), p)
        late = res.time >= 3.0
        runs[label] = (res["car.y"][late].mean(), res["car.theta"][late].mean())
    y_static = F0 / (4 * p.k_e)
    assert runs["+F"][0] > 0
    assert runs["+F"][0] / y_static == pytest.approx(1.0, abs=0.3)
    assert runs["-F"][0] == pytest.approx(-runs["+F"][0], rel=1e-6)  # linear range: no lift-off at 1.4 mm
    theta_static = M0 / (4 * p.k_e * p.h_T**2)
    assert runs["M"][1] > 0
    assert runs["M"][1] / theta_static == pytest.approx(1.0, abs=0.3)


def test_simulate_duration_overrides_a_scenario():
    """simulate(scenario, duration=D) runs D seconds of a Scenario built with another duration."""
    p = es.Parameters()
    scenario = es.Scenario(es.SineSway(p.A_roof, p.T1), es.ParkedDrive(p.rope_length_at_landing(1)), 100.0)
    res = es.simulate(scenario, p, duration=0.5)
    assert res.time[-1] == pytest.approx(0.5, abs=1e-12)
    assert scenario.duration == 100.0  # the caller's scenario is left alone


class _MySine:
    """A user's own sway: nothing but what elevator_sway.experiments.Sway names."""

    def __init__(self, amplitude: float, period: float) -> None:
        self.amplitude, self.w = amplitude, 2 * math.pi / period

    def evaluate(self, t):
        # the built-in SineSway's sine (elevator_sway.elementary): with numpy's, last bits differ and the contacts
        # amplify them (7e-11 relative over this run), which is not what this test is about
        t = np.asarray(t, dtype=float)
        s, c = elementary.sincos_array((self.w * t).ravel())
        return self.amplitude * s.reshape(t.shape), self.amplitude * self.w * c.reshape(t.shape)


class _MyParked:
    """A user's own drive: nothing but what elevator_sway.experiments.Drive names."""

    def __init__(self, l: float) -> None:
        self.l_start = self.l_end = l

    def evaluate(self, t):
        t = np.asarray(t, dtype=float)
        return np.full(t.shape, self.l_start), np.zeros(t.shape), np.zeros(t.shape), np.zeros(t.shape)


def test_any_object_with_what_the_protocols_name_drives_a_scenario():
    """Duck-typed sway and drive classes (the Sway and Drive protocols) give the built-in classes' run exactly."""
    from elevator_sway.experiments import Drive, Sway

    p = es.Parameters()
    l = p.rope_length_at_landing(28)
    assert isinstance(_MySine(p.A_roof, p.T1), Sway) and isinstance(_MyParked(l), Drive)
    ref = es.simulate(es.Scenario(es.SineSway(p.A_roof, p.T1), es.ParkedDrive(l), 1.0), p, progress=False)
    own = es.simulate(es.Scenario(_MySine(p.A_roof, p.T1), _MyParked(l), 1.0), p, progress=False)
    np.testing.assert_array_equal(own.data, ref.data)  # the same sine and drive: the same bits
    assert np.abs(ref["rope.y_mid"]).max() > 0  # the sway moved something


def test_a_scenario_refuses_a_sway_or_drive_that_lacks_what_it_needs():
    """A drive without l_start/l_end, or a function given as the sway, is refused naming the role and the need."""
    class NoEnds:
        def evaluate(self, t):
            return _MyParked(100.0).evaluate(t)

    with pytest.raises(TypeError, match=r"Scenario drive: NoEnds lacks .*l_start, l_end"):
        es.Scenario(es.SineSway(0.1, 4.0), NoEnds(), 1.0)
    with pytest.raises(TypeError, match=r"Scenario sway: function lacks .*evaluate\(t\)"):
        es.Scenario(lambda t: (t, t), es.ParkedDrive(100.0), 1.0)


# --- scenario settings ---------------------------------------------------------------------------------------


def test_settings_override_by_keyword_equals_the_table2_case():
    """up-5 with case 4's v_max, a_max and t_total is exactly table2-4-up (same data array and profile)."""
    a = es.simulate("up-5", v_max=4.0, a_max=0.9, t_total=43.0, duration=2)
    b = es.simulate("table2-4-up", duration=2)
    np.testing.assert_array_equal(a.data, b.data)
    # the car rests 5 s first, so the 2 s above do not see the drive: check the profile, then run it with t_rest=0
    assert (a.scenario.drive.v_max, a.scenario.drive.a_max, a.scenario.drive.t_total) == (4.0, 0.9, 43.0)
    assert a.scenario.drive.times == b.scenario.drive.times != es.experiment("up-5").drive.times
    moving = es.simulate("up-5", v_max=4.0, a_max=0.9, t_total=43.0, t_rest=0, duration=2)
    np.testing.assert_array_equal(moving.data, es.simulate("table2-4-up", t_rest=0, duration=2).data)
    case5 = es.simulate("up-5", t_rest=0, duration=2)
    assert np.ptp(case5["drive.l"]) > 0.1
    assert not np.array_equal(moving["drive.l"], case5["drive.l"])  # the override did change the run


def test_settings_only_for_named_experiments():
    p = es.Parameters()
    scenario = es.Scenario(es.SineSway(p.A_roof, p.T1), es.ParkedDrive(p.rope_length_at_landing(1)), 1.0)
    with pytest.raises(TypeError):
        es.simulate(scenario, landing=3)


def test_unknown_experiment_lists_the_names():
    with pytest.raises(KeyError) as info:
        es.experiment("no-such")
    msg = str(info.value)
    assert "no-such" in msg
    assert all(name in msg for name in es.experiment_names())


def test_bad_landing_names_landing():
    with pytest.raises(es.ParameterError, match="landing"):
        es.experiment("stationary-bottom", landing=999)


def test_non_numeric_landing_names_landing():
    with pytest.raises(es.ParameterError, match="landing"):
        es.experiment("stationary-bottom", landing="abc")


@pytest.mark.parametrize("t_total, v_max, stage", [(20.0, 5.0, "t_j"), (45.0, 5.0, "t_a"), (32.0, 10.0, "t_v")])
def test_impossible_profile_names_the_stage_time(t_total, v_max, stage):
    """A profile that cannot exist raises ProfileError naming the negative stage time (and only that one)."""
    with pytest.raises(es.ProfileError) as info:
        es.Profile(167.4, 150.0, t_total, v_max, 1.0)
    msg = str(info.value)
    assert f"stage time {stage}" in msg
    assert [s for s in ("t_j", "t_a", "t_v") if s in msg] == [stage]


def test_impossible_profile_through_the_experiment():
    """experiment('up-5', t_total=20) is refused with a ProfileError naming t_j (too short for 150 m at 5 m/s)."""
    with pytest.raises(es.ProfileError, match="t_j"):
        es.experiment("up-5", t_total=20.0)


# --- measures ------------------------------------------------------------------------------------------------


class FakeResult:
    """The smallest Result-like object the measures accept: columns by name and a scenario."""

    def __init__(self, t: np.ndarray, columns: dict[str, np.ndarray]) -> None:
        self._cols = {"time": t, **columns}
        self.scenario = es.Scenario(es.SineSway(0.0, 4.0), es.ParkedDrive(100.0), float(t[-1]))

    def __getitem__(self, name: str) -> np.ndarray:
        return self._cols[name]


def _impulses(t: np.ndarray, given: dict[str, np.ndarray] | None = None) -> dict[str, np.ndarray]:
    """All cumulative impulse columns shoe.J_* and plate.J_* [N.s]: zero unless given."""
    cols = {f"{kind}.J_{s}": np.zeros_like(t) for kind in ("shoe", "plate") for s in SHOES}
    cols.update(given or {})
    return cols


def test_impact_measures_keys_per_shoe(bottom):
    """impact_measures gives every measure for every shoe; without plate contact, zero impulse and no impact."""
    imp = measures.impact_measures(bottom)
    keys = ("plate.impulse_total_{}", "plate.impacts_{}", "plate.impulse_max_{}", "plate.P_lp_{}", "shoe.F_lp_{}")
    assert set(imp) == {k.format(s) for k in keys for s in SHOES}
    pk = bottom.peaks()
    for s in SHOES:
        assert pk[f"plate.P_{s}"] == 0.0
        assert imp[f"plate.impulse_total_{s}"] == 0.0 and imp[f"plate.impacts_{s}"] == 0.0
        # a smooth roller force: the 20 Hz low-pass keeps its peak
        assert imp[f"shoe.F_lp_{s}"] == pytest.approx(pk[f"shoe.F_{s}"], rel=0.02)


def test_impact_measures_count_episodes():
    """Two plate contact episodes of 0.3 and 0.5 N.s on UL: 2 impacts, largest 0.5, total 0.8; others none."""
    t = np.arange(0.0, 4.0 + 1e-9, 0.005)
    dJ = np.zeros(t.size - 1)
    dJ[100:104] = 0.3 / 4  # 20 ms of contact
    dJ[500:510] = 0.5 / 10
    J_UL = np.concatenate([[0.0], np.cumsum(dJ)])
    res = FakeResult(t, _impulses(t, {"plate.J_UL": J_UL, "shoe.J_UR": 120.0 * t}))
    imp = measures.impact_measures(res)
    assert imp["plate.impacts_UL"] == 2
    assert imp["plate.impulse_max_UL"] == pytest.approx(0.5)
    assert imp["plate.impulse_total_UL"] == pytest.approx(0.8)
    assert imp["plate.impacts_UR"] == 0 and imp["plate.impulse_total_LR"] == 0.0
    assert imp["shoe.F_lp_UR"] == pytest.approx(120.0, rel=1e-6)  # a constant force passes the low-pass


def test_steady_force_amplitude_of_a_sine():
    """A shoe force f0 + A sin(2 pi f t), given as its impulse, has steady amplitude A (parked: last half of the run)."""
    t = np.arange(0.0, 20.0 + 1e-9, 0.005)
    A, f, f0 = 37.0, 1.0, 120.0
    w = 2 * np.pi * f
    J = f0 * t + A / w * (1 - np.cos(w * t))
    res = FakeResult(t, _impulses(t, {"shoe.J_UL": J}))
    assert measures.steady_window(res) == (10.0, 20.0)
    assert measures.steady_force_amplitude(res, "UL") == pytest.approx(A, rel=1e-3)
    assert measures.steady_force_amplitude(res, "UL", window=(2.0, 6.0)) == pytest.approx(A, rel=1e-3)
    assert measures.steady_force_amplitude(res, "UR") == 0.0


def test_low_passed_removes_60_hz():
    """The 20 Hz low-pass keeps a 2 Hz force component and removes a 60 Hz one (amplitude ratio < 1 %)."""
    t = np.arange(0.0, 6.0 + 1e-9, 0.005)
    a2, a60 = 50.0, 30.0
    w2, w60 = 2 * np.pi * 2.0, 2 * np.pi * 60.0
    J = a2 / w2 * (1 - np.cos(w2 * t)) + a60 / w60 * (1 - np.cos(w60 * t))
    tm, F = measures.low_passed(FakeResult(t, _impulses(t, {"shoe.J_LL": J})), "shoe.J_LL")
    inner = (tm > 1.0) & (tm < 5.0)  # away from the filter's end effects; whole periods of both

    def amplitude(w):
        return 2 * np.hypot(np.mean(F[inner] * np.sin(w * tm[inner])), np.mean(F[inner] * np.cos(w * tm[inner])))

    assert amplitude(w2) == pytest.approx(a2, rel=0.01)
    assert amplitude(w60) < 0.01 * a60
    with pytest.raises(ValueError, match="Nyquist"):
        measures.low_passed(FakeResult(t, _impulses(t)), "shoe.J_LL", cutoff=150.0)


# --- documentation -------------------------------------------------------------------------------------------


def test_every_parameter_has_unit_and_description():
    rows = es.parameter_table()
    assert [r["name"] for r in rows] == es.Parameters.names()
    undocumented = [r["name"] for r in rows if not str(r["unit"]).strip() or len(str(r["description"]).strip()) < 5]
    assert undocumented == []


def test_every_public_function_and_class_has_a_docstring():
    missing = []
    for name in es.__all__:
        obj = getattr(es, name)
        if not (inspect.isfunction(obj) or inspect.isclass(obj)):
            continue
        doc = inspect.getdoc(obj) or ""
        autogenerated = inspect.isclass(obj) and doc.startswith(f"{obj.__name__}(")  # dataclass default
        if len(doc.strip()) < 10 or autogenerated:
            missing.append(name)
    assert missing == []


def test_simulate_documents_every_argument():
    doc = inspect.getdoc(es.simulate)
    undocumented = [name for name in inspect.signature(es.simulate).parameters
                    if not any(line.strip().startswith(("**" + name, name + " :")) for line in doc.splitlines())]
    assert undocumented == []
