"""The nonlinear plant inside python-control (elevator_sway.plant)."""
import control as ct
import numpy as np
import pytest

import elevator_sway as es
from elevator_sway import linear
from elevator_sway.fmu.components import ElevatorComponent
from elevator_sway.plant import PLANT_OUTPUTS, plant

P = es.Parameters()


def _closed_loop(pl, k, dt):
    """The plant with a static guide stiffness actuator_F = -k car_y [N/m], closed by name."""
    ctrl = ct.ss([], [], [], [[-k]], dt=dt, inputs="car_y", outputs="actuator_F", name="ctrl")
    return ct.interconnect([pl, ctrl], inputs=["actuator_M"], outputs=["rope_y_mid", "car_y", "actuator_F"],
                           connections=[["elevator.actuator_F", "ctrl.actuator_F"], ["ctrl.car_y", "elevator.car_y"]],
                           check_unused=False)


def test_plant_in_input_output_response_is_the_component_stepped_by_hand():
    """python-control's loop over the plant gives, bit for bit, what the co-simulation component gives when it
    is stepped directly with the experiment's inputs: the state round trip and the time handling add nothing."""
    dt = 0.01
    pl = plant(P, dt=dt, experiment="up-5")
    T = np.arange(0.0, 8.0 + dt / 2, dt)
    F = 300.0 * np.sin(2 * np.pi * 0.7 * T)
    res = ct.input_output_response(pl, T, [F, np.zeros_like(T)], X0=pl.x0)
    scenario = es.experiment("up-5", P)
    comp = ElevatorComponent(P, scenario.inputs([0.0])[0])
    rows = [np.array(list(comp.outputs.values())[1:])]
    for k, t in enumerate(T[:-1]):
        u = scenario.inputs([t])[0]
        u[5] = F[k]
        comp.step(comp.time, dt, u)
        rows.append(np.array(list(comp.outputs.values())[1:]))
    np.testing.assert_array_equal(res.outputs.T, np.array(rows))
    assert res.output_labels == list(PLANT_OUTPUTS) and "rope_y_mid" in PLANT_OUTPUTS


def test_sampled_guide_feedback_converges_to_the_solvers_continuous_feedback():
    """actuator_F = -k car_y through interconnect, against Scenario(feedback=...) with the same gain in the
    monolithic solver (applied inside every Zhai step). The plant samples and holds the force over dt, so the
    two differ by the sampling; the difference shrinks as dt does (measured over 30 s: car_y peak 2.3 % at
    10 ms, 0.45 % at 2.5 ms, 0.17 % at the Zhai step)."""
    k = 2.0e4
    som = linear.second_order_model(P, P.rope_length_at_landing(1))
    n, lay = som.K.shape[0], som.info["layout"]
    gain = np.zeros((2, 2 * n))
    gain[0, lay.car_y] = k
    scenario = es.experiment("stationary-bottom", P, duration=20.0)
    scenario.feedback = (gain, som.info["equilibrium"])
    mono = es.simulate(scenario, P)
    want_car, want_rope = np.abs(mono["car.y"]).max(), np.abs(mono["rope.y_mid"]).max()
    diffs = []
    for dt in (0.01, 0.0025):
        pl = plant(P, dt=dt, duration=20.0)
        T = np.arange(0.0, 20.0 + dt / 2, dt)
        y = ct.input_output_response(_closed_loop(pl, k, dt), T, 0.0, X0=pl.x0).outputs
        assert abs(np.abs(y[0]).max() / want_rope - 1) < 2e-3
        diffs.append(abs(np.abs(y[1]).max() / want_car - 1))
    assert diffs[1] < 0.01 and diffs[1] < diffs[0] / 2, diffs


def test_external_sway_inputs_drive_the_plant():
    """With external_sway the roof motion is an input: fed the experiment's own sine, the plant gives what the
    plant with the experiment's sway gives, bit for bit."""
    dt = 0.01
    ext, own = plant(P, dt=dt, external_sway=True), plant(P, dt=dt)
    assert ext.input_labels == ["building_y_roof", "building_v_roof", "actuator_F", "actuator_M"]
    T = np.arange(0.0, 6.0 + dt / 2, dt)
    y_roof, v_roof = own.scenario.sway.evaluate(T)
    zero = np.zeros_like(T)
    y_ext = ct.input_output_response(ext, T, [y_roof, v_roof, zero, zero], X0=ext.x0).outputs
    y_own = ct.input_output_response(own, T, [zero, zero], X0=own.x0).outputs
    np.testing.assert_array_equal(y_ext, y_own)
    assert np.abs(y_own[PLANT_OUTPUTS.index("rope_y_mid")]).max() > 1e-3  # the sway did move the rope


def test_plant_refuses_a_bad_sampling_time():
    with pytest.raises(ValueError, match="dt"):
        plant(P, dt=0.0)
