"""The independent moving-car FE check (validation/fe_moving.py) and the all-modes rail reference.

Fast tests check the FE pieces against closed forms and against the library's own rail; the slow ones run
the moving-car comparisons of benchmarks/moving_fe.py and benchmarks/all_modes.py (docs/moving-car-check.md).
"""
from __future__ import annotations

import numpy as np
import pytest

import elevator_sway as es
from elevator_sway.validation import fe_moving as fm

VALUES = {k: float(getattr(es.Parameters(), k)) for k in fm.RAIL_PARAMETERS}
EI = VALUES["E_rail"] * VALUES["I_rail"]


@pytest.mark.parametrize("speed", [5.0, 50.0])
def test_moving_force_over_simply_supported_span_matches_series(speed):
    """A constant force crossing one span of the Table 1 rail, through the Hermite shape functions and Newmark,
    against the classic series solution: within 1 % of the peak at midspan and under the load."""
    m = fm.run_moving_load(speed=speed)
    peak = np.abs(m["series"]).max()
    assert np.abs(m["fe"] - m["series"]).max() < 0.01 * peak
    assert np.abs(m["fe_under"] - m["series_under"]).max() < 0.01 * np.abs(m["series_under"]).max()
    # the dynamics matter at 50 m/s: the peak is well above the static one, P L^3 / (48 EI)
    static = 1000.0 * 2.5**3 / (48 * EI)
    assert (peak / static > 1.3) == (speed > 10)


def test_series_has_the_static_limit():
    """The series itself, for a slow load at midspan, gives the static midspan deflection P L^3 / (48 EI)."""
    L, P, speed = 2.5, 1000.0, 1e-3
    t = np.array([0.5 * L / speed])
    w = fm.moving_load_series(0.5 * L, t, L, EI, VALUES["rho_rail"], P, speed, n_terms=400)
    assert w[0] == pytest.approx(P * L**3 / (48 * EI), rel=1e-4)


def test_fe_rail_matches_the_library_rail_statically_and_in_frequency():
    """Two separate assemblies of the same beam: the FE rail's frequencies equal the library's (rail.py), and its
    static deflection under a point load inside an element equals the exact beam solution (the library's direct
    solve with a node at the load) away from the load to round-off, and under it within 0.6 %: the Hermite
    interpolation inside an element makes the point a little stiffer (also in the library's modal rail)."""
    from elevator_sway import rail as lib_rail

    rail = fm.build_rail(VALUES, damping="none")
    model = lib_rail.rail_model(es.Parameters())
    np.testing.assert_allclose(rail.omega[:200], model.omega_all[:200], rtol=1e-8)
    z_load = 60.3
    dofs, w = rail.load_vector(z_load)
    f = np.zeros(rail.n_dof)
    f[dofs] = 1000.0 * w
    u = np.linalg.solve(rail.K.toarray(), f)
    exact = lib_rail.static_deflection_fe(es.Parameters(), z_load, 1000.0)
    for z in (59.0, 61.5, 0.0, 100.0):
        d, wz = rail.load_vector(z)
        assert wz @ u[d] == pytest.approx(float(exact(np.array([z]))[0]), rel=1e-9)
    for z_load in (60.3, 60.0):  # 0.3 m and 0.5 element from a node
        dofs, w = rail.load_vector(z_load)
        f = np.zeros(rail.n_dof)
        f[dofs] = 1000.0 * w
        under = w @ np.linalg.solve(rail.K.toarray(), f)[dofs]
        beam = float(lib_rail.static_deflection_fe(es.Parameters(), z_load, 1000.0)(np.array([z_load]))[0])
        assert 0.994 * beam < under <= beam


def test_shoe_solve_satisfies_the_law_on_every_branch():
    """solve_shoes returns Delta with Delta + S F_tot(Delta) = target and F the MODEL.md §4 law, for targets on
    every branch pair (lift-off, roller, plate) and a coupled flexibility."""
    k_e = VALUES["k_sr"] * VALUES["k_rr"] / (VALUES["k_sr"] + VALUES["k_rr"])
    delta0, d0 = VALUES["f0"] / k_e, VALUES["d0"]
    S = np.array([[2e-7, 5e-8], [5e-8, 3e-7]])
    rng = np.random.default_rng(15)
    seen = set()
    for target in rng.uniform(-8e-3, 1.2e-2, size=(400, 2)):
        offset = rng.uniform(-20, 20, size=2)
        delta, law, total, branches, ok = fm.solve_shoes(target, S, offset, 3.2e6, VALUES["f0"], k_e, VALUES["k_cr"],
                                                         delta0, d0)
        if not ok:
            continue
        seen.add(branches)
        np.testing.assert_allclose(delta + S @ total, target, atol=1e-12)
        np.testing.assert_allclose(law, fm.force_law(delta, VALUES), rtol=1e-12, atol=1e-9)
        touching = delta > -delta0
        np.testing.assert_allclose(total[touching], law[touching] + 3.2e6 * delta[touching] + offset[touching],
                                   rtol=1e-9)
        assert np.all(total[~touching] == 0.0)
    assert len(seen) == 9  # every branch pair occurred


def test_travel_windows_of_up_5():
    """The windows of up-5 follow the seven-stage profile: 5 s parked, 1 + 4 + 1 s speeding up, 24 s cruise."""
    r = es.simulate("up-5", duration=12.0)
    w = fm.travel_windows(r["time"], r["drive.v"])
    assert w["start"][1] == pytest.approx(5.0, abs=0.01)
    assert w["acceleration"][1] == pytest.approx(11.0, abs=0.03)
    with pytest.raises(ValueError, match="never moves"):
        fm.travel_windows(r["time"], np.zeros_like(r["time"]))


SHOES = ("UL", "UR", "LL", "LR")


@pytest.fixture(scope="module")
def benchmarks_on_path():
    import sys
    from pathlib import Path

    path = str(Path(__file__).resolve().parents[1] / "benchmarks")
    sys.path.insert(0, path)
    yield
    sys.path.remove(path)


@pytest.mark.slow
@pytest.mark.parametrize("case", ["up-5", "down-5"])
def test_library_shoe_forces_agree_with_the_direct_fe_rail(case, benchmarks_on_path):
    """The library's shoe forces against the FE rail driven by the same recorded car motion, per window and shoe:
    RMS within 5 %, 20 Hz low-passed peak within 10 %, plate impulse within 1 % where it exceeds 10 N s
    (measured: 3.0 %, 0.17 %, 0.5 %; docs/moving-car-check.md). About 4.5 min per case."""
    import moving_fe

    params = es.Parameters(output_interval=moving_fe.RECORD_INTERVAL)
    r = es.simulate(case, params)
    zhai = {k: np.asarray(r[k]) for k in r.columns}
    fe = fm.run_rail(zhai, VALUES, dt=1.25e-4)
    rows = moving_fe.compare(zhai, fe)
    assert len(rows) == 4 * 5 * 4
    for row in rows:
        label = f"{row['window']} {row['shoe']} {row['measure']}: library {row['zhai']:.5g}, FE {row['fe']:.5g}"
        if row["measure"] == "rms":
            assert abs(row["diff_pct"]) <= 5.0, label
        elif row["measure"] == "lowpass_peak":
            assert abs(row["diff_pct"]) <= 10.0, label
        elif row["measure"] == "plate_impulse" and row["fe"] > 10.0:
            assert abs(row["diff_pct"]) <= 1.0, label
    assert int(fe["unresolved"]) <= 10


def _window_measures(case, params):
    import all_modes

    return all_modes.measures(all_modes.run(case, params))


@pytest.mark.slow
def test_all_modes_reference_against_the_defaults(benchmarks_on_path):
    """Every rail mode kept (550: no truncation, no residual) against the defaults (138 + residual flexibility).

    Where the response is steady (up-5 from start to cruise) the defaults agree within 2 % in steady amplitude,
    4 % in low-passed peak and 3 % in plate impulse, and the rope within 0.5 %; up-5's cruise RMS of the upper-left
    force (the issue's measure) within 1 %. Where the car rattles near the top landing (down-5's acceleration)
    the reference itself is not converged: refining its mesh to 8 elements per span moves the plate impulse by
    more than 50 %, so no claim is made there (docs/moving-car-check.md). About 3 min."""
    import all_modes

    defaults = es.Parameters()
    reference = es.Parameters(n_rail_modes=all_modes.all_modes(defaults))
    assert reference.n_rail_modes == 550
    base, ref = all_modes.run("up-5", defaults), all_modes.run("up-5", reference)
    mb, mr = all_modes.measures(base), all_modes.measures(ref)
    for s in SHOES:
        for w in ("start", "acceleration", "cruise"):
            b, r = mb[s][w], mr[s][w]
            assert b["amplitude"] == pytest.approx(r["amplitude"], rel=0.02), (s, w)
            assert b["lowpass_peak"] == pytest.approx(r["lowpass_peak"], rel=0.04), (s, w)
            if r["plate_impulse"] > 10.0:
                assert b["plate_impulse"] == pytest.approx(r["plate_impulse"], rel=0.03), (s, w)
            assert b["rope_peak"] == pytest.approx(r["rope_peak"], rel=0.005), (s, w)

    def cruise_rms(cols):
        m = (cols["time"] >= 20.0) & (cols["time"] <= 30.0)
        return float(np.sqrt(np.mean(cols["shoe.F_UL"][m] ** 2)))

    assert cruise_rms(base) == pytest.approx(cruise_rms(ref), rel=0.01)
    # down-5's rattling start: the all-modes reference moves with its own mesh, the measure is not converged
    coarse = _window_measures("down-5", reference)
    fine_mesh = es.Parameters(rail_elements_per_span=8)
    fine = _window_measures("down-5", es.Parameters(n_rail_modes=all_modes.all_modes(fine_mesh), rail_elements_per_span=8))
    impulse = [sum(m[s]["acceleration"]["plate_impulse"] for s in SHOES) for m in (coarse, fine)]
    assert abs(impulse[1] / impulse[0] - 1) > 0.5
