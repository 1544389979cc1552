"""Tunable parameters of the ElevatorRopeCarRail FMU: a change between communication points continues the run."""
from __future__ import annotations

import ctypes

import numpy as np
import pytest

from elevator_sway.fmu.components import ElevatorComponent
from elevator_sway.fmu.master import FMUInstance
from elevator_sway.parameters import ParameterError, Parameters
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
    # the defaults are converged (docs/numerics.md): re-sampling the rope or projecting the rails onto fewer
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


# ---- BuildingSway ----------------------------------------------------------------------------------------------
def _building(fmu_dir, parameters: dict, change: dict, at: int, steps: int, ground_a: float = 0.0,
              blob_at: int | None = None):
    """Roof (y, v, a) after each of ``steps`` 10 ms steps; ``change`` set after ``at`` steps; ``ground.a`` acts
    before the change and is zero after it. With ``blob_at``, also the serialised state after that step."""
    rows, blob = [], None
    with FMUInstance(fmu_dir / "BuildingSway.fmu", "b") as b:
        b.initialise(0.0, parameters)
        read = b.reader(("y_roof", "v_roof", "a_roof"))
        b.set({"ground.a": ground_a})
        for k in range(steps):
            if k == at:
                b.set({"ground.a": 0.0, **change})
            b.do_step(k * 0.01, 0.01)
            rows.append(read())
            if k + 1 == blob_at:
                blob = b.fmu.serializeFMUstate(b.fmu.getFMUstate())
    return np.array(rows), blob


def test_a_new_building_period_keeps_the_sines_phase(fmu_dir):
    rows, _ = _building(fmu_dir, {"T1": 4.0, "A_roof": 0.1}, {"T1": 2.5, "A_roof": 0.2}, at=700, steps=1500)
    t = 0.01 * np.arange(1, 1501)
    phase_at_change = 2 * np.pi * 7.0 / 4.0  # the phase reached at t = 7 s with T1 = 4 s
    want = np.where(t <= 7.0 + 1e-9, 0.1 * np.sin(2 * np.pi * t / 4.0),
                    0.2 * np.sin(phase_at_change + 2 * np.pi * (t - 7.0) / 2.5))
    assert np.allclose(rows[:, 0], want, rtol=0, atol=1e-12)
    w = np.where(t <= 7.0 + 1e-9, 2 * np.pi / 4.0, 2 * np.pi / 2.5)
    assert np.allclose(rows[:, 2], -w * w * rows[:, 0], rtol=0, atol=1e-12)


def test_a_new_building_mode_continues_the_roof_motion(fmu_dir):
    # the roof rings down from where the ground motion left it, with the new period and damping: the free
    # response of the new oscillator from the state at the change (closed form)
    rows, _ = _building(fmu_dir, {"excitation": 2, "T1": 4.0, "zeta": 0.02}, {"T1": 3.0, "zeta": 0.05}, at=300,
                        steps=1200, ground_a=0.5)
    q0, v0 = rows[299, 0], rows[299, 1]
    assert abs(q0) > 0.01
    w, z = 2 * np.pi / 3.0, 0.05
    wd, s = w * np.sqrt(1 - z * z), 0.01 * np.arange(1, 901)
    want = np.exp(-z * w * s) * (q0 * np.cos(wd * s) + (v0 + z * w * q0) / wd * np.sin(wd * s))
    assert np.allclose(rows[300:, 0], want, rtol=0, atol=1e-9 * abs(q0))


def test_a_building_state_saved_after_a_period_change_restores_the_phase(fmu_dir):
    change = {"T1": 3.3}
    rows, blob = _building(fmu_dir, {}, change, at=400, steps=900, blob_at=600)
    with FMUInstance(fmu_dir / "BuildingSway.fmu", "c") as c:
        c.initialise(0.0)  # the default T1 = 4 s: the restored state brings T1 = 3.3 s and the phase with it
        c.fmu.setFMUstate(c.fmu.deSerializeFMUstate(blob))
        read = c.reader(("y_roof", "v_roof", "a_roof"))
        got = []
        for k in range(600, 900):
            c.do_step(k * 0.01, 0.01)
            got.append(read())
    assert np.array_equal(np.array(got), rows[600:])


def test_the_building_excitation_and_the_drive_stay_fixed(fmu_dir):
    with FMUInstance(fmu_dir / "BuildingSway.fmu", "b") as b:
        b.initialise(0.0)
        b.do_step(0.0, 0.01)
        vr = (ctypes.c_uint * 1)(b.variables["excitation"].valueReference)
        assert b._raw("fmi2SetInteger")(b.fmu.component, vr, 1, (ctypes.c_int * 1)(2)) == FMI_ERROR
        assert "excitation is a fixed parameter" in b.last_error()
    with FMUInstance(fmu_dir / "ElevatorDrive.fmu", "d") as d:
        d.initialise(0.0)
        d.do_step(0.0, 0.01)
        vr = (ctypes.c_uint * 1)(d.variables["v_max"].valueReference)
        assert d._raw("fmi2SetReal")(d.fmu.component, vr, 1, (ctypes.c_double * 1)(3.0)) == FMI_ERROR
        assert "v_max is a fixed parameter" in d.last_error()


def _swayed_at(landing: int):
    p = Parameters()
    l = p.rope_length_at_landing(landing)
    u = lambda t: [0.1 * np.sin(1.5 * t), 0.15 * np.cos(1.5 * t), l, 0.0, 0.0, 0.0, 0.0]  # noqa: E731
    comp = ElevatorComponent(p, u(0.0))
    for k in range(100):
        comp.step(k * 0.01, 0.01, u(k * 0.01))
    return p, comp, u


@pytest.mark.parametrize("change, tolerance", [
    ({"rail_elements_per_span": 6}, 0.2),  # the same rail, meshed finer: only the discretisation changes
    ({"E_rail": 4.2e11}, 8.0), ({"k_b": 6e6}, 8.0), ({"rho_rail": 20.0}, 8.0), ({"l_span": 2.0}, 8.0)])
def test_a_new_rail_mid_run_starts_where_the_rails_are(change, tolerance):
    # the rails' motion is kept through the change (interpolated onto a new mesh, projected onto the new modes):
    # the shoe forces (80-220 N here, top of the shaft) go on from where they were and then drift as the new rail
    # responds; a rail restarted at rest would drop them by its whole static deflection under the shoes
    p, comp, u = _swayed_at(50)
    new, same, rest = comp.continued(p.replace(**change)), comp.continued(p), comp.continued(p.replace(**change))
    rest.solver.X[rest.solver.layout.rail_left] = rest.solver.X[rest.solver.layout.rail_right] = 0.0
    worst, rest_worst = 0.0, 0.0
    for k in range(100, 103):
        for c in (new, same, rest):
            c.step(k * 0.01, 0.01, u(k * 0.01))
        for s in ("UL", "UR", "LL", "LR"):
            worst = max(worst, abs(new.outputs[f"shoe.F_{s}"] - same.outputs[f"shoe.F_{s}"]))
            rest_worst = max(rest_worst, abs(rest.outputs[f"shoe.F_{s}"] - same.outputs[f"shoe.F_{s}"]))
    assert worst < tolerance
    assert rest_worst > 3 * worst


def test_a_rail_change_through_the_fmu_is_the_components_continuation(fmu_dir):
    fmu = _run(fmu_dir, {"l_span": 2.0, "k_b": 5e6})
    p = Parameters()
    comp = ElevatorComponent(p, [0.0, 0.0, p.rope_length_at_landing(1), 0.0, 0.0, 0.0, 0.0])
    rows = []
    for k in range(300):
        if k == 100:
            comp = comp.continued(p.replace(l_span=2.0, k_b=5e6))
        out = comp.step(k * 0.01, 0.01, test_sway(k * 0.01) + [p.rope_length_at_landing(1), 0.0, 0.0, 0.0, 0.0])
        rows.append([out[c] for c in OUT])
    assert np.array_equal(fmu, np.array(rows))


def test_a_hoistway_change_that_leaves_the_car_outside_is_refused_naming_it():
    p, comp, _ = _swayed_at(50)
    with pytest.raises(ParameterError, match=r"with n_landings = 20 the hoistway.* at drive.l = 20.4 m, would be outside"):
        comp.continued(p.replace(n_landings=20))
    with pytest.raises(ParameterError, match="H cannot change during a run"):
        comp.continued(p.replace(H=180.0))
    comp.continued(p.replace(storey_height=3.05, n_landings=54))  # the car stays inside: accepted


@pytest.mark.parametrize("T1, zeta", [(4.0, 0.02), (0.2, 0.99), (30.0, 0.0), (4.0, 0.5)])
def test_the_building_propagator_is_the_matrix_exponential(T1, zeta):
    # the closed form (no scipy in the FMU) against scipy's expm of the augmented oscillator matrix
    from scipy.linalg import expm

    from elevator_sway.fmu.components import BuildingComponent

    w = 2 * np.pi / T1
    for h in (1e-5, 1e-3, 0.01, 0.5):
        b = BuildingComponent("modal", T1, 0.1, 0.0, zeta)
        b._set_propagator(h)
        aug = np.zeros((3, 3))
        aug[0, 1], aug[1, 0], aug[1, 1], aug[1, 2] = 1.0, -w * w, -2 * zeta * w, 1.0
        E = expm(aug * h)
        want = [h, E[0, 0], E[0, 1], E[1, 0], E[1, 1], E[0, 2], E[1, 2]]
        assert np.allclose(b.prop, want, rtol=1e-10, atol=1e-15), h
