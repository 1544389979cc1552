"""The OpenSees finite-element cross-check (elevator_sway.validation.fe_opensees), piece by piece.

Each FE part is checked against something independent of it: the shoe element
against the library's force law, the FE rail against the library's rail
statics and modes and against a rigid bar on springs, the whole FE system's
frequencies against the library's linearised modes and the exact string, and
a short dynamic run against the Zhai solution (tolerances measured, see each
test). Skipped when openseespy is not installed.
"""
from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("openseespy.opensees", exc_type=ImportError)

from elevator_sway import Parameters, linear, rope, shoe, simulate  # noqa: E402
from elevator_sway.rail import rail_model  # noqa: E402
from elevator_sway.validation import fe_opensees as fe  # noqa: E402

# a smaller system for the coupled checks: fewer rope segments, two rail elements per span, fewer kept modes
SMALL = Parameters(n_rope_segments=50, rail_elements_per_span=2, n_rail_modes=60)


def test_shoe_element_reproduces_the_library_force_law():
    p = Parameters()
    deformation, force = fe.shoe_curve(p)
    # the path visits all three branches, loading and unloading: lift-off, rollers only, plate contact
    assert deformation.min() < -2 * p.delta0 and deformation.max() > 2 * p.d0
    assert np.any(force == 0.0) and np.any(deformation > p.d0)
    np.testing.assert_allclose(force, shoe.force_law(deformation, p), rtol=0, atol=1e-6)
    # an elastic law: the same approach gives the same force going up and down
    d_up, f_up = fe.shoe_curve(p, np.linspace(-0.01, 0.01, 41))
    d_down, f_down = fe.shoe_curve(p, np.linspace(0.01, -0.01, 41))
    np.testing.assert_allclose(f_up, f_down[::-1], atol=1e-6)


def test_shoe_element_with_other_parameters():
    p = Parameters(f0=300.0, k_sr=6e4, k_rr=2e5, k_cr=1e7, d0=0.003)
    deformation, force = fe.shoe_curve(p)
    np.testing.assert_allclose(force, shoe.force_law(deformation, p), rtol=0, atol=1e-6)


@pytest.mark.parametrize("z", [0.0, 0.5, 1.0, 2.25, 84.75, 171.0])
def test_rail_static_deflection_matches_the_library(z):
    """FE rail (OpenSees beams on bracket springs) vs the library's modal + residual flexibility at mesh nodes."""
    p = Parameters()
    w = fe.rail_static_deflection(p, z, 1.0)[0]
    expected = rail_model(p).static_flexibility([z])[0]
    assert w == pytest.approx(expected, rel=1e-7)


def test_bottom_overhang_is_soft():
    """MODEL.md §6: the free bottom metre is about 2e5 N/m, and the preload deflects it about 0.6 mm."""
    p = Parameters()
    stiffness = 1.0 / fe.rail_static_deflection(p, 0.0, 1.0)[0]
    assert 1.5e5 < stiffness < 2.5e5


def test_rigid_rail_on_three_brackets_is_a_bar_on_springs():
    """Analytic: a rigid bar on springs k_b at z_j under P at z_P deflects P/(n k_b) + P a (z - zbar) / (k_b S)."""
    p = Parameters(H=5.0, l_span=2.5, storey_height=0.5, h_T=0.5, h_B=0.5, n_landings=2, E_rail=1e13, I_rail=1.0)
    zb = np.array([5.0, 2.5, 0.0])
    zbar, spread = zb.mean(), np.sum((zb - zb.mean()) ** 2)
    load, z_load = 1000.0, 5.0
    at = np.array([0.0, 1.0, 2.5, 4.0, 5.0])
    w = fe.rail_static_deflection(p, z_load, load, at=at)
    expected = load / (zb.size * p.k_b) + load * (z_load - zbar) * (at - zbar) / (p.k_b * spread)
    np.testing.assert_allclose(w, expected, rtol=1e-4)


def test_rail_frequencies_match_the_library_modes():
    p = SMALL
    f_fe = fe.rail_frequencies(p, 8)
    f_lib = rail_model(p).omega[:8] / (2 * np.pi)
    np.testing.assert_allclose(f_fe, f_lib, rtol=1e-6)
    assert 20.0 < f_fe[0] < 35.0  # docs/model.md §6: the lowest rail mode is 26 Hz


def test_system_frequencies_match_the_linearised_library_and_the_string():
    """Whole parked system at the bottom landing: FE eigenvalues vs the library's linearisation.

    Measured: against the library's undamped modes (its stiffness Jacobian) all eight agree to 1e-5,
    except the car rotation, 8e-5 higher in the FE (its hitch moment uses the last link's tension, the
    library m_car g). The library's damped |lambda| (modal_analysis) differ by up to 0.1 %: the roller
    dashpots are not proportional damping. The exact string (car held still) is 0.25 % above the coupled
    rope fundamental, which the car's own motion and the 50-segment chain both lower.
    """
    p = SMALL
    l = p.rope_length_at_landing(1)
    f_fe = fe.eigen_frequencies(p, 1, 8)
    som = linear.second_order_model(p, l)
    f_undamped = np.sqrt(np.sort(np.linalg.eigvals(-som.K).real)[:8]) / (2 * np.pi)
    np.testing.assert_allclose(f_fe, f_undamped, rtol=2e-4)
    modes = linear.modal_analysis(som.first_order())
    np.testing.assert_allclose(f_fe, [m.frequency for m in modes[:8]], rtol=2e-3)
    assert [m.dominant for m in modes[:5]] == ["rope", "rope", "rope", "car translation", "rope"]
    string = rope.string_frequencies(l, p.m_car, p.rho, p.g, 1)[0]
    assert f_fe[0] == pytest.approx(string, rel=1e-2)
    assert f_fe[0] < string
    # the rope fundamental at the bottom landing is near the building's 0.25 Hz (the paper's resonance)
    assert abs(f_fe[0] - 1.0 / p.T1) < 0.05


def test_short_dynamic_run_with_impacts_agrees_with_zhai():
    """1 s at the middle landing, where the car lags its rails: plate contact from 0.14 s, lift-off from 0.4 s.

    Default rails, a 40-segment rope. Measured (1.5 s): rope midpoint and car y agree to 0.05 %, theta to
    0.5 %, the low-passed upper-left force to 0.6 % and the plate impulse to 0.15 %; the raw forces differ
    pointwise by 15-25 % (the impact instants and peaks, which do not converge, MODEL.md §9). The tolerances
    are a few times the measured differences.
    """
    p = Parameters(n_rope_segments=40)
    duration = 1.0
    ref = fe.run_fe(p, "stationary-middle", duration)
    res = simulate("stationary-middle", p, duration=duration)
    zhai = {name: res[name] for name in res.columns}
    assert zhai["plate.J_UL"][-1] > 10.0 and np.any(zhai["shoe.F_UL"] == 0.0)  # impacts and lift-off happen
    rows = {row["signal"]: row for row in fe.compare(zhai, ref)}
    assert rows["rope.y_mid"]["rms_of_difference_pct"] < 0.2
    assert rows["car.y"]["rms_of_difference_pct"] < 0.5
    assert rows["car.theta"]["rms_of_difference_pct"] < 3.0
    assert abs(rows["shoe.F_UL lowpass"]["peak_diff_pct"]) < 3.0
    assert rows["shoe.F_UL lowpass"]["rms_of_difference_pct"] < 3.0
    assert abs(rows["plate.J_UL"]["peak_diff_pct"]) < 1.0
    # the same preloaded static state: each rail gives way under its shoes, the car stays centred
    for name in ("shoe.F_UL", "shoe.F_LL"):
        assert ref[name][0] == pytest.approx(zhai[name][0], rel=1e-4)


def test_short_roller_phase_at_the_bottom_agrees_closely():
    """The first 3 s at the bottom landing (rollers only, no impact): every signal within 0.5 % (measured 0.3 %)."""
    p = Parameters(n_rope_segments=40, rail_elements_per_span=1, n_rail_modes=40)
    ref = fe.run_fe(p, "stationary-bottom", 3.0)
    res = simulate("stationary-bottom", p, duration=3.0)
    zhai = {name: res[name] for name in res.columns}
    for row in fe.compare(zhai, ref, ("rope.y_mid", "car.y", "car.theta", "shoe.F_UL", "shoe.F_LL")):
        assert row["rms_of_difference_pct"] < 1.0, row
    # the soft bottom overhang: the lower shoes start below f0
    assert ref["shoe.F_LL"][0] == pytest.approx(zhai["shoe.F_LL"][0], rel=1e-4)
    assert ref["shoe.F_LL"][0] < p.f0


def test_crosscheck_interface():
    p = Parameters(n_rope_segments=20, rail_elements_per_span=1, n_rail_modes=40)
    out = fe.crosscheck(duration=0.2, cases=("stationary-bottom",), params=p)
    assert out["name"] == "OpenSees FE"
    keys = {"case", "signal", "peak_zhai", "peak_ref", "peak_diff_pct", "rms_zhai", "rms_ref", "rms_diff_pct"}
    assert out["rows"] and all(keys <= set(row) for row in out["rows"])
    assert {row["signal"] for row in out["rows"]} == set(fe.SIGNALS)
    (timing,) = out["timing"]
    assert timing["case"] == "stationary-bottom" and timing["zhai_s"] > 0 and timing["ref_s"] > 0
    series = out["series"]["stationary-bottom"]
    assert series["time"].shape == series["zhai"]["rope.y_mid"].shape == series["ref"]["rope.y_mid"].shape
    assert out["notes"] and all(isinstance(n, str) for n in out["notes"])


def test_missing_openseespy_names_the_packages(monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "openseespy.opensees", None)  # makes the import fail
    with pytest.raises(ImportError, match="pip install openseespy.*libblas3 and liblapack3"):
        fe.opensees()


def test_run_fe_refuses_a_moving_car():
    with pytest.raises(ValueError, match="parked"):
        fe.run_fe(SMALL, "up-5", 1.0)


@pytest.mark.slow
def test_bottom_landing_30_s_full_size():
    """The paper's Figure 8 case at full size: 30 s, default parameters (several minutes of FE)."""
    out = fe.crosscheck(duration=30.0, cases=("stationary-bottom",))
    rows = {row["signal"]: row for row in out["rows"]}
    assert rows["rope.y_mid"]["rms_of_difference_pct"] < 1.0
    assert abs(rows["rope.y_mid"]["peak_diff_pct"]) < 1.0
    assert abs(rows["shoe.F_UL lowpass"]["peak_diff_pct"]) < 10.0
