"""The assembled coupled system: equilibrium, symmetry, conservation (system.py, solver.py)."""
import numpy as np
import pytest

from elevator_sway import Parameters, rail, system
from elevator_sway.solver import Solver


def _parked_solver(params, landing):
    l0 = params.rope_length_at_landing(landing)
    return Solver(params, l0, (l0, l0)), l0


@pytest.mark.parametrize("landing", [1, 28, 55])
def test_initial_state_is_static_equilibrium(landing):
    """At t = 0 the preloaded system is at rest: every acceleration vanishes (no 26-47 Hz rail transient)."""
    s, _ = _parked_solver(Parameters(), landing)
    assert np.abs(s.A).max() < 1e-9
    # the rails carry the preload: each shoe pushes (a little less than) f0
    forces = s.shoes[:, system.S_FORCE]
    assert np.all(forces > 0.8 * 120.0) and np.all(forces <= 120.0)
    np.testing.assert_allclose(forces[0], forces[1], rtol=1e-12)  # left and right shoes balance


def test_preload_deflects_bottom_overhang_about_0_6_mm():
    """MODEL.md §6: at the bottom landing the lower shoes sit on the free overhang (z = 0) and deflect it ~0.6 mm."""
    p = Parameters()
    s, l0 = _parked_solver(p, 1)
    rm = rail.rail_model(p)
    z_low = p.H - l0 - p.h_T - p.h_B
    assert z_low == pytest.approx(0.0, abs=1e-9)
    w_left = rm.mode_shapes([z_low])[0] @ s.X[s.layout.rail_left]
    # kept modes plus residual flexibility times the shoe force on the rail (-F)
    w_left -= rm.residual_flexibility([z_low])[0] * s.shoes[2, system.S_FORCE]
    assert -0.8e-3 < w_left < -0.4e-3  # the left rail is pushed to -y (away from the car)
    # an independent estimate: point flexibility at z = 0 (~1/2e5 m/N) times the lower shoe force
    estimate = -rm.static_flexibility([0.0])[0] * s.shoes[2, system.S_FORCE]
    assert w_left == pytest.approx(estimate, rel=0.05)  # the upper shoe, 3.6 m away, adds a little


def test_mirror_symmetry():
    """Mirroring the sway (Y -> -Y) mirrors the response: y_c -> -y_c, left <-> right shoes."""
    p = Parameters(A_roof=0.05)
    l0 = p.rope_length_at_landing(28)
    runs = []
    for sign in (1.0, -1.0):
        s = Solver(p, l0, (l0, l0))

        def inputs(t, sign=sign):
            out = np.zeros((t.size, 7))
            out[:, 0] = sign * p.A_roof * np.sin(2 * np.pi * t / p.T1)
            out[:, 1] = sign * p.A_roof * 2 * np.pi / p.T1 * np.cos(2 * np.pi * t / p.T1)
            out[:, 2] = l0
            return out

        runs.append(s.run(10.0, inputs))
    a, b = runs
    np.testing.assert_allclose(a[:, 2], -b[:, 2], atol=1e-12)  # car.y
    np.testing.assert_allclose(a[:, 5], b[:, 6], rtol=1e-9, atol=1e-9)  # F_UL(+) = F_UR(-)
    np.testing.assert_allclose(a[:, 7], b[:, 8], rtol=1e-9, atol=1e-9)  # F_LL(+) = F_LR(-)


def _free_vibration(params, landing, car_velocity, duration, chunk=0.25):
    s, l0 = _parked_solver(params, landing)
    s.V[s.layout.car_y] = car_velocity
    s.V[s.layout.car_theta] = 0.5 * car_velocity
    inp = np.array([0.0, 0.0, l0, 0.0, 0.0, 0.0, 0.0])
    e0 = system.energy(s.X, s.V, inp, s.model)["total"]
    energies, records = [], []
    while s.time < duration - 1e-9:
        records.append(s.run(s.time + chunk, lambda t: np.tile(inp, (t.size, 1))))
        energies.append(system.energy(s.X, s.V, inp, s.model)["total"])
    return e0, np.array(energies), np.vstack(records), s


def test_undamped_system_conserves_energy_in_the_linear_range():
    """No damping, no sway: a small free vibration of rope, car, shoes and rails keeps its energy (< 1e-4)."""
    p = Parameters(c_rope=0.0, zeta_rail=0.0, c_sr=0.0, A_roof=0.0)
    e0, energies, rec, s = _free_vibration(p, 28, 0.01, 10.0)
    assert rec[:, 9:13].max() == 0.0 and s.carry[2] == 0  # no plate contact, no splits: linear range
    assert np.abs(energies - e0).max() / e0 < 1e-4


def test_undamped_system_with_impacts_conserves_energy():
    """Undamped with lift-off and retainer-plate impacts (hundreds of splits): energy error stays below 3 %.

    N = 50 keeps the shortest rope waves at omega dt < 1, where the Zhai velocity is a fair energy probe.
    """
    p = Parameters(c_rope=0.0, zeta_rail=0.0, c_sr=0.0, A_roof=0.0, n_rope_segments=50)
    e0, energies, rec, s = _free_vibration(p, 55, 0.05, 20.0)
    assert rec[:, 9:13].max() > 500.0  # plate impacts happened
    assert s.carry[2] > 200  # and steps were split at breakpoints
    drift = np.abs(energies - e0).max() / e0
    assert drift < 0.03
    # halving dt shrinks the error: it is discretisation error, not energy from nowhere
    e0h, energies_h, _, _ = _free_vibration(p.replace(dt=2.5e-4), 55, 0.05, 20.0)
    assert np.abs(energies_h - e0h).max() / e0h < 0.5 * drift


def test_damping_only_removes_energy():
    """With the Table 1 damping and no sway, the energy of a free vibration never rises."""
    p = Parameters(A_roof=0.0)
    e0, energies, _, _ = _free_vibration(p, 28, 0.02, 10.0)
    assert np.all(np.diff(np.concatenate([[e0], energies])) <= 1e-9 * e0)
    assert energies[-1] < 0.9 * e0


def test_model_without_residual_flexibility_is_also_conservative():
    """The kept-modes-only rail (rail_residual_flexibility = False) is conservative too, in the linear range."""
    p = Parameters(c_rope=0.0, zeta_rail=0.0, c_sr=0.0, A_roof=0.0, rail_residual_flexibility=False)
    e0, energies, rec, _ = _free_vibration(p, 28, 0.01, 5.0)
    assert rec[:, 9:13].max() == 0.0
    assert np.abs(energies - e0).max() / e0 < 1e-4


def test_state_feedback_of_the_active_guides():
    """A zero feedback gain changes nothing (bit for bit); a velocity gain on the car is a damper on it."""
    import elevator_sway as es

    p = Parameters(A_roof=0.0)
    l0 = p.rope_length_at_landing(28)
    n = system.layout(p.n_rope_segments, p.n_rail_modes).size
    X_ref = system.static_equilibrium(p, system.build_model(p), l0)

    def kicked(feedback):
        s = Solver(p, l0, (l0, l0), feedback=feedback)
        s.V[s.layout.car_y] = 0.02
        return s.run(5.0, lambda t: np.tile([0.0, 0.0, l0, 0.0, 0.0, 0.0, 0.0], (t.size, 1)))

    free = kicked(None)
    np.testing.assert_array_equal(kicked((np.zeros((2, 2 * n)), X_ref)), free)
    gain = np.zeros((2, 2 * n))
    c = 2 * 0.3 * np.sqrt(4 * p.k_e * p.m_car)  # 30 % of critical for the car on its rollers
    gain[0, n + system.layout(p.n_rope_segments, p.n_rail_modes).car_y] = c
    damped = kicked((gain, X_ref))
    late = damped[:, 0] > 3.0
    assert np.abs(damped[late, 2]).max() < 0.3 * np.abs(free[late, 2]).max()
    with pytest.raises(ValueError, match="feedback gain"):
        Solver(p, l0, (l0, l0), feedback=(np.zeros((2, 3)), X_ref))
    assert es.Scenario.__dataclass_fields__["feedback"].default is None
