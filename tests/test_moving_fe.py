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
