"""Physical sanity under stress (issue 7): strong and fast sway, an earthquake-like pulse, the fastest run,
plate impacts on every shoe. Results stay finite and bounded, or the guard stops the run with a typed error."""
import numpy as np
import pytest

import elevator_sway as es
from elevator_sway.solver import DivergenceError


def _assert_sane(res):
    """Finite, and no more than the building itself carries plus a metre."""
    assert np.all(np.isfinite(res.data))
    carried = np.abs(res["building.y_roof"]).max()
    assert np.abs(res["car.y"]).max() < 1.0 + carried and np.abs(res["rope.y_mid"]).max() < 20.0 + carried


@pytest.mark.parametrize("A_roof,T1", [(1.0, 4.0), (0.5, 1.0), (1.0, 1.0), (1.0, 10.0), (0.3, 2.0)])
def test_strong_sway_stays_finite(A_roof, T1):
    """Roof sway up to 1 m with periods from 1 to 10 s, car at the top landing: finite, bounded, impacts on shoes."""
    res = es.simulate("stationary-top", es.Parameters(A_roof=A_roof, T1=T1), duration=20.0)
    _assert_sane(res)
    assert max(res[f"plate.P_{s}"].max() for s in ("UL", "UR", "LL", "LR")) > 0  # the plates do hit


def test_plate_impacts_on_every_shoe():
    """A 0.5 m, 2 s sway at the top landing drives all four retainer plates onto their rails."""
    res = es.simulate("stationary-top", es.Parameters(A_roof=0.5, T1=2.0), duration=20.0)
    _assert_sane(res)
    assert all(res[f"plate.P_{s}"].max() > 0 for s in ("UL", "UR", "LL", "LR"))
    assert all(res[f"plate.gap_{s}"].min() < 0 for s in ("UL", "UR", "LL", "LR"))


def test_earthquake_like_pulse():
    """A sharp roof pulse (0.3 m in 0.5 s, with its velocity) at the bottom landing: finite, rope stays bounded."""
    t = np.arange(0, 30, 0.002)
    pulse = 0.3 * np.exp(-((t - 2.0) / 0.25) ** 2)
    velocity = np.gradient(pulse, t)
    sway = es.TabulatedSway(t, pulse, velocity)
    res = es.simulate(es.Scenario(sway, es.ParkedDrive(167.4), 25.0))
    _assert_sane(res)
    assert np.abs(res["car.a_y"]).max() > 0.1


def test_fastest_run_with_strong_sway():
    """Table 2 case 10 (10 m/s, 1.5 m/s2) under a 0.3 m sway, both directions: finite and bounded."""
    for direction in ("up", "down"):
        res = es.simulate(f"table2-10-{direction}", es.Parameters(A_roof=0.3))
        _assert_sane(res)


def test_large_building_motion_is_not_mistaken_for_divergence():
    """A 2 m, 3 s roof sway carries the car 1.9 m: the guard, which allows for what the sway carries, lets it run."""
    res = es.simulate("stationary-top", es.Parameters(A_roof=2.0, T1=3.0), duration=10.0)
    _assert_sane(res)
    assert np.abs(res["car.y"]).max() > 1.5


def test_absurd_sway_stays_finite_or_is_stopped():
    """A 5 m roof sway at 1 s is beyond any building: the run either stays finite or stops with DivergenceError."""
    try:
        res = es.simulate("stationary-top", es.Parameters(A_roof=5.0, T1=1.0), duration=10.0)
    except DivergenceError as e:
        assert "diverged" in str(e)
    else:
        _assert_sane(res)
