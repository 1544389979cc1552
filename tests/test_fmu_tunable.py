"""Tunable parameters of the ElevatorRopeCarRail FMU: a change between communication points continues the run."""
from __future__ import annotations

import ctypes

import numpy as np
import pytest

from elevator_sway.fmu.components import ElevatorComponent
from elevator_sway.fmu.master import FMUInstance
from elevator_sway.parameters import Parameters
from helpers import drive_swayed, test_sway

pytest.importorskip("fmpy")

FMI_OK, FMI_ERROR = 0, 3
OUT = ("rope.y_mid", "car.y", "shoe.F_UL", "shoe.F_LL", "plate.gap_UL")


def _run(fmu_dir, change: dict | None, at: int = 100, steps: int = 300) -> np.ndarray:
    """The elevator parked at the bottom landing under the test sway; ``change`` set after ``at`` steps."""
    with FMUInstance(fmu_dir / "ElevatorRopeCarRail.fmu", "e") as e:
        e.initialise(0.0)
        read, write = e.reader(OUT), e.writer(("building.y_roof", "building.v_roof"))
        first = drive_swayed(e, 0, at, read, write)
        if change:
            e.set(change)
        return np.vstack([first, drive_swayed(e, at, steps, read, write)])


def test_a_tunable_change_acts_from_the_next_step_and_setting_the_same_value_changes_nothing(fmu_dir):
    base = _run(fmu_dir, None)
    same = _run(fmu_dir, {"c_sr": Parameters().c_sr})
    assert np.array_equal(base, same)
    damped = _run(fmu_dir, {"c_sr": 800.0})
    assert np.array_equal(base[:100], damped[:100])  # identical until the change
    assert not np.allclose(base[101:, 2], damped[101:, 2], rtol=1e-3)  # the shoe forces feel the new dashpot


def test_a_tunable_change_through_the_fmu_is_the_components_continuation(fmu_dir):
    fmu = _run(fmu_dir, {"m_car": 3300.0, "zhai_psi": 0.45, "zhai_phi": 0.45})
    p = Parameters()
    comp = ElevatorComponent(p, [0.0, 0.0, p.rope_length_at_landing(1), 0.0, 0.0, 0.0, 0.0])
    rows = []
    for k in range(300):
        if k == 100:
            comp = comp.continued(p.replace(m_car=3300.0, zhai_psi=0.45, zhai_phi=0.45))
        out = comp.step(k * 0.01, 0.01, test_sway(k * 0.01) + [p.rope_length_at_landing(1), 0.0, 0.0, 0.0, 0.0])
        rows.append([out[c] for c in OUT])
    assert np.array_equal(fmu, np.array(rows))


@pytest.mark.parametrize("change", [{"n_rope_segments": 400}, {"n_rail_modes": 100}])
def test_a_new_discretisation_mid_run_continues_the_motion(fmu_dir, change):
    # the defaults are converged (README, Numerics): re-sampling the rope or projecting the rails onto fewer
    # modes mid-run must carry the motion on, not restart or kick it
    base = _run(fmu_dir, None)
    new = _run(fmu_dir, change)
    peak = np.abs(base[:, :2]).max(axis=0)
    assert np.all(np.abs(new[:, :2] - base[:, :2]).max(axis=0) < 0.01 * peak)
    jump = np.abs(np.diff(new[95:106, 0]))  # the rope midpoint moves across the change as it does around it
    assert jump[5] < 2 * max(jump[:5].max(), jump[6:].max())


def test_rope_and_rail_remapping_round_trips_exactly():
    p = Parameters()
    comp = ElevatorComponent(p, [0.0, 0.0, p.rope_length_at_landing(1), 0.0, 0.0, 0.0, 0.0])
    for k in range(150):
        comp.step(k * 0.01, 0.01, test_sway(k * 0.01) + [p.rope_length_at_landing(1), 0.0, 0.0, 0.0, 0.0])
    X, V = comp.solver.X.copy(), comp.solver.V.copy()
    # the 200-segment grid is part of the 400-segment one, and the 138 modes part of the 160
    back = comp.continued(p.replace(n_rope_segments=400, n_rail_modes=160)).continued(p)
    assert back.solver.X.shape == X.shape
    # (to round-off: the residual flexibility is M-orthogonal to the kept modes to about 1e-13)
    assert np.allclose(back.solver.X, X, rtol=0, atol=1e-12 * np.abs(X).max())
    assert np.allclose(back.solver.V, V, rtol=0, atol=1e-12 * np.abs(V).max())


def test_refused_changes_name_why(fmu_dir):
    with FMUInstance(fmu_dir / "ElevatorRopeCarRail.fmu", "e") as e:
        e.initialise(0.0)
        e.do_step(0.0, 0.01)
        vr = (ctypes.c_uint * 1)(e.variables["dt"].valueReference)
        assert e._raw("fmi2SetReal")(e.fmu.component, vr, 1, (ctypes.c_double * 1)(0.01)) == FMI_OK
        assert e._raw("fmi2DoStep")(e.fmu.component, 0.01, 0.01, 1) == FMI_ERROR  # applied by the step
        assert "dt = 0.01 s exceeds the stability bound" in e.last_error()
    with FMUInstance(fmu_dir / "ElevatorRopeCarRail.fmu", "e") as e:
        e.initialise(0.0)
        vr = (ctypes.c_uint * 1)(e.variables["zhai_phi"].valueReference)
        assert e._raw("fmi2SetReal")(e.fmu.component, vr, 1, (ctypes.c_double * 1)(0.9)) == FMI_OK
        assert e._raw("fmi2DoStep")(e.fmu.component, 0.0, 0.01, 1) == FMI_ERROR
        assert "zhai_phi" in e.last_error()


def test_state_saved_after_a_change_restores_into_a_fresh_instance(fmu_dir):
    with FMUInstance(fmu_dir / "ElevatorRopeCarRail.fmu", "a") as a:
        a.initialise(0.0)
        read, write = a.reader(OUT), a.writer(("building.y_roof", "building.v_roof"))
        drive_swayed(a, 0, 50, read, write)
        a.set({"n_rope_segments": 120, "m_car": 3200.0})  # saved while pending: the state is the new model's
        blob = a.fmu.serializeFMUstate(a.fmu.getFMUstate())
        want = drive_swayed(a, 50, 120, read, write)
    with FMUInstance(fmu_dir / "ElevatorRopeCarRail.fmu", "b") as b:
        b.initialise(0.0)
        b.fmu.setFMUstate(b.fmu.deSerializeFMUstate(blob))
        read, write = b.reader(OUT), b.writer(("building.y_roof", "building.v_roof"))
        got = drive_swayed(b, 50, 120, read, write)
        n = b.fmu.getInteger([b.variables["n_rope_segments"].valueReference])[0]
    assert n == 120
    assert np.array_equal(want, got)


def test_a_refused_pending_change_fails_the_state_save_that_applies_it(fmu_dir):
    with FMUInstance(fmu_dir / "ElevatorRopeCarRail.fmu", "e") as e:
        e.initialise(0.0)
        e.do_step(0.0, 0.01)
        e.set({"dt": 0.04})  # in its range, far above the stability bound
        state = ctypes.c_void_p()
        assert e._raw("fmi2GetFMUstate")(e.fmu.component, ctypes.byref(state)) == FMI_ERROR
        assert "dt = 0.04 s exceeds the stability bound" in e.last_error()


def test_more_rail_modes_under_sway_keep_the_shoe_forces():
    # the old model holds the dropped modes' static response to the sway and the shoe forces in its residual
    # flexibility: the projection counts it, so the new modes start where the rails are (not at rest)
    p = Parameters()
    u = lambda t: [0.1 * np.sin(1.5 * t), 0.15 * np.cos(1.5 * t), p.rope_length_at_landing(1), 0.0, 0.0, 0.0, 0.0]  # noqa: E731
    comp = ElevatorComponent(p, u(0.0))
    for k in range(100):
        comp.step(k * 0.01, 0.01, u(k * 0.01))
    more, same = comp.continued(p.replace(n_rail_modes=276)), comp.continued(p)
    for k in range(100, 103):
        more.step(k * 0.01, 0.01, u(k * 0.01))
        same.step(k * 0.01, 0.01, u(k * 0.01))
        for s in ("UL", "UR", "LL", "LR"):
            assert more.outputs[f"shoe.F_{s}"] == pytest.approx(same.outputs[f"shoe.F_{s}"], abs=2.0), (k, s)
