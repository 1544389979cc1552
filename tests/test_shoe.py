"""Roller guide shoe force law (MODEL.md §4) against hand-computed Table 1 numbers and analytic identities."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad

from elevator_sway.parameters import Parameters
from elevator_sway.shoe import (
    breakpoints_modal,
    contact_force,
    force_law,
    plate_force,
    plate_gap,
    shoe_potential,
    solve_approach,
    solve_pair,
)

P = Parameters()
F0, KE, KCR, DELTA0, D0 = P.f0, P.k_e, P.k_cr, P.delta0, P.d0
# Hand values from Table 1: k_e = 4e4 * 4e5 / 4.4e5 = 400000/11 N/m, delta0 = 120 / k_e = 3.3 mm exactly.
KE_HAND = 400000.0 / 11.0
DELTA0_HAND = 0.0033


def F(delta):
    """Contact force with the Table 1 shoe."""
    return contact_force(delta, F0, KE, KCR, DELTA0, D0)


def test_table1_derived_constants():
    """k_e = 36363.6 N/m and delta0 = 3.30 mm as in MODEL.md §2."""
    assert KE == pytest.approx(KE_HAND, rel=1e-14)
    assert KE == pytest.approx(36363.6, abs=0.05)
    assert DELTA0 == pytest.approx(DELTA0_HAND, rel=1e-13)
    assert (F0, KCR, D0) == (120.0, 4e7, 0.005)


@pytest.mark.parametrize(
    "delta, expected",
    [
        (-0.010, 0.0),                                   # far lift-off
        (-0.004, 0.0),                                   # lift-off, just past -delta0 = -3.3 mm
        (-0.002, 120.0 - KE_HAND * 0.002),               # 47.2727 N, roller range
        (0.0, 120.0),                                    # at rest: the preload
        (0.001, 120.0 + KE_HAND * 0.001),                # 156.3636 N
        (0.005, 120.0 + KE_HAND * 0.005),                # 301.8182 N, at d0 (still roller branch)
        (0.006, 120.0 + KE_HAND * 0.006 + 4e7 * 0.001),  # 40338.18 N, plate on the rail
    ],
)
def test_force_law_branches_hand_values(delta, expected):
    """F(Delta) equals the hand-computed Table 1 value on each branch."""
    assert F(delta) == pytest.approx(expected, rel=1e-12, abs=1e-9)


def test_force_law_literal_numbers():
    """A few literal hand-computed numbers (to 1e-4 N) so that a wrong k_e cannot cancel out."""
    assert F(-0.002) == pytest.approx(47.27273, abs=1e-4)
    assert F(0.001) == pytest.approx(156.36364, abs=1e-4)
    assert F(0.005) == pytest.approx(301.81818, abs=1e-4)
    assert F(0.006) == pytest.approx(40338.18182, abs=1e-4)


def test_force_continuous_at_breakpoints():
    """F(-delta0) = 0 and F(d0) = f0 + k_e d0, approached from both sides."""
    assert F(-DELTA0) == 0.0
    assert F(D0) == pytest.approx(F0 + KE * D0, rel=1e-15)
    for eps in (1e-6, 1e-9, 1e-12):
        assert abs(F(-DELTA0 + eps) - 0.0) <= KE * eps * 1.0001 + 1e-12
        assert abs(F(-DELTA0 - eps)) == 0.0
        assert abs(F(D0 + eps) - (F0 + KE * D0)) <= (KE + KCR) * eps * 1.0001 + 1e-10
        assert abs(F(D0 - eps) - (F0 + KE * D0)) <= KE * eps * 1.0001 + 1e-10


@pytest.mark.parametrize(
    "point, left_slope, right_slope",
    [(-DELTA0_HAND, 0.0, KE_HAND), (0.005, KE_HAND, KE_HAND + 4e7)],
)
def test_slopes_either_side_of_breakpoints(point, left_slope, right_slope):
    """One-sided finite differences give slopes 0 / k_e at lift-off and k_e / k_e + k_cr at plate contact."""
    h = 1e-7
    left = (F(point - h) - F(point - 2 * h)) / h
    right = (F(point + 2 * h) - F(point + h)) / h
    assert left == pytest.approx(left_slope, rel=1e-6, abs=1e-6)
    assert right == pytest.approx(right_slope, rel=1e-6)


def test_preloads_cancel_at_rest():
    """Car centred between its rails (Delta = 0 both sides): F_L - F_R = 0, each roller pushes f0."""
    y_car, w_left, w_right = 0.0, 0.0, 0.0
    f_left = F(w_left - y_car)     # Delta_L = w_L - y
    f_right = F(y_car - w_right)   # Delta_R = y - w_R
    assert f_left == F0 and f_right == F0
    assert f_left - f_right == 0.0


@pytest.mark.parametrize("y", [-0.003, -0.001, 0.0005, 0.002, 0.0032])
def test_small_offset_restoring_stiffness(y):
    """A car displaced by y (|y| < delta0) feels F_L - F_R = -2 k_e y: both rollers act as springs."""
    net = F(0.0 - y) - F(y - 0.0)
    assert net == pytest.approx(-2 * KE_HAND * y, rel=1e-12, abs=1e-9)


@pytest.mark.parametrize("delta", [-0.01, -DELTA0_HAND, 0.0, 0.004999, 0.005, 0.0050001, 0.006, 0.02])
def test_plate_force_and_gap(delta):
    """P = k_cr max(Delta - d0, 0) and s = d0 - Delta (hand formulas)."""
    assert plate_force(delta, KCR, D0) == pytest.approx(4e7 * max(delta - 0.005, 0.0), rel=1e-12, abs=1e-9)
    assert plate_gap(delta, D0) == pytest.approx(0.005 - delta, rel=1e-12, abs=1e-15)


def test_plate_sign_at_exactly_d0():
    """At Delta = d0 exactly: gap s = 0 (contact by s <= 0), but P = 0 and F is still on the roller branch."""
    assert plate_gap(D0, D0) == 0.0
    assert plate_force(D0, KCR, D0) == 0.0
    assert F(D0) == F0 + KE * D0
    assert plate_gap(D0 + 1e-9, D0) < 0 < plate_force(D0 + 1e-9, KCR, D0)
    assert plate_gap(D0 - 1e-9, D0) > 0 and plate_force(D0 - 1e-9, KCR, D0) == 0.0
    # F - P is the roller part f0 + k_e Delta beyond d0
    delta = 0.0073
    assert F(delta) - plate_force(delta, KCR, D0) == pytest.approx(F0 + KE * delta, rel=1e-12)


@pytest.mark.parametrize("delta_m", [-0.02, -DELTA0_HAND, -0.001, 0.0, 0.003, 0.005, 0.006, 0.03])
def test_solve_approach_rigid_rail(delta_m):
    """With R = 0 the approach equals the modal approach and F = contact_force(Delta_m)."""
    delta, force = solve_approach(delta_m, 0.0, F0, KE, KCR, DELTA0, D0)
    assert delta == delta_m
    assert force == F(delta_m)


DELTA_M_SWEEP = np.concatenate([
    np.linspace(-0.02, -0.0034, 40),      # lift-off
    np.linspace(-0.0032, 0.0049, 60),     # roller range (for any small R)
    np.linspace(0.0072, 0.05, 60),        # plate (beyond d0 + R (f0 + k_e d0) for R <= 5e-6)
    np.linspace(-0.02, 0.05, 701),        # everything, dense
])


@pytest.mark.parametrize("R", [1e-7, 5e-6])
def test_solve_approach_satisfies_series_equation(R):
    """For R > 0 the returned (Delta, F) satisfies Delta + R F(Delta) = Delta_m to 1e-12 m on every branch."""
    branches = set()
    for dm in DELTA_M_SWEEP:
        delta, force = solve_approach(dm, R, F0, KE, KCR, DELTA0, D0)
        assert abs(delta + R * F(delta) - dm) < 1e-12
        assert force == pytest.approx(F(delta), rel=1e-10, abs=1e-9)
        branches.add(0 if delta <= -DELTA0 else (1 if delta <= D0 else 2))
    assert branches == {0, 1, 2}


@pytest.mark.parametrize("R", [1e-7, 5e-6])
def test_solve_approach_monotone(R):
    """Delta (and F) increase monotonically with Delta_m through all three branches."""
    dm = np.linspace(-0.02, 0.05, 20001)
    sol = np.array([solve_approach(x, R, F0, KE, KCR, DELTA0, D0) for x in dm])
    assert np.all(np.diff(sol[:, 0]) > 0)
    assert np.all(np.diff(sol[:, 1]) >= 0)


@pytest.mark.parametrize("R", [0.0, 1e-7, 5e-6])
def test_breakpoints_modal(R):
    """breakpoints_modal maps Delta = -delta0 and Delta = d0 to the Delta_m where the branches change."""
    lift, plate = breakpoints_modal(R, F0, KE, DELTA0, D0)
    # hand: Delta_m = Delta + R F(Delta); F(-delta0) = 0, F(d0) = f0 + k_e d0
    assert lift == pytest.approx(-DELTA0_HAND, rel=1e-13)
    assert plate == pytest.approx(0.005 + R * (120.0 + KE_HAND * 0.005), rel=1e-13)
    assert solve_approach(lift, R, F0, KE, KCR, DELTA0, D0)[0] == pytest.approx(-DELTA0, abs=1e-15)
    assert solve_approach(plate, R, F0, KE, KCR, DELTA0, D0)[0] == pytest.approx(D0, abs=1e-15)
    # slopes dDelta/dDelta_m on either side: 1 (lift-off), 1/(1 + R k_e), 1/(1 + R (k_e + k_cr))
    h = 1e-9

    def slope(a, b):
        return (solve_approach(b, R, F0, KE, KCR, DELTA0, D0)[0] - solve_approach(a, R, F0, KE, KCR, DELTA0, D0)[0]) / (
            b - a)

    assert slope(lift - 2 * h, lift - h) == pytest.approx(1.0, rel=1e-6)
    assert slope(lift + h, lift + 2 * h) == pytest.approx(1.0 / (1.0 + R * KE_HAND), rel=1e-6)
    assert slope(plate - 2 * h, plate - h) == pytest.approx(1.0 / (1.0 + R * KE_HAND), rel=1e-6)
    assert slope(plate + h, plate + 2 * h) == pytest.approx(1.0 / (1.0 + R * (KE_HAND + 4e7)), rel=1e-5)


def _potential(delta_m, R):
    delta, force = solve_approach(delta_m, R, F0, KE, KCR, DELTA0, D0)
    return shoe_potential(delta, force, R, KE, KCR, DELTA0, D0)


@pytest.mark.parametrize("R", [0.0, 1e-7, 5e-6])
@pytest.mark.parametrize("delta_m", [-0.01, -0.0034, -0.003, -0.001, 0.0, 0.002, 0.0049, 0.0075, 0.01, 0.03])
def test_potential_derivative_is_force(R, delta_m):
    """d(shoe_potential)/dDelta_m through solve_approach equals F: the series spring with residual flexibility."""
    h = 1e-8
    dU = (_potential(delta_m + h, R) - _potential(delta_m - h, R)) / (2 * h)
    force = solve_approach(delta_m, R, F0, KE, KCR, DELTA0, D0)[1]
    assert dU == pytest.approx(force, rel=1e-6, abs=1e-6)


@pytest.mark.parametrize("delta", [-0.005, -0.002, 0.0, 0.003, 0.005, 0.0061, 0.012])
def test_potential_is_integral_of_force(delta):
    """With R = 0, shoe_potential(Delta) equals the quadrature of F from lift-off to Delta."""
    expected, _ = quad(F, -DELTA0, max(delta, -DELTA0), points=[D0] if delta > D0 else None,
                       epsabs=1e-13, epsrel=1e-12)
    assert shoe_potential(delta, F(delta), 0.0, KE, KCR, DELTA0, D0) == pytest.approx(expected, rel=1e-9, abs=1e-14)


@pytest.mark.parametrize("R", [1e-7, 5e-6])
def test_potential_continuous_across_modal_breakpoints(R):
    """The stored energy has no jump where the branches change: its change over +-eps is <= 2 eps max F."""
    for bp in breakpoints_modal(R, F0, KE, DELTA0, D0):
        for eps in (1e-7, 1e-10):
            f_max = solve_approach(bp + eps, R, F0, KE, KCR, DELTA0, D0)[1]
            assert abs(_potential(bp + eps, R) - _potential(bp - eps, R)) <= 2 * eps * f_max * 1.001 + 1e-15


@pytest.mark.parametrize("params", [Parameters(), Parameters(f0=250.0, k_sr=6e4, d0=0.004, k_cr=1e7)])
def test_force_law_vectorised_matches_scalar(params):
    """force_law(array) equals contact_force elementwise, including exactly at both breakpoints."""
    deltas = np.concatenate([np.linspace(-0.02, 0.02, 4001), [-params.delta0, params.d0, 0.0]])
    got = force_law(deltas, params)
    expected = np.array([contact_force(d, params.f0, params.k_e, params.k_cr, params.delta0, params.d0)
                         for d in deltas])
    assert got.shape == deltas.shape
    np.testing.assert_allclose(got, expected, rtol=1e-14, atol=1e-12)
    grid = deltas[:4000].reshape(40, 100)
    np.testing.assert_allclose(force_law(grid, params), got[:4000].reshape(40, 100), rtol=0, atol=0)
    assert float(force_law(0.0, params)) == params.f0


# ---------------------------------------------------------------- the coupled pair (solve_pair)
_BRANCHES = ((0.0, 0.0, -np.inf, -DELTA0), (F0, KE, -DELTA0, D0), (F0 - KCR * D0, KE + KCR, D0, np.inf))
"""The force law's branches F = c + k Delta on (lo, hi]: lift-off, roller only, roller and plate."""


def _pair_by_enumeration(dm1, dm2, R11, R12, R22):
    """(Delta1, Delta2) of Delta + R F(Delta) = Delta_m for two coupled shoes, independently of solve_pair: the
    linear solution of each of the nine branch pairs, kept if it lies in its own branches (the law is monotone and
    R positive semidefinite, so the consistent pairs give one solution)."""
    found = []
    for c1, k1, lo1, hi1 in _BRANCHES:
        for c2, k2, lo2, hi2 in _BRANCHES:
            A = np.array([[1.0 + R11 * k1, R12 * k2], [R12 * k1, 1.0 + R22 * k2]])
            d1, d2 = np.linalg.solve(A, [dm1 - R11 * c1 - R12 * c2, dm2 - R12 * c1 - R22 * c2])
            if lo1 - 1e-15 < d1 <= hi1 + 1e-15 and lo2 - 1e-15 < d2 <= hi2 + 1e-15:
                found.append((d1, d2))
    assert found and np.ptp(np.array(found), axis=0).max() < 1e-12, found
    return found[0]


def _pair_cases(n=3000, seed=14):
    """Random coupled pairs (fixed seed): flexibilities 1e-8 ... 1e-5 m/N, coupling up to the PSD limit, modal
    approaches around lift-off and plate contact."""
    rng = np.random.default_rng(seed)
    R11, R22 = 10.0 ** rng.uniform(-8, -5, n), 10.0 ** rng.uniform(-8, -5, n)
    R12 = rng.uniform(-1.0, 1.0, n) * np.sqrt(R11 * R22)
    dm = rng.uniform(-0.01, 0.03, (n, 2))
    return zip(dm[:, 0], dm[:, 1], R11, R12, R22)


def test_solve_pair_matches_the_enumerated_solution_and_the_coupled_equation():
    """solve_pair converges, equals the enumeration of all branch pairs, and satisfies both coupled equations."""
    branches = set()
    for dm1, dm2, R11, R12, R22 in _pair_cases():
        d1, f1, d2, f2, converged = solve_pair(dm1, dm2, R11, R12, R22, F0, KE, KCR, DELTA0, D0)
        assert converged
        e1, e2 = _pair_by_enumeration(dm1, dm2, R11, R12, R22)
        assert abs(d1 - e1) < 1e-12 and abs(d2 - e2) < 1e-12
        assert f1 == pytest.approx(F(d1), rel=1e-9, abs=1e-6) and f2 == pytest.approx(F(d2), rel=1e-9, abs=1e-6)
        assert abs(d1 + R11 * F(d1) + R12 * F(d2) - dm1) < 1e-12
        assert abs(d2 + R12 * F(d1) + R22 * F(d2) - dm2) < 1e-12
        branches.add((int(d1 > -DELTA0) + int(d1 > D0), int(d2 > -DELTA0) + int(d2 > D0)))
    assert len(branches) == 9  # every pair of branches met


def test_solve_pair_reports_a_solve_that_did_not_converge():
    """A pair whose uncoupled start lies on the wrong branches needs more than one update: allowed one, solve_pair
    says it did not converge; with the default it converges."""
    unconverged = 0
    for dm1, dm2, R11, R12, R22 in _pair_cases():
        d1, _, d2, _, converged = solve_pair(dm1, dm2, R11, R12, R22, F0, KE, KCR, DELTA0, D0, 1)
        if not converged:
            unconverged += 1
            assert solve_pair(dm1, dm2, R11, R12, R22, F0, KE, KCR, DELTA0, D0)[4]
    assert unconverged > 0
    # uncoupled: nothing to iterate
    assert solve_pair(0.001, 0.002, 1e-6, 0.0, 1e-6, F0, KE, KCR, DELTA0, D0, 0)[4]


def test_a_run_counts_unconverged_pair_solves():
    """The solver counts the steps in which a pair solve stopped unconverged (none in a run of the model)."""
    import elevator_sway as es
    from elevator_sway.solver import Solver

    p = es.Parameters()
    sc = es.experiment("stationary-bottom", p, duration=0.5)
    inp0 = sc.inputs(np.array([0.0]))[0]
    solver = Solver(p, inp0[2], sc.l_range, inputs0=inp0)
    solver.run(0.5, sc.inputs)
    assert solver.unconverged_steps == 0
