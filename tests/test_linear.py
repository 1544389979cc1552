"""Linearised models (linear.py): against the nonlinear time-domain model, the string, the rigid car, a sine run."""
import numpy as np
import pytest

import elevator_sway as es
from elevator_sway import linear, rope
from elevator_sway.solver import COLUMNS, Solver

P = es.Parameters()
COL = {n: i for i, n in enumerate(COLUMNS)}


def _peak_frequency(t, x, f_guess):
    """Frequency [Hz] of the spectral peak near f_guess (Hann window, 16x zero padding, parabolic refinement)."""
    x = (x - x.mean()) * np.hanning(x.size)
    n = 16 * x.size
    spec = np.abs(np.fft.rfft(x, n))
    freq = np.fft.rfftfreq(n, t[1] - t[0])
    band = (freq > 0.7 * f_guess) & (freq < 1.3 * f_guess)
    k = np.flatnonzero(band)[np.argmax(spec[band])]
    a, b, c = np.log(spec[k - 1:k + 2])
    return freq[k] + 0.5 * (a - c) / (a - 2 * b + c) * (freq[1] - freq[0])


@pytest.mark.parametrize("landing", [1, 28, 50])
def test_linear_rope_frequency_matches_nonlinear_free_vibration(landing):
    """Free vibration of the nonlinear model from a small rope displacement: FFT peak within 1 % of the linear mode."""
    p = P.replace(A_roof=0.0)
    l0 = p.rope_length_at_landing(landing)
    modes = linear.modal_analysis(linear.linear_model(p, l0))
    f_lin = next(m.frequency for m in modes if m.rope > 0.5)
    s = Solver(p, l0, (l0, l0))
    xi = np.arange(1, p.n_rope_segments) / p.n_rope_segments
    s.X[s.layout.rope] += 0.01 * np.sin(np.pi * xi)  # 1 cm half-sine: the rollers stay in their linear range
    duration = max(40.0, 25.0 / f_lin)
    rec = s.run(duration, lambda t: np.tile([0.0, 0.0, l0, 0.0, 0.0, 0.0, 0.0], (t.size, 1)))
    assert rec[:, [COL["shoe.F_UL"], COL["shoe.F_LL"]]].min() > 0  # no lift-off: a linear test
    f_fft = _peak_frequency(rec[:, 0], rec[:, COL["rope.y_mid"]], f_lin)
    assert abs(f_fft / f_lin - 1) < 0.01, (landing, f_fft, f_lin)


@pytest.mark.parametrize("l", [167.4, 86.4, 40.0])
def test_rope_modes_against_the_variable_tension_string(l):
    """Rope-dominated modes of the coupled model sit within 2 % of the clamped variable-tension string (Bessel).

    The fundamental within 1 %. String modes within 15 % of a car mode (1.04 and 1.7 Hz) veer with it and are
    left out; the others still feel the car a little (a free, not clamped, rope end).
    """
    all_modes = linear.modal_analysis(linear.linear_model(P, l))
    car_f = [m.frequency for m in all_modes if m.car_y + m.car_theta > 0.5]
    modes = [m for m in all_modes if m.rope > 0.95]
    checked = 0
    for k, f_string in enumerate(rope.string_frequencies(l, P.m_car, P.rho, P.g, 3)):
        if min(abs(f_string / fc - 1) for fc in car_f) < 0.15:
            continue
        nearest = min(modes, key=lambda m: abs(m.frequency - f_string))
        assert abs(nearest.frequency / f_string - 1) < (0.01 if k == 0 else 0.02), (l, f_string, nearest)
        checked += 1
    assert checked >= 1


def test_car_modes_against_rigid_car_on_four_shoe_springs():
    """Car modes at the top landing (rope modes far above) match a rigid car on four roller springs within 3 %.

    Hand model: lateral stiffness 4 k_e plus the short rope's pull T/l at the hitch; rotation 2 k_e (h_T^2 + h_B^2)
    plus the hitch moment T h_T and the rope's T h_T^2 / l; rails rigid (they add a little flexibility in series).
    """
    l = P.rope_length_at_landing(55)
    T = P.m_car * P.g
    k = P.k_e
    K = np.array([[4 * k + T / l, 2 * k * (P.h_T - P.h_B) + T * P.h_T / l],
                  [2 * k * (P.h_T - P.h_B) + T * P.h_T / l, 2 * k * (P.h_T**2 + P.h_B**2) + T * P.h_T + T * P.h_T**2 / l]])
    M = np.diag([P.m_car, P.J_car])
    f_hand = np.sort(np.sqrt(np.linalg.eigvals(np.linalg.solve(M, K)).real)) / (2 * np.pi)
    modes = linear.modal_analysis(linear.linear_model(P, l))
    f_y = next(m.frequency for m in modes if m.car_y > 0.5)
    f_th = next(m.frequency for m in modes if m.car_theta > 0.5)
    assert abs(f_y / f_hand[0] - 1) < 0.03, (f_y, f_hand)
    assert abs(f_th / f_hand[1] - 1) < 0.03, (f_th, f_hand)
    assert f_y < f_hand[0] and f_th < f_hand[1]  # the rails' flexibility softens, never stiffens


@pytest.mark.parametrize("f", [0.3, 0.75])
def test_frequency_response_against_steady_sine_run(f):
    """|H| and phase of rope.y_mid and car.a_y per y_roof at 86.4 m match a steady sinusoidal nonlinear run (2 %)."""
    l0 = P.rope_length_at_landing(28)
    amp = 0.005  # a small sway: the shoes stay linear
    w = 2 * np.pi * f
    ramp = 20.0

    def sway(t):
        env = np.clip(t / ramp, 0, 1) ** 2 * (3 - 2 * np.clip(t / ramp, 0, 1))  # smooth start: no ringing modes
        denv = np.where(t < ramp, 6 * (t / ramp) * (1 - t / ramp) / ramp, 0.0)
        return amp * env * np.sin(w * t), amp * (denv * np.sin(w * t) + env * w * np.cos(w * t))

    t_s = np.arange(0, 121, 0.001)
    y_s, v_s = sway(t_s)
    scenario = es.Scenario(es.TabulatedSway(t_s, y_s, v_s), es.ParkedDrive(l0), 120.0)
    res = es.simulate(scenario)
    m = res.time > 80.0
    t = res.time[m]
    basis = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t)])
    ss = linear.linearize(P, l0)
    H = ss(1j * w)
    for name in ("rope.y_mid", "car.a_y"):
        coef, *_ = np.linalg.lstsq(basis, res[name][m], rcond=None)
        measured = (coef[0] + 1j * coef[1]) / amp  # response = Im(H e^{iwt}) for input sin(wt)
        predicted = H[linear.signal_index(linear.OUTPUT_NAMES, name), 0]
        assert abs(abs(measured) / abs(predicted) - 1) < 0.02, (name, f, measured, predicted)
        assert abs(np.angle(measured / predicted)) < 0.02, (name, f, np.angle(measured / predicted))


def test_linearize_contract_and_export(tmp_path):
    """linearize returns a control.StateSpace with the named inputs/outputs; the .npz export round-trips."""
    import control

    sys_l = linear.linearize(P, 167.4)
    assert isinstance(sys_l, control.StateSpace)
    assert sys_l.input_labels == list(linear.INPUT_NAMES)
    assert sys_l.output_labels == list(linear.OUTPUT_NAMES)
    assert sys_l.state_labels[0] == "rope_q1" and "car_theta_dot" in sys_l.state_labels
    lin = linear.linear_model(P, 167.4)
    lin.save_npz(tmp_path / "m.npz")
    with np.load(tmp_path / "m.npz", allow_pickle=False) as d:
        np.testing.assert_array_equal(d["A"], lin.A)
        assert list(d["inputs"]) == list(linear.INPUT_NAMES)
    # stable: every eigenvalue in the left half plane (damped system at rest)
    assert np.linalg.eigvals(lin.A).real.max() < 0


def test_linearize_refuses_rope_outside_hoistway():
    """A rope length outside the hoistway is refused, naming drive.l."""
    with pytest.raises(ValueError, match="drive.l"):
        linear.linearize(P, 500.0)


def test_a_speed_at_the_ropes_critical_speed_is_refused_naming_it():
    from elevator_sway.rope import critical_speed

    v_crit = critical_speed(100.0, 0.0, P.m_car, P.rho, P.g)
    linear.linear_model(P, 100.0, v=0.9 * v_crit)  # below it: a model
    with pytest.raises(ValueError, match=r"drive.v = .* reaches the rope's critical speed 91.1"):
        linear.linear_model(P, 100.0, v=1.01 * v_crit)
    with pytest.raises(ValueError, match=r"drive.a = 10.0 m/s2 is outside \(-g, g\)"):
        linear.linear_model(P, 100.0, a=10.0)
