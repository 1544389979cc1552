"""The linear model as a first-class python-control object, and the reduced models for controller design.

Each python-control operation is checked against something computed another way: the closed loop against
the loop algebra on the open-loop frequency responses, the modes against the rope-car eigenproblem of
:mod:`elevator_sway.resonance`, the linear time response against the nonlinear solver.
"""
import control as ct
import numpy as np
import pytest
import scipy.io

import elevator_sway as es
from elevator_sway import linear, reduction, resonance

P = es.Parameters()
L_BOTTOM = P.rope_length_at_landing(1)


@pytest.fixture(autouse=True, scope="module")
def _one_blas_thread():
    with linear.single_blas_thread():  # dense 954-state solves contend badly on a busy 2-core machine
        yield


@pytest.fixture(scope="module")
def full_bottom():
    return linear.linear_model(P, L_BOTTOM)


@pytest.fixture(scope="module")
def elevator(full_bottom):
    return full_bottom.to_statespace()


def _at(sys, f_hz):
    return np.asarray(sys(2j * np.pi * f_hz))


def test_indexing_by_name_is_the_full_models_entry(elevator):
    sub = elevator[["rope_y_mid", "car_a_y"], ["building_y_roof"]]
    assert sub.output_labels == ["rope_y_mid", "car_a_y"] and sub.input_labels == ["building_y_roof"]
    H = _at(elevator, 0.3)
    np.testing.assert_allclose(_at(sub, 0.3)[:, 0], H[[0, 3], 0], rtol=1e-6)  # solve conditioning
    assert elevator.name == "elevator"


def test_interconnect_with_a_dynamic_controller_matches_the_loop_algebra(elevator):
    """car_a_y -> C(s) -> actuator_F, closed by name through interconnect; checked against
    T = P_yw + P_yu C P_aw / (1 - P_au C) from the open-loop responses at three frequencies."""
    ctrl = ct.tf([-2000.0], [1.0 / (2 * np.pi * 2.0), 1.0], inputs="car_a_y", outputs="actuator_F", name="ctrl")
    loop = ct.interconnect([elevator, ctrl], inputs=["building_y_roof"], outputs=["rope_y_mid", "car_a_y"],
                           connections=[["elevator.actuator_F", "ctrl.actuator_F"], ["ctrl.car_a_y", "elevator.car_a_y"]],
                           check_unused=False)
    for f in (0.27, 1.0, 3.0):
        H = _at(elevator, f)
        c = complex(np.squeeze(_at(ctrl, f)))
        w, u = 0, 1  # inputs building_y_roof, actuator_F
        a = 3        # output car_a_y
        loop_a = H[a, w] / (1 - H[a, u] * c)
        for row, o in enumerate((0, 3)):
            want = H[o, w] + H[o, u] * c * loop_a
            np.testing.assert_allclose(_at(loop, f)[row, 0], want, rtol=1e-6)


def test_feedback_of_a_subsystem_matches_the_formula(elevator):
    sub = elevator[["car_y"], ["actuator_F"]]
    k = 2.0e4  # N/m: a guide stiffening the car
    closed = ct.feedback(sub, k)
    for f in (0.5, 1.2):
        h = complex(_at(sub, f).squeeze())
        np.testing.assert_allclose(complex(_at(closed, f).squeeze()), h / (1 + k * h), rtol=1e-8)


def test_damp_and_frequency_response_agree_with_the_rope_car_modes():
    """ct.damp on the rope-car model and the resonance module's symmetric eigenproblem give the same lowest
    frequencies; the bode magnitude at a mode equals the modal response map."""
    som = linear.second_order_model(P, 86.4)
    rc = linear.reduced_model(som).first_order().to_statespace()
    wn, zeta, poles = ct.damp(rc, doprint=False)
    f_damp = np.unique(np.round(wn / (2 * np.pi), 9))[:4]
    pm = resonance.position_modes(P, 86.4)
    np.testing.assert_allclose(f_damp, pm.frequency[:4], rtol=2e-3)  # damped vs undamped modal: zeta ~ 1 %
    sub = rc[["rope_y_mid"], ["building_y_roof"]]
    f = np.array([0.2, 0.8, 2.5])
    mag = sub.frequency_response(2 * np.pi * f).magnitude.squeeze()
    np.testing.assert_allclose(mag, resonance.response_map([pm], f, "rope.y_mid")[0], rtol=5e-3)


def test_forced_response_agrees_with_the_nonlinear_model_in_the_linear_range(full_bottom):
    """The paper's sway at the bottom landing: the linear model's rope peak within 1 % of the nonlinear one."""
    red = reduction.modal_truncation(full_bottom, tol=0.01)
    sys = red.to_statespace()[["rope_y_mid"], ["building_y_roof"]]
    t = np.arange(0.0, 120.0, 0.005)
    y = ct.forced_response(sys, t, P.A_roof * np.sin(2 * np.pi * t / P.T1)).outputs
    nonlinear = es.simulate("stationary-bottom", P)
    lin_peak, nl_peak = np.abs(y).max(), np.abs(nonlinear["rope.y_mid"]).max()
    assert abs(lin_peak / nl_peak - 1) < 0.01, (lin_peak, nl_peak)


@pytest.mark.parametrize("landing", [1, 28, 50])
def test_modal_truncation_meets_two_percent_with_few_states(landing):
    """<= 40 states within 2 % over 0.05-5 Hz at landings 28 and 50; at the bottom landing 20 rope/car modes
    lie in the band and the 21st at 5.09 Hz: 40 states give 2.0-2.5 %, and the tol=2 % model has 42."""
    lin = linear.linear_model(P, P.rope_length_at_landing(landing))
    chan = dict(inputs=["building_y_roof", "actuator_F"], outputs=["rope_y_mid", "car_y", "car_a_y"])
    if landing == 1:
        red40 = reduction.modal_truncation(lin, 40, **chan)
        assert 0.02 < red40.info["reduction"]["error"]["max"] < 0.025
        red = reduction.modal_truncation(lin, tol=0.02, **chan)
        assert red.A.shape[0] <= 42
    else:
        red = reduction.modal_truncation(lin, 30, **chan)
    assert red.info["reduction"]["error"]["max"] <= 0.02
    # the error measure, checked with python-control's own evaluation of both models at the mode peaks
    full_ss, red_ss = lin.to_statespace(), red.to_statespace()
    f = np.array(red.info["reduction"]["mode_frequencies"])
    f = f[(f > 0.05) & (f < 5.0)][:6]
    for o in chan["outputs"]:
        for i in chan["inputs"]:
            H = full_ss[[o], [i]].frequency_response(2 * np.pi * f).complex.squeeze()
            Hr = red_ss[[o], [i]].frequency_response(2 * np.pi * f).complex.squeeze()
            k = chan["outputs"].index(o), chan["inputs"].index(i)
            peak = np.abs(H).max()
            assert np.abs(Hr - H).max() / peak <= red.info["reduction"]["error"]["error"][k] * (1 + 1e-6) + 1e-12


def test_balanced_truncation_reports_its_error_and_bound():
    pytest.importorskip("slycot")
    lin = linear.linear_model(P, P.rope_length_at_landing(28))
    red = reduction.balanced_truncation(lin, 30)
    info = red.info["reduction"]
    assert red.A.shape == (30, 30) and red.input_names == list(reduction.DESIGN_INPUTS)
    assert np.linalg.eigvals(red.A).real.max() < 0
    pre = reduction.modal_truncation(lin, info["prereduced_states"])  # the pre-reduction's own error
    assert info["error"]["max"] <= info["bound"] + pre.info["reduction"]["error"]["max"] + 1e-9


def test_exports_hold_names_units_and_operating_point(tmp_path, full_bottom):
    red = reduction.modal_truncation(full_bottom, 20)
    red.save_mat(tmp_path / "m.mat")
    red.save_npz(tmp_path / "m.npz")
    m = scipy.io.loadmat(tmp_path / "m.mat")
    np.testing.assert_array_equal(m["A"], red.A)
    assert [str(x[0]) for x in m["outputs"].ravel()] == list(linear.OUTPUT_NAMES)
    assert [str(x[0]) for x in m["input_signals"].ravel()] == list(linear.INPUT_SIGNALS)
    assert float(m["l"].squeeze()) == pytest.approx(L_BOTTOM)
    with np.load(tmp_path / "m.npz", allow_pickle=False) as d:
        assert list(d["output_units"]) == list(linear.OUTPUT_UNITS)
        assert list(d["states"])[:2] == ["m1_re", "m1_im"]


def test_bad_reduction_requests_are_refused_naming_the_argument(full_bottom):
    with pytest.raises(ValueError, match="n_states"):
        reduction.modal_truncation(full_bottom, 0)
    with pytest.raises(ValueError, match="band"):
        reduction.modal_truncation(full_bottom, 10, band=(5.0, 1.0))
    with pytest.raises(ValueError, match="method"):
        reduction.reduce(full_bottom, 10, method="hankel")
    with pytest.raises(ValueError, match="unknown signal"):
        reduction.modal_truncation(full_bottom, 10, outputs=["rope_y_max"])


def test_linearize_family_shares_states_and_equals_single_linearisations():
    fam = linear.linearize_family(P, landings=[1, 28, 50], condense_rails=True)
    assert len({tuple(s.state_labels) for s in fam}) == 1 and fam[0].nstates == 2 * (P.n_rope_segments + 1)
    assert [s.l for s in fam] == [P.rope_length_at_landing(k) for k in (1, 28, 50)]
    one = linear.reduced_model(linear.second_order_model(P, fam[1].l)).first_order().to_statespace()
    np.testing.assert_array_equal(fam[1].A, one.A)
    full = linear.linearize_family(P, rope_lengths=[100.0])[0]
    np.testing.assert_array_equal(full.B, linear.linearize(P, 100.0).B)
    with pytest.raises(ValueError, match="landings"):
        linear.linearize_family(P, landings=[0])


def test_the_reduced_models_projection_maps_the_full_state(full_bottom):
    """Pi A = A_r Pi and Pi B = B_r: a gain designed on the reduced model acts on the full state as K Pi."""
    red = reduction.modal_truncation(full_bottom, 20)
    Pi = red.info["reduction"]["projection"]()
    np.testing.assert_allclose(Pi @ full_bottom.B, red.B, atol=1e-9 * np.abs(red.B).max())
    np.testing.assert_allclose(Pi @ full_bottom.A, red.A @ Pi, atol=1e-9 * np.abs(red.A @ Pi).max())
