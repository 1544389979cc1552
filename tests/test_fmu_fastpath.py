"""The FMUs' compiled fast path (fmu/fastpath.py, the C shim): same numbers as Python, engaged, and still safe."""
from __future__ import annotations

import ctypes

import numpy as np
import pytest

from elevator_sway.fmu.fastpath import ArrayTable
from elevator_sway.fmu.master import FMUInstance, cosimulate
from elevator_sway.fmu.slave import PYTHON_STEPS, VariableStore

pytest.importorskip("fmpy")

FMI_OK, FMI_ERROR = 0, 3


def _python_steps(inst: FMUInstance) -> int:
    return int(inst.fmu.getInteger([inst.variables[PYTHON_STEPS].valueReference])[0])


def _raw_set(inst: FMUInstance, name: str, value: float) -> int:
    vr = (ctypes.c_uint * 1)(inst.variables[name].valueReference)
    return inst._raw("fmi2SetReal")(inst.fmu.component, vr, 1, (ctypes.c_double * 1)(value))


def _raw_step(inst: FMUInstance, t: float, h: float) -> int:
    return inst._raw("fmi2DoStep")(inst.fmu.component, t, h, 1)


@pytest.mark.parametrize("name, duration", [("up-5", 12.0), ("stationary-top", 3.0)])
def test_fast_path_and_python_path_give_bit_identical_cosimulations(fmu_dir, monkeypatch, name, duration):
    # up-5 moves: the fast path declines at every new 0.5 m cell of rope length (a stability bound to compute),
    # so its run alternates between the two paths
    fast = cosimulate(name, duration=duration, fmu_dir=fmu_dir, progress=False)
    monkeypatch.setenv("ELEVATOR_SWAY_FMU_FASTPATH", "0")
    slow = cosimulate(name, duration=duration, fmu_dir=fmu_dir, progress=False)
    assert fast.data.shape == slow.data.shape
    assert np.array_equal(fast.data, slow.data)
    assert fast.dt == slow.dt


@pytest.mark.parametrize("fmu, parameters", [("ElevatorRopeCarRail", {}), ("BuildingSway", {"excitation": 2}),
                                             ("ElevatorDrive", {})])
@pytest.mark.parametrize("enabled", [True, False])
def test_fast_path_takes_the_steps_unless_switched_off(fmu_dir, monkeypatch, fmu, parameters, enabled):
    if not enabled:
        monkeypatch.setenv("ELEVATOR_SWAY_FMU_FASTPATH", "0")
    with FMUInstance(fmu_dir / f"{fmu}.fmu", "x") as inst:
        inst.initialise(0.0, parameters)
        for k in range(200):
            inst.do_step(k * 0.01, 0.01)
        # BuildingSway's first modal step computes its propagator in Python; the elevator parked at one
        # rope length has its stability bound from the start
        python_steps = _python_steps(inst)
        if enabled:
            assert python_steps == (1 if fmu == "BuildingSway" else 0)
        else:
            assert python_steps == 200


def test_fast_path_refuses_bad_values_with_the_pythons_message(fmu_dir):
    with FMUInstance(fmu_dir / "ElevatorRopeCarRail.fmu", "e") as e:
        e.initialise(0.0)
        assert _raw_step(e, 0.0, 0.01) == FMI_OK
        assert _python_steps(e) == 0  # armed
        assert _raw_set(e, "building.y_roof", 20.0) == FMI_ERROR
        assert "building.y_roof = 20.0 m is outside its range [-10, 10] m" in e.last_error()
        assert _raw_step(e, 0.01, 0.01) == FMI_ERROR  # stays failed: the fast path does not step a failed instance
    with FMUInstance(fmu_dir / "ElevatorRopeCarRail.fmu", "e") as e:
        e.initialise(0.0)
        assert _raw_step(e, 0.0, 0.01) == FMI_OK
        assert _raw_set(e, "drive.a", float("inf")) == FMI_ERROR
        assert "drive.a = inf m/s2 is not finite" in e.last_error()


def test_divergence_on_the_fast_path_is_reported_as_fmi2error(fmu_dir):
    with FMUInstance(fmu_dir / "ElevatorRopeCarRail.fmu", "e") as e:
        e.initialise(0.0)
        assert _raw_step(e, 0.0, 0.01) == FMI_OK
        assert _raw_set(e, "actuator.F", 1e9) == FMI_OK  # no range: a 1 GN push throws the car off the rails
        status = [_raw_step(e, 0.01 * (k + 1), 0.01) for k in range(20)]
        assert FMI_ERROR in status
        assert "diverged" in e.last_error() and "beyond physical bounds" in e.last_error()
        assert status[status.index(FMI_ERROR):] == [FMI_ERROR] * (20 - status.index(FMI_ERROR))


def test_fast_path_rearms_after_state_restore_and_reset(fmu_dir):
    with FMUInstance(fmu_dir / "ElevatorRopeCarRail.fmu", "e") as e:
        e.initialise(0.0)
        _raw_set(e, "building.v_roof", 0.05)
        read = e.reader(("car.y", "shoe.F_UL", "rope.y_mid"))
        state = e.fmu.getFMUstate()
        first = []
        for k in range(30):
            e.do_step(k * 0.01, 0.01)
            first.append(read())
        e.fmu.setFMUstate(state)
        again = []
        for k in range(30):
            e.do_step(k * 0.01, 0.01)
            again.append(read())
        e.fmu.freeFMUstate(state)
        assert np.array_equal(first, again)
        assert _python_steps(e) == 0
        e.fmu.reset()
        e.initialise(0.0)
        _raw_set(e, "building.v_roof", 0.05)
        reset_run = []
        for k in range(30):
            e.do_step(k * 0.01, 0.01)
            reset_run.append(read())
        assert np.array_equal(first, reset_run)
        assert _python_steps(e) == 0


def test_variable_store_routes_bound_values_to_their_array():
    store = VariableStore()
    store["a"], store["b"] = 1.0, 2.0
    arr = np.zeros(3)
    arr[1] = 5.0
    store.bind("b", arr, 1)
    assert store["b"] == 5.0  # the array's value stands
    store["b"] = 7.0
    assert arr[1] == 7.0
    arr[1] = 9.0
    assert dict(store.items()) == {"a": 1.0, "b": 9.0}
    with pytest.raises(KeyError):
        store.bind("missing", arr, 0)


def test_array_table_packs_addresses_and_shapes_and_refuses_what_a_kernel_cannot_use():
    t = ArrayTable()
    a, m = np.zeros(4), np.zeros((2, 3))
    assert (t.add(a), t.add(m)) == (0, 1)
    packed = t.packed()
    assert packed.tolist() == [a.ctypes.data, 4, 1, m.ctypes.data, 2, 3]
    for bad in (np.zeros(3, dtype=np.float32), np.zeros((4, 4))[:, 1], np.zeros((2, 2, 2))):
        with pytest.raises(TypeError):
            t.add(bad)
    ro = np.zeros(2)
    ro.flags.writeable = False
    with pytest.raises(TypeError):
        t.add(ro)


def test_a_failure_in_a_call_the_shim_forwards_stops_the_fast_path_too(fmu_dir):
    with FMUInstance(fmu_dir / "ElevatorDrive.fmu", "d") as d:
        d.initialise(0.0)
        d.do_step(0.0, 0.01)
        vr = (ctypes.c_uint * 1)(d.variables[PYTHON_STEPS].valueReference)  # an Integer read as a Real
        d._raw("fmi2GetReal")(d.fmu.component, vr, 1, (ctypes.c_double * 1)())
        assert d.fmu.getBoolean([d.variables["fmu.failed"].valueReference])[0]
        assert [_raw_step(d, 0.01 * k, 0.01) for k in range(1, 4)] == [FMI_ERROR] * 3


@pytest.mark.parametrize("fmu, parameters, probe, real_parameter", [
    ("ElevatorRopeCarRail", {}, ("car.y", "rope.y_mid"), "m_car"),
    ("BuildingSway", {"excitation": 2}, ("y_roof", "v_roof"), "T1")])
def test_a_state_restored_in_initialisation_mode_stands(fmu_dir, fmu, parameters, probe, real_parameter):
    # (the shim must not be armed on the restored component while a getReal in initialisation mode could
    # still replace it: the continuation then equals the original one)
    with FMUInstance(fmu_dir / f"{fmu}.fmu", "x") as x:
        x.initialise(0.0, parameters)
        x.set({"building.v_roof": 0.05} if fmu == "ElevatorRopeCarRail" else {"ground.a": 1.0})
        read = x.reader(probe)
        for k in range(30):
            x.do_step(k * 0.01, 0.01)
        state = x.fmu.getFMUstate()
        x.do_step(0.30, 0.01)
        want = read()
        x.fmu.reset()
        x.fmu.setupExperiment(None, 0.0)
        x.fmu.enterInitializationMode()
        x.fmu.setFMUstate(state)
        x.fmu.getReal([x.variables[real_parameter].valueReference])  # a read that goes through Python
        x.fmu.exitInitializationMode()
        x.do_step(0.30, 0.01)
        assert np.array_equal(read(), want)
        x.fmu.freeFMUstate(state)


def _restore_in_initialisation_mode(x: FMUInstance, state) -> None:
    x.fmu.reset()
    x.fmu.setupExperiment(None, 0.0)
    x.fmu.enterInitializationMode()
    x.fmu.setFMUstate(state)


@pytest.mark.parametrize("enabled", [True, False])
def test_a_tunable_change_after_a_restore_in_initialisation_mode_is_applied(fmu_dir, monkeypatch, enabled):
    if not enabled:
        monkeypatch.setenv("ELEVATOR_SWAY_FMU_FASTPATH", "0")
    with FMUInstance(fmu_dir / "ElevatorRopeCarRail.fmu", "e") as e:
        e.initialise(0.0)
        e.set({"building.v_roof": 0.05})
        read = e.reader(("car.y", "shoe.F_UL"))
        for k in range(30):
            e.do_step(k * 0.01, 0.01)
        state = e.fmu.getFMUstate()
        e.set({"m_car": 6000.0})  # the reference: the change applied to the running instance
        for k in range(30, 60):
            e.do_step(k * 0.01, 0.01)
        want = read()
        _restore_in_initialisation_mode(e, state)
        e.set({"m_car": 6000.0})
        e.fmu.exitInitializationMode()
        for k in range(30, 60):
            e.do_step(k * 0.01, 0.01)
        assert np.array_equal(read(), want)
        e.fmu.freeFMUstate(state)


def test_a_fixed_parameter_set_after_a_restore_in_initialisation_mode_rebuilds_with_a_warning(fmu_dir):
    with FMUInstance(fmu_dir / "BuildingSway.fmu", "b") as b:
        b.initialise(0.0, {"excitation": 2})
        b.set({"ground.a": 1.0})
        for k in range(50):
            b.do_step(k * 0.01, 0.01)
        state = b.fmu.getFMUstate()
        _restore_in_initialisation_mode(b, state)
        b.set({"excitation": 1})  # fixed parameters may be set in initialisation mode
        b.fmu.exitInitializationMode()
        assert any(s == "warning" and "restored state is dropped" in m for s, _, m in b.messages)
        b.do_step(0.0, 0.01)  # initialised afresh at t = 0, now the sine
        assert b.reader(("y_roof",))()[0] == pytest.approx(0.1 * np.sin(2 * np.pi * 0.01 / 4.0), rel=1e-12)
        b.fmu.freeFMUstate(state)


def test_a_getter_that_makes_the_instance_fail_says_so_and_later_getters_still_read(fmu_dir):
    with FMUInstance(fmu_dir / "ElevatorDrive.fmu", "d") as d:
        d.initialise(0.0)
        d.do_step(0.0, 0.01)
        vr = (ctypes.c_uint * 1)(d.variables[PYTHON_STEPS].valueReference)  # an Integer read as a Real
        assert d._raw("fmi2GetReal")(d.fmu.component, vr, 1, (ctypes.c_double * 1)()) == FMI_ERROR
        assert d.fmu.getBoolean([d.variables["fmu.failed"].valueReference])[0]  # fmi2OK: reading stays allowed
        assert d.reader(("l",))()[0] == pytest.approx(167.4)


@pytest.mark.parametrize("fmu, parameters", [("ElevatorRopeCarRail", {}), ("BuildingSway", {}),
                                             ("BuildingSway", {"excitation": 2}), ("ElevatorDrive", {})])
@pytest.mark.parametrize("t, h, why", [(0.05, 0.01, "does not match"), (0.01, 0.01, "does not match"),
                                       (0.03, 0.0, "step size"), (0.03, -0.01, "step size"),
                                       (0.03, float("nan"), "step size"), (0.03, float("inf"), "step size"),
                                       (float("nan"), 0.01, "does not match")])
@pytest.mark.parametrize("enabled", [True, False])
def test_a_step_that_does_not_follow_on_is_refused_on_both_paths(fmu_dir, monkeypatch, fmu, parameters, t, h, why,
                                                                  enabled):
    if not enabled:
        monkeypatch.setenv("ELEVATOR_SWAY_FMU_FASTPATH", "0")
    with FMUInstance(fmu_dir / f"{fmu}.fmu", "x") as x:
        x.initialise(0.0, parameters)
        for k in range(3):
            x.do_step(k * 0.01, 0.01)  # at t = 0.03 s now
        assert _raw_step(x, t, h) == FMI_ERROR
        assert why in x.last_error()


def test_setting_an_output_is_refused_naming_it(fmu_dir):
    with FMUInstance(fmu_dir / "ElevatorRopeCarRail.fmu", "e") as e:
        e.initialise(0.0)
        assert _raw_set(e, "car.y", 0.1) == FMI_ERROR
        assert "car.y is an output variable: it cannot be set" in e.last_error()


def test_no_step_after_terminate(fmu_dir):
    with FMUInstance(fmu_dir / "ElevatorDrive.fmu", "d") as d:
        d.initialise(0.0)
        d.do_step(0.0, 0.01)
        d.fmu.terminate()
        assert _raw_step(d, 0.01, 0.01) == FMI_ERROR
        assert "after fmi2Terminate" in d.last_error()


@pytest.mark.parametrize("enabled", [True, False])
def test_no_step_ends_past_a_defined_stop_time(fmu_dir, monkeypatch, enabled):
    if not enabled:
        monkeypatch.setenv("ELEVATOR_SWAY_FMU_FASTPATH", "0")
    with FMUInstance(fmu_dir / "ElevatorDrive.fmu", "d") as d:
        d.fmu.setupExperiment(startTime=0.0, stopTime=0.05)
        d.fmu.enterInitializationMode()
        d.fmu.exitInitializationMode()
        assert [_raw_step(d, 0.01 * k, 0.01) for k in range(5)] == [FMI_OK] * 5  # to the stop time, round-off
        assert _raw_step(d, 0.05, 0.01) == FMI_ERROR
        assert "ends past the stop time 0.05 s" in d.last_error()
        d.fmu.reset()  # a stop time holds until the next fmi2SetupExperiment
        d.initialise(0.0)  # (no stop time)
        assert [_raw_step(d, 0.01 * k, 0.01) for k in range(8)] == [FMI_OK] * 8


def test_bytes_that_are_no_saved_state_are_refused_with_a_message(fmu_dir):
    with FMUInstance(fmu_dir / "BuildingSway.fmu", "b") as b:
        b.initialise(0.0)
        b.do_step(0.0, 0.01)
        building_blob = b.fmu.serializeFMUstate(b.fmu.getFMUstate())
    with FMUInstance(fmu_dir / "ElevatorRopeCarRail.fmu", "e") as e:
        e.initialise(0.0)
        blob = e.fmu.serializeFMUstate(e.fmu.getFMUstate())
        for bad, want in ((blob[:100], "is not one this FMU wrote"),
                          (building_blob, "saved by a BuildingSway FMU with other variables")):
            state = e.fmu.deSerializeFMUstate(bad)  # fmi2OK: the bytes are judged when the state is set
            state = e.fmu.deSerializeFMUstate(e.fmu.serializeFMUstate(state))  # (and it serialises as such)
            assert e._raw("fmi2SetFMUstate")(e.fmu.component, state) == FMI_ERROR
            assert want in e.last_error()
            e.fmu.reset()
            e.initialise(0.0)
        e.fmu.setFMUstate(e.fmu.deSerializeFMUstate(blob))  # a good state still restores
        assert _raw_step(e, 0.0, 0.01) == FMI_OK
