"""The building's sway models (building.py, MODEL.md §7): the fundamental mode driven by a ground motion."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import elevator_sway as es
from elevator_sway.building import CUBIC_PARTICIPATION, ModalSway, SwayError, oscillator_propagator
from elevator_sway.experiments import ParkedDrive, Scenario


def _record(n=401, dt=0.05, seed=7):
    """A seeded random ground acceleration record [m/s2] on a uniform grid [s]."""
    rng = np.random.default_rng(seed)
    return np.arange(n) * dt, rng.normal(0.0, 1.0, n)


def test_modal_sway_equals_the_building_fmus_component_step_by_step():
    """ModalSway at its samples is the BuildingSway component stepped at the record's spacing (same propagator)."""
    from elevator_sway.fmu.components import BuildingComponent

    t, a = _record()
    sway = ModalSway(t, a, T1=3.0, zeta=0.05)
    comp = BuildingComponent("modal", T1=3.0, zeta=0.05, t0=0.0)
    y = [comp.outputs["y_roof"]]
    for k in range(t.size - 1):
        y.append(comp.step(t[k], t[k + 1] - t[k], ground_a=a[k])["y_roof"])
    q, _ = sway.evaluate(t)
    np.testing.assert_allclose(q, y, rtol=0, atol=1e-15 * np.abs(y).max())


def test_modal_sway_solves_the_oscillator():
    """Against scipy's solve_ivp of q'' + 2 zeta w q' + w^2 q = -participation a_g, a_g held per interval, inside
    the intervals too."""
    t, a = _record(n=81)
    T1, zeta = 4.0, 0.02
    w = 2 * math.pi / T1
    sway = ModalSway(t, a, T1=T1, zeta=zeta)
    state, qs, vs, query = np.zeros(2), [], [], []
    for k in range(t.size - 1):
        f = -CUBIC_PARTICIPATION * a[k]
        inside = np.linspace(t[k], t[k + 1], 4)[1:]
        sol = solve_ivp(lambda _, x, f=f: [x[1], f - w * w * x[0] - 2 * zeta * w * x[1]], (t[k], t[k + 1]), state,
                        t_eval=inside, rtol=1e-12, atol=1e-14)
        state = sol.y[:, -1]
        qs.extend(sol.y[0])
        vs.extend(sol.y[1])
        query.extend(inside)
    q, v = sway.evaluate(np.array(query))
    scale = np.abs(qs).max()
    np.testing.assert_allclose(q, qs, atol=1e-9 * scale)
    np.testing.assert_allclose(v, vs, atol=1e-9 * w * scale)


def test_propagator_of_an_undamped_oscillator_is_a_rotation():
    """zeta = 0: Phi = [[cos, sin / w], [-w sin, cos]], Gamma = ((1 - cos) / w^2, sin / w)."""
    w, h = 2.0, 0.3
    p11, p12, p21, p22, g1, g2 = oscillator_propagator(w, 0.0, h)
    c, s = math.cos(w * h), math.sin(w * h)
    np.testing.assert_allclose([p11, p12, p21, p22, g1, g2], [c, s / w, -w * s, c, (1 - c) / w**2, s / w],
                               rtol=1e-14)


def test_simulate_runs_with_a_modal_sway():
    """A ground motion drives the building's mode and, through it, the elevator (a finite, non-zero response)."""
    t, a = _record(n=41)
    p = es.Parameters()
    l = p.rope_length_at_landing(28)
    res = es.simulate(Scenario(ModalSway(t, a), ParkedDrive(l), duration=1.0, name="quake"), p, progress=False)
    assert np.all(np.isfinite(res.data)) and np.abs(res["building.y_roof"]).max() > 0


def test_modal_sway_refuses_a_bad_record():
    with pytest.raises(SwayError, match=r"ground_a\[2\]"):
        ModalSway([0.0, 1.0, 2.0], [0.0, 0.1, np.nan])
    with pytest.raises(SwayError, match="zeta"):
        ModalSway([0.0, 1.0], [0.0, 0.0], zeta=1.0)
