"""The Zhai solver against scipy's stiff, tight-tolerance solvers on the same assembly (validation/stiff.py).

The fast tests use a small model (10 rope segments, 10 rail modes) on a short run (the car starts
0.5 s in, the sway is 0.3 m and the preload 40 N, so that within 2.4 s a roller lifts off): the
reference restarts at each of its breakpoints. Tolerances come from measurement (numbers in the
comments, taken with this file's fixtures):

- Zhai at its default dt (6.25e-4 s) against Radau: largest pointwise difference 0.017 % of a
  signal's excursion (car.a_y; 0.012 % for the shoe forces), peaks within 0.003 %, RMS within
  0.004 %; the reference itself is converged far below that (Radau at rtol 1e-8 against LSODA
  at 1e-9: 6e-8 %, breakpoint times within 3e-11 s).
- Halving dt divides the difference by 2.05 to 4.0 (order 1.0 to 2.0; Zhai is second order for
  smooth problems, and each lift-off costs it some: see the c_sr = 0 test).
"""
from __future__ import annotations

import numpy as np
import pytest

from elevator_sway.experiments import experiment
from elevator_sway.parameters import Parameters
from elevator_sway.validation import stiff

SMALL = Parameters(n_rope_segments=10, n_rail_modes=10, f0=40.0, A_roof=0.3)
DURATION = 2.4


@pytest.fixture(scope="module")
def scenario():
    return experiment("up-5", SMALL, duration=DURATION, t_rest=0.5)


@pytest.fixture(scope="module")
def zhai(scenario):
    run = stiff.zhai_run(scenario, SMALL)
    return run.time, run.signals, run.dt


@pytest.fixture(scope="module")
def radau(scenario, zhai):
    # rtol 1e-8 (the module default is 1e-9) halves the cost; it still agrees with LSODA at 1e-9 to 6e-8 %
    return stiff.reference_run(scenario, SMALL, zhai[0], method="Radau", rtol=1e-8)


@pytest.fixture(scope="module")
def lsoda(scenario, zhai):
    return stiff.reference_run(scenario, SMALL, zhai[0], method="LSODA")


def by_signal(rows):
    return {r["signal"]: r for r in rows}


def test_pattern_holds_every_nonzero_of_a_dense_jacobian():
    """The grouped finite differences see every coupling: a column-by-column Jacobian has nothing outside the pattern."""
    p = Parameters(n_rope_segments=8, n_rail_modes=6)
    ode = stiff.StiffSystem(p, experiment("up-5", p, duration=1.0))
    rng = np.random.default_rng(3)
    y = ode.y0 + 1e-4 * ode.scales() * rng.standard_normal(ode.y0.size)
    t = 6.0  # the car is moving: rope speed terms on
    f0 = ode.rhs(t, y)
    dense = np.empty((y.size, y.size))
    for j in range(y.size):
        h = 1e-7 * max(abs(y[j]), ode.scales()[j])
        yp = y.copy()
        yp[j] += h
        dense[:, j] = (ode.rhs(t, yp) - f0) / h
    rows = slice(0, 2 * ode.n)  # the four impulse rows are left at zero on purpose (nothing depends on J)
    grouped, dense = ode.jacobian(t, y).toarray()[rows], dense[rows]
    scale = np.abs(dense).max()
    assert np.abs(dense[grouped == 0]).max() < 1e-9 * scale
    np.testing.assert_allclose(grouped, dense, atol=1e-5 * scale)
    assert len(ode.groups) < ode.n  # the colouring does save calls


def test_the_reference_restarts_on_lift_off(radau):
    """The case does cross the breakpoints: at least one lift-off, each a restart just past its kink."""
    assert any(k.startswith("lift") for k in radau.event_kinds)
    assert radau.segments == len(radau.event_times) + 1
    assert max(radau.nudges) < 1e-9  # restarted within a nanosecond of the located root
    lifted = [s for s in ("UL", "UR", "LL", "LR") if np.any(radau.signals[f"shoe.F_{s}"] == 0.0)]
    assert lifted and {k.split()[1] for k in radau.event_kinds if k.startswith("lift")} >= set(lifted)


def test_zhai_agrees_with_the_reference(zhai, radau):
    """Measured: pointwise differences <= 0.017 % of the excursion, peaks <= 0.003 %, RMS <= 0.004 % (bounds ~3x)."""
    rows = by_signal(stiff.compare(zhai[1], radau.signals))
    for s, row in rows.items():
        assert row["err_pct"] < 0.05, (s, row)
        assert abs(row["peak_diff_pct"]) < 0.01, (s, row)
        assert abs(row["rms_diff_pct"]) < 0.015, (s, row)


def test_difference_falls_with_dt_at_second_order(scenario, zhai, radau):
    """Halving dt (fixed steps dt, dt/2) divides the difference by 2.05 (a low-passed force) to 4.0, median 3.0 (measured)."""
    dt = zhai[2]
    errors = []
    for k in range(2):
        run = stiff.zhai_run(scenario, SMALL.replace(dt=dt / 2**k))
        errors.append(np.array([r["err_pct"] for r in stiff.compare(run.signals, radau.signals)]))
    ratio = errors[0] / errors[1]
    assert np.all(ratio > 1.9), ratio
    assert np.median(ratio) > 2.8, ratio


def test_second_order_where_the_force_has_kinks_only(scenario):
    """Without the roller dashpot (c_sr = 0) the force law is continuous and only kinks at its breakpoints; then
    Zhai shows order 2.00 +- 0.02 over dt, dt/2, dt/4 on every sampled signal but car.y (2.00 then 1.23, measured;
    the low-passed forces 2.00 then 1.72 - 2.0).

    With the dashpot the total force jumps by c_sr * rate at lift-off; Zhai evaluates X'' at a split point on
    one side of the jump only, and the order falls to 1.0 - 1.6 at the finest steps (the test above).
    """
    p = SMALL.replace(c_sr=0.0)
    sc = experiment("up-5", p, duration=DURATION, t_rest=0.5)
    base = stiff.zhai_run(sc, p)
    ref = stiff.reference_run(sc, p, base.time, method="LSODA")
    assert any(k.startswith("lift") for k in ref.event_kinds)
    errors = []
    for k in range(3):
        run = stiff.zhai_run(sc, p.replace(dt=base.dt / 2**k))
        errors.append(by_signal(stiff.compare(run.signals, ref.signals)))
    for s in stiff.SIGNALS:
        e = [errors[k][s]["err_pct"] for k in range(3)]
        orders = np.log2(np.array(e[:-1]) / np.array(e[1:]))
        if s == "car.y":
            assert np.all(orders > 1.0), (s, orders)
        elif "_lp_" in s:  # the low-passed forces: 2.00 then 1.72 - 2.0 (measured)
            assert np.all(orders > 1.6), (s, orders)
        else:
            assert np.all(np.abs(orders - 2.0) < 0.1), (s, orders)


def test_radau_and_lsoda_agree(radau, lsoda):
    """Two unrelated methods (rtol 1e-8 and 1e-9) agree far below the Zhai differences (6e-8 %, events within 3e-11 s)."""
    assert radau.event_kinds == lsoda.event_kinds
    np.testing.assert_allclose(radau.event_times, lsoda.event_times, atol=1e-9)
    for row in stiff.compare(lsoda.signals, radau.signals):
        assert row["err_pct"] < 1e-5, row


def test_segments_without_output_samples(scenario, lsoda):
    """Sparse output times leave most segments between breakpoints without a sample: the same values come out."""
    t_eval = lsoda.time[[0, 200, 400, 480]]
    sparse_run = stiff.reference_run(scenario, SMALL, t_eval, method="LSODA")
    assert sparse_run.event_times == lsoda.event_times
    for s in (s for s in stiff.SIGNALS if "_lp_" not in s):  # (too few samples to low-pass)
        dense = lsoda.signals[s][[0, 200, 400, 480]]
        np.testing.assert_allclose(sparse_run.signals[s], dense, rtol=1e-6, atol=1e-9 * np.abs(dense).max(), err_msg=s)


def test_crosscheck_table_has_the_interface_fields():
    p = Parameters(n_rope_segments=6, n_rail_modes=4)
    out = stiff.crosscheck(cases=("stationary-bottom",), duration=0.2, method="LSODA", params=p, refinements=1)
    assert out["name"] == "stiff ODE (LSODA)"
    keys = {"case", "signal", "peak_zhai", "peak_ref", "peak_diff_pct", "rms_zhai", "rms_ref", "rms_diff_pct"}
    assert len(out["rows"]) == len(stiff.SIGNALS) and all(keys <= set(r) for r in out["rows"])
    assert {"case", "zhai_s", "ref_s"} <= set(out["timing"][0])
    series = out["series"]["stationary-bottom"]
    assert series["time"].shape == series["zhai"]["car.y"].shape == series["ref"]["car.y"].shape
    assert out["notes"]


@pytest.mark.slow
def test_crosscheck_default_cases():
    """The report's table: both default cases (12 s, lift-offs and plate impacts), Zhai within 0.5 % pointwise
    on the displacements and shoe forces (measured <= 0.25 %), a_y within 1 % (0.35 %), differences falling with dt."""
    out = stiff.crosscheck()
    for row in out["rows"]:
        bound = 1.0 if row["signal"] == "car.a_y" else 0.5
        assert row["err_pct"] < bound, row
    for case in ("stationary-bottom", "up-5"):
        conv = [c for c in out["convergence"] if c["case"] == case]
        for s in stiff.SIGNALS:
            errs = [c["err_pct"] for c in conv if c["signal"] == s]
            assert errs[1] < errs[0] / 2 and errs[2] < errs[1], (case, s, errs)
