"""The compiled Zhai solver: breakpoint splitting, stability bound, divergence guard, input checks (solver.py)."""
import numpy as np
import pytest

import elevator_sway as es
from elevator_sway import solver as solver_mod
from elevator_sway import zhai
from elevator_sway.parameters import ParameterError
from elevator_sway.solver import COLUMNS, DivergenceError, InputError, Solver

COL = {name: i for i, name in enumerate(COLUMNS)}


def _free_impacts(dt, split_min, duration=1.5, landing=55, velocity=0.05):
    """Undamped car knocked sideways at the top landing: lift-off and plate impacts within 1.5 s."""
    p = es.Parameters(c_rope=0.0, zeta_rail=0.0, c_sr=0.0, A_roof=0.0, dt=dt, zhai_split_min=split_min,
                      n_rope_segments=50)  # a coarse rope keeps dt = 0.5 ms stable at the 5.4 m top-landing rope
    l0 = p.rope_length_at_landing(landing)
    s = Solver(p, l0, (l0, l0))
    s.V[s.layout.car_y] = velocity
    s.V[s.layout.car_theta] = 0.5 * velocity
    inp = np.array([0.0, 0.0, l0, 0.0, 0.0, 0.0, 0.0])
    return s.run(duration, lambda t: np.tile(inp, (t.size, 1))), s.carry[solver_mod.K_SPLITS]


def _errors(run, ref):
    y_err = np.sqrt(np.mean((run[:, COL["car.y"]] - ref[:, COL["car.y"]]) ** 2)) / np.sqrt(
        np.mean(ref[:, COL["car.y"]] ** 2))
    jp = [COL[f"plate.J_{s}"] for s in ("UL", "UR", "LL", "LR")]
    j_err = np.abs(run[-1, jp] - ref[-1, jp]).sum() / ref[-1, jp].sum()
    return y_err, j_err


@pytest.fixture(scope="module")
def impact_reference():
    ref, _ = _free_impacts(2.5e-5, 0.5)  # dt / 20, no splitting needed at this resolution
    assert ref[:, COL["plate.P_UL"]].max() > 500.0  # the case does have plate impacts
    assert ref[:, COL["shoe.F_UR"]].min() == 0.0 or ref[:, COL["shoe.F_UL"]].min() == 0.0  # and lift-off
    return ref


def test_breakpoint_splitting_converges_to_fine_reference(impact_reference):
    """Lift-off and plate impacts: split runs converge to the dt/20 reference and are as accurate as unsplit ones.

    (On the coupled model the split changes the car response by less than the
    step's own error; the gain of splitting shows on the impact oscillator,
    tests/test_zhai.py.)
    """
    errors = {}
    for dt in (5e-4, 2.5e-4):
        split_run, n_split = _free_impacts(dt, 0.05)
        plain_run, n_plain = _free_impacts(dt, 0.5)  # split_min 0.5 forbids every split
        assert n_split > 30 and n_plain == 0
        errors[dt] = (_errors(split_run, impact_reference), _errors(plain_run, impact_reference))
    for dt, ((y_s, j_s), (y_p, j_p)) in errors.items():
        assert y_s < 1.25 * y_p + 1e-3 and j_s < 1.25 * j_p + 1e-3, (dt, errors[dt])
    (y_coarse, j_coarse), _ = errors[5e-4]
    (y_fine, j_fine), _ = errors[2.5e-4]
    assert y_fine < 0.5 * y_coarse and j_fine < 0.5 * j_coarse  # second order: ~4x
    assert y_fine < 0.005


def test_thousands_of_splits_stay_stable():
    """The top landing under the paper's sway, splits down to 2 % of a step: thousands of splits, stable, bounded."""
    res = es.simulate("stationary-top", es.Parameters(zhai_split_min=0.02))
    splits = res["solver.splits"][-1]
    assert splits > 1500
    assert np.all(np.isfinite(res.data))
    # bounded: the car never leaves its guides by more than the rails can bend, the rope stays small
    assert np.abs(res["plate.gap_UL"]).max() < 0.02
    assert np.abs(res["rope.y_mid"]).max() < 0.5
    # the response does not grow: the last 40 s are no larger than the 40 s before them
    t = res.time
    late = np.abs(res["car.a_y"][t > 80]).max()
    mid = np.abs(res["car.a_y"][(t > 40) & (t <= 80)]).max()
    assert late < 1.5 * mid


def test_stability_bound_matches_zhai_limit_of_highest_frequency():
    """The bound is the split-safe ~1/omega_max (2/omega_max without splitting); a dt above it is refused, naming dt."""
    p = es.Parameters()
    l0 = p.rope_length_at_landing(55)
    s = Solver(p, l0, (l0, l0))
    assert s.dt_limiter == "rope segments"
    # the rope's highest mode at 5.4 m with 100 segments, from its own tridiagonal matrix
    n = p.n_rope_segments
    seg = l0 / n
    xi_mid = (np.arange(n) + 0.5) / n
    T_link = (p.m_car + p.rho * l0 * (1 - xi_mid)) * p.g
    K = np.diag(T_link[:-1] + T_link[1:]) - np.diag(T_link[1:-1], 1) - np.diag(T_link[1:-1], -1)
    omega_max = np.sqrt(np.linalg.eigvalsh(K / (p.rho * seg * seg)).max())
    kappa = zhai.split_stability_limit(1.0)
    assert 0.9 < kappa <= 1.0
    assert s.dt_max <= kappa / omega_max  # safe (Gershgorin over-estimates omega_max)
    assert s.dt_max > 0.9 * kappa / omega_max  # and not needlessly small
    with pytest.raises(ParameterError, match="dt = 0.001 s exceeds the stability bound"):
        Solver(p.replace(dt=1e-3), l0, (l0, l0))
    # with splitting switched off the uniform Zhai limit 2/omega applies
    unsplit = Solver(p.replace(zhai_split_min=0.5), l0, (l0, l0))
    assert unsplit.dt_max == pytest.approx(2.0 / kappa * s.dt_max, rel=1e-3)
    assert zhai.stability_limit(1.0) == pytest.approx(2.0, rel=1e-6)


def test_divergence_is_detected_and_reported():
    """A run pushed beyond physical bounds stops with DivergenceError instead of returning garbage."""
    p = es.Parameters(A_roof=0.0)
    l0 = p.rope_length_at_landing(28)
    s = Solver(p, l0, (l0, l0))

    def shove(t):  # an absurd actuator force: the car leaves its guides within a second
        out = np.zeros((t.size, 7))
        out[:, 2] = l0
        out[:, 5] = 5e7
        return out

    with pytest.raises(DivergenceError, match="diverged"):
        s.run(5.0, shove)


def test_unstable_step_is_caught_by_the_guard(monkeypatch):
    """With the stability check bypassed, a dt above the bound blows up and the guard stops the run."""
    monkeypatch.setattr(solver_mod, "stability_bound", lambda *a, **k: (1.0, "test"))
    p = es.Parameters(dt=2e-3, output_interval=2e-3)
    with pytest.raises(DivergenceError):
        es.simulate("stationary-top", p, duration=20.0)


def _parked_inputs(l0, **overrides):
    def fn(t):
        out = np.zeros((t.size, 7))
        out[:, 2] = l0
        for col, value in overrides.items():
            out[:, int(col[1:])] = value(t) if callable(value) else value
        return out
    return fn


@pytest.mark.parametrize("column,value,name", [
    ("c0", np.nan, "building.y_roof"),
    ("c1", np.inf, "building.v_roof"),
    ("c2", 500.0, "drive.l"),
    ("c2", 1.0, "drive.l"),
    ("c3", 100.0, "drive.v"),
    ("c4", 10.0, "drive.a"),
    ("c5", np.nan, "actuator.F"),
])
def test_bad_inputs_are_refused_with_their_name(column, value, name):
    """NaN sway, a rope outside the hoistway, v above the critical speed, a >= g: a clear error naming the input."""
    p = es.Parameters()
    l0 = p.rope_length_at_landing(28)
    s = Solver(p, l0, (l0, l0))
    with pytest.raises((InputError, ValueError), match=name.replace(".", r"\.")):
        s.run(0.1, _parked_inputs(l0, **{column: value}))


def test_nan_in_a_tabulated_sway_is_refused():
    """A sway time series with NaN is refused when it is built, naming the sample."""
    with pytest.raises(ValueError, match=r"y\[2\]"):
        es.TabulatedSway([0.0, 1.0, 2.0], [0.0, 0.1, np.nan])


def test_rope_length_outside_hoistway_refused_at_start():
    """A car placed above the top landing is refused before anything runs."""
    p = es.Parameters()
    with pytest.raises(ValueError, match="drive.l"):
        Solver(p, 2.0)


def test_chunked_run_equals_single_run():
    """Running in several pieces gives bit-identical results to one piece (state fully carried)."""
    p = es.Parameters()
    sc = es.experiment("up-5", p, duration=8.0)
    inp0 = sc.inputs(np.array([0.0]))[0]
    one = Solver(p, inp0[2], sc.l_range, inputs0=inp0)
    r1 = one.run(8.0, sc.inputs)
    two = Solver(p, inp0[2], sc.l_range, inputs0=inp0)
    r2 = np.vstack([two.run(3.0, sc.inputs), two.run(8.0, sc.inputs, chunk_steps=700)])
    np.testing.assert_array_equal(r1, r2)
    state = one.get_state()
    np.testing.assert_array_equal(state["X"], two.get_state()["X"])


def test_automatic_step_follows_the_rope_length_block_by_block():
    """dt = 0: each 2 s block takes the largest safe step for its rope lengths (0.5 ms low in the shaft, less at
    the 17.4 m rope at the top of up-5); every step divides the output interval and lies within its block's bound."""
    from elevator_sway.solver import ADAPT_BLOCK, K_DT, stability_bound

    p = es.Parameters()
    sc = es.experiment("up-5", p)
    inp0 = sc.inputs(np.array([0.0]))[0]
    s = Solver(p, inp0[2], sc.l_range, inputs0=inp0)
    steps = []
    while s.time < sc.duration - 1e-9:
        t_block = s.time
        s.run(min(sc.duration, t_block + ADAPT_BLOCK), sc.inputs)
        dt = s.carry[K_DT]
        l = sc.inputs(np.linspace(t_block, s.time, 50))[:, 2]
        bound, _ = stability_bound(p, s.model, l.min(), l.max())
        assert dt <= bound
        k = p.output_interval / dt
        assert abs(k - round(k)) < 1e-9
        steps.append(dt)
    assert steps[0] == p.dt_cap and min(steps) < 0.8 * p.dt_cap
    assert s.dt == min(steps)  # reported: the smallest step used
