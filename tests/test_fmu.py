"""The three FMUs through fmpy: model description, results against the library, errors, state, instances."""
from __future__ import annotations

import ctypes
import math
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

import elevator_sway as es
from elevator_sway import measures
from elevator_sway.fmu.master import CosimError, FMUInstance, cosimulate
from elevator_sway.parameters import parameter_table
from helpers import drive_swayed, test_sway

fmpy = pytest.importorskip("fmpy")
from fmpy import read_model_description  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

NAMES = ("ElevatorRopeCarRail", "BuildingSway", "ElevatorDrive")
ELEVATOR_INPUTS = ("building.y_roof", "building.v_roof", "drive.l", "drive.v", "drive.a", "actuator.F", "actuator.M")
FMI_OK, FMI_ERROR = 0, 3


# ---- model description ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", NAMES)
def test_validate_fmu_reports_nothing(fmu_dir, name):
    assert validate_fmu(str(fmu_dir / f"{name}.fmu")) == []


@pytest.mark.parametrize("name", NAMES)
def test_every_variable_has_unit_description_and_declared_units(fmu_dir, name):
    md = read_model_description(str(fmu_dir / f"{name}.fmu"))
    declared = {u.name for u in md.unitDefinitions}
    for v in md.modelVariables:
        assert v.description, f"{v.name} has no description"
        if v.type == "Real":
            assert v.unit, f"{v.name} has no unit"
            assert v.unit in declared, f"{v.name}: unit {v.unit} not in UnitDefinitions"
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    assert {o.variable.name for o in md.outputs} == {v.name for v in outputs}
    assert {u.variable.name for u in md.initialUnknowns} == {v.name for v in outputs}
    assert md.defaultExperiment is not None and md.defaultExperiment.stepSize is not None


def test_unit_definitions_carry_si_base_exponents(fmu_dir):
    md = read_model_description(str(fmu_dir / "ElevatorRopeCarRail.fmu"))
    units = {u.name: u.baseUnit for u in md.unitDefinitions}
    assert (units["N"].kg, units["N"].m, units["N"].s) == (1, 1, -2)
    assert (units["N.s/m2"].kg, units["N.s/m2"].m, units["N.s/m2"].s) == (1, -1, -1)
    assert (units["Pa"].kg, units["Pa"].m, units["Pa"].s) == (1, -1, -2)
    assert (units["kg.m2"].kg, units["kg.m2"].m) == (1, 2)


def test_every_parameter_is_exposed_with_its_default_unit_and_range(fmu_dir):
    md = read_model_description(str(fmu_dir / "ElevatorRopeCarRail.fmu"))
    have = {v.name: v for v in md.modelVariables}
    for row in parameter_table():
        v = have[row["name"]]
        # every parameter is tunable but the building's height (the rails' length, the sheave drive.l starts at)
        assert v.causality == "parameter"
        assert v.variability == ("fixed" if row["name"] == "H" else "tunable"), row["name"]
        if v.type == "Real":
            assert v.unit == row["unit"]
            assert float(v.start) == pytest.approx(row["default"])
        if row["min"] is not None and v.type in ("Real", "Integer"):
            assert float(v.min) == pytest.approx(row["min"]) and float(v.max) == pytest.approx(row["max"])
    for name in ELEVATOR_INPUTS:
        assert have[name].causality == "input"
    assert float(have["drive.l"].start) == pytest.approx(es.Parameters().rope_length_at_landing(1))


@pytest.mark.parametrize("name", NAMES)
def test_capability_flags_are_honest(fmu_dir, name):
    md = read_model_description(str(fmu_dir / f"{name}.fmu"))
    cs = md.coSimulation
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate  # the whole state restores (tested below)
    assert not cs.canInterpolateInputs  # rates are inputs of their own instead
    with zipfile.ZipFile(fmu_dir / f"{name}.fmu") as z:
        names = set(z.namelist())
    assert {f"binaries/linux64/{name}.so", f"binaries/linux64/{name}.pythonfmu.so", "resources/requirements.txt",
            "resources/elevator_sway/__init__.py", "documentation/index.html"} <= names


# ---- results -------------------------------------------------------------------------------------------------
def _rms(t, x, window=None):
    sel = np.ones_like(t, bool) if window is None else (t >= window[0]) & (t <= window[1])
    return float(np.sqrt(np.mean(x[sel] ** 2)))


def _interval_means(result, shoe: str, grid: np.ndarray, window) -> np.ndarray:
    """A shoe's mean force [N] over each interval of ``grid`` inside ``window`` (from its cumulative impulse: every
    impact counts, whatever the output rate; a measure that converges with dt, MODEL.md §9)."""
    mid, f = measures.interval_mean_force(result, f"shoe.J_{shoe}", grid)
    return f[(mid >= window[0]) & (mid <= window[1])]


def _interval_rms(result, shoe: str, grid: np.ndarray, window) -> float:
    """RMS [N] over ``window`` of :func:`_interval_means`."""
    return float(np.sqrt(np.mean(_interval_means(result, shoe, grid, window) ** 2)))


@pytest.mark.parametrize("name", ["stationary-bottom", "up-5"])
def test_cosimulation_matches_the_monolithic_run(fmu_dir, name):
    mono = es.simulate(name, progress=False)
    co = cosimulate(name, fmu_dir=fmu_dir, progress=False)
    assert co.columns == mono.columns
    assert co.time[-1] == pytest.approx(mono.time[-1])
    assert np.abs(co["rope.y_mid"]).max() == pytest.approx(np.abs(mono["rope.y_mid"]).max(), rel=0.01)
    # RMS shoe force, raw samples and interval means: the whole run when parked; for a run, from the start to the
    # end of the cruise. From the deceleration on, the upper shaft's plate impacts dominate (RMS 1-2.5 kN) and
    # do not converge: the monolithic model itself moves more than 2 % there when its step is halved (asserted
    # below), so no co-simulation can be held to 2 % of one monolithic run there
    end = co.time[-1] if name.startswith("stationary") else measures.steady_window(mono)[1]
    window = (0.0, end)
    for s in ("UL", "UR", "LL", "LR"):
        a, b = _rms(co.time, co[f"shoe.F_{s}"], window), _rms(mono.time, mono[f"shoe.F_{s}"], window)
        assert a == pytest.approx(b, rel=0.02), s
        a, b = _interval_rms(co, s, co.time, window), _interval_rms(mono, s, co.time, window)
        assert a == pytest.approx(b, rel=0.02), s
        # and the fluctuation alone (the lower shoes' RMS is mostly their ~100 N preload): measured within 1.9 %
        a, b = (np.std(_interval_means(r, s, co.time, window)) for r in (co, mono))
        assert a == pytest.approx(b, rel=0.03), s
    if not name.startswith("stationary"):
        finer = es.simulate(name, es.Parameters().replace(dt_cap=0.5 * es.Parameters().dt_cap), progress=False)
        rest = (end, co.time[-1])
        moved = [abs(_interval_rms(finer, s, co.time, rest) / _interval_rms(mono, s, co.time, rest) - 1)
                 for s in ("UL", "UR", "LL", "LR")]
        assert max(moved) > 0.02, moved  # the justification for the window (else widen it to the whole run)
        # a coarse guard there all the same: measured up to 9.7 % (deceleration) and 11 % (after arrival), where
        # the monolithic run moves up to 7.5 % with its own step (benchmarks/cosim_accuracy.py)
        for part in ((end, 41.0), (41.0, co.time[-1])):
            for s in ("UL", "UR", "LL", "LR"):
                a, b = _interval_rms(co, s, co.time, part), _interval_rms(mono, s, co.time, part)
                assert a == pytest.approx(b, rel=0.2), (part, s)
    # the drive FMU's profile is the library's
    assert np.allclose(co["drive.l"], np.interp(co.time, mono.time, mono["drive.l"]), atol=1e-9)


def test_drive_fmu_is_the_profile(fmu_dir):
    with FMUInstance(fmu_dir / "ElevatorDrive.fmu", "drive") as d:
        d.initialise(0.0, {"parked": False, "direction": -1, "l_start": 17.4, "v_max": 4.0, "t_total": 42.0,
                           "t_start": 1.0})
        read = d.reader(("l", "v", "a", "jerk"))
        prof = es.Profile(17.4, 150.0, 42.0, 4.0, 1.0, "down", 1.0)
        for k in range(4500):
            d.do_step(k * 0.01, 0.01)
            if k % 97 == 0:
                want = np.array([x[0] for x in prof.evaluate((k + 1) * 0.01)])
                assert np.allclose(read(), want, rtol=0, atol=1e-12)


def test_building_fmu_sine_and_modal_oscillator(fmu_dir):
    with FMUInstance(fmu_dir / "BuildingSway.fmu", "sine") as b:
        b.initialise(0.0, {"A_roof": 0.2, "T1": 5.0})
        read = b.reader(("y_roof", "v_roof", "a_roof"))
        for k in range(300):
            b.do_step(k * 0.01, 0.01)
        w, t = 2 * math.pi / 5.0, 3.0
        assert np.allclose(read(), [0.2 * math.sin(w * t), 0.2 * w * math.cos(w * t), -0.2 * w * w * math.sin(w * t)])
    # modal: a step of ground acceleration from rest; exact damped step response of q'' + 2 z w q' + w^2 q = -G a_g
    T1, zeta, G, ag = 4.0, 0.05, 1.5, 0.3
    with FMUInstance(fmu_dir / "BuildingSway.fmu", "modal") as b:
        b.initialise(0.0, {"excitation": 2, "T1": T1, "zeta": zeta, "participation": G})
        b.set({"ground.a": ag})
        read = b.reader(("y_roof", "v_roof"))
        w = 2 * math.pi / T1
        wd = w * math.sqrt(1 - zeta**2)
        q_static = -G * ag / w**2
        for k in range(1000):
            b.do_step(k * 0.01, 0.01)
            t = (k + 1) * 0.01
            q = q_static * (1 - math.exp(-zeta * w * t) * (math.cos(wd * t) + zeta * w / wd * math.sin(wd * t)))
            if k % 50 == 0:
                assert read()[0] == pytest.approx(q, rel=1e-9, abs=1e-12)


# ---- errors ---------------------------------------------------------------------------------------------------
def _raw_set(inst, name, value):
    vr = (ctypes.c_uint * 1)(inst.variables[name].valueReference)
    val = (ctypes.c_double * 1)(value)
    return inst._raw("fmi2SetReal")(inst.fmu.component, vr, 1, val)


def _raw_step(inst, t, h):
    return inst._raw("fmi2DoStep")(inst.fmu.component, t, h, 1)


def _elevator(fmu_dir, name="e", params=None, **kw):
    inst = FMUInstance(fmu_dir / "ElevatorRopeCarRail.fmu", name, **kw)
    inst.initialise(0.0, params or {})
    return inst


def test_bad_parameter_is_fmi2error_naming_it(fmu_dir):
    with FMUInstance(fmu_dir / "ElevatorRopeCarRail.fmu", "bad") as e:
        assert _raw_set(e, "k_sr", -1.0) == FMI_ERROR
        assert "k_sr = -1.0 N/m is outside its range [1, 1e+09] N/m" in e.last_error()
        assert _raw_step(e, 0.0, 0.01) == FMI_ERROR  # stays in error until reset


def test_nan_input_and_drive_beyond_hoistway_are_fmi2error(fmu_dir):
    with _elevator(fmu_dir) as e:
        assert _raw_set(e, "building.y_roof", float("nan")) == FMI_ERROR
        assert "building.y_roof = nan m is not finite" in e.last_error()
    with _elevator(fmu_dir) as e:
        assert _raw_step(e, 0.0, 0.01) == FMI_OK
        assert _raw_set(e, "drive.l", 500.0) == FMI_OK  # its range depends on the parameters: checked by the step
        assert _raw_step(e, 0.01, 0.01) == FMI_ERROR
        assert "drive.l = 500.0 m is outside the hoistway" in e.last_error()


def test_unstable_dt_is_refused_at_initialisation(fmu_dir):
    with FMUInstance(fmu_dir / "ElevatorRopeCarRail.fmu", "dt") as e:
        e.set({"dt": 0.01})
        with pytest.raises(CosimError, match=r"dt = 0.01 s exceeds the stability bound"):
            e.initialise(0.0)


def test_setting_a_fixed_parameter_after_initialisation_is_refused(fmu_dir):
    with _elevator(fmu_dir) as e:
        assert _raw_set(e, "H", 180.0) == FMI_ERROR
        assert "H is a fixed parameter" in e.last_error()


def test_input_derivatives_are_not_supported(fmu_dir):
    with _elevator(fmu_dir) as e:
        vr = (ctypes.c_uint * 1)(e.variables["drive.l"].valueReference)
        order = (ctypes.c_int * 1)(1)
        val = (ctypes.c_double * 1)(1.0)
        assert e._raw("fmi2SetRealInputDerivatives")(e.fmu.component, vr, 1, order, val) == FMI_ERROR


def test_reset_clears_the_error_and_reruns_bit_identically(fmu_dir):
    with _elevator(fmu_dir) as e:
        read = e.reader(("rope.y_mid", "shoe.F_UL", "car.a_y"))
        write = e.writer(("building.y_roof", "building.v_roof"))

        def run():
            out = []
            for k in range(100):
                t = k * 0.01
                write([0.05 * math.sin(t), 0.05 * math.cos(t)])
                e.do_step(t, 0.01)
                out.append(read())
            return np.array(out)

        first = run()
        assert _raw_set(e, "drive.l", float("inf")) == FMI_ERROR
        assert e.fmu.fmi2Reset(e.fmu.component) == FMI_OK
        e.initialise(0.0)
        again = run()
        assert np.array_equal(first, again)


# ---- state and instances ----------------------------------------------------------------------------------------



def test_fmu_state_save_restore_and_serialise_are_exact(fmu_dir):
    with _elevator(fmu_dir) as e:
        read = e.reader(("rope.y_mid", "shoe.F_UL", "plate.gap_LL", "shoe.J_UR"))
        write = e.writer(("building.y_roof", "building.v_roof"))
        drive_swayed(e, 0, 150, read, write)
        state = e.fmu.getFMUstate()
        ahead = drive_swayed(e, 150, 300, read, write)
        e.fmu.setFMUstate(state)
        again = drive_swayed(e, 150, 300, read, write)
        assert np.array_equal(ahead, again)
        blob = e.fmu.serializeFMUstate(state)
        assert bytes(blob[:2]) == b"PK"  # an npz archive, not a pickle
        e.fmu.freeFMUstate(state)
        restored = e.fmu.deSerializeFMUstate(blob)
        e.fmu.setFMUstate(restored)
        assert np.array_equal(drive_swayed(e, 150, 300, read, write), ahead)


def test_two_instances_in_one_process_are_independent(fmu_dir):
    with _elevator(fmu_dir, "a") as a, _elevator(fmu_dir, "b", {"m_car": 3600.0}) as b, _elevator(fmu_dir, "c") as c:
        ra, wa = a.reader(("rope.y_mid", "shoe.F_UL")), a.writer(("building.y_roof", "building.v_roof"))
        rb, wb = b.reader(("rope.y_mid", "shoe.F_UL")), b.writer(("building.y_roof", "building.v_roof"))
        rc, wc = c.reader(("rope.y_mid", "shoe.F_UL")), c.writer(("building.y_roof", "building.v_roof"))
        out_a, out_b, out_c = [], [], []
        for k in range(200):  # interleaved
            for e, w, r, out in ((a, wa, ra, out_a), (b, wb, rb, out_b), (c, wc, rc, out_c)):
                t = k * 0.01
                w(test_sway(t))
                e.do_step(t, 0.01)
                out.append(r())
        assert np.array_equal(out_a, out_c)  # same inputs, same outputs, bit for bit
        assert not np.allclose(out_a, out_b)  # a heavier car: a different result


def test_an_fmu_of_another_library_version_says_so_in_a_process_that_has_imported_this_one(fmu_dir, tmp_path):
    # one process cannot hold two versions of elevator_sway: an FMU built from another version must not run on
    # this one's code (or fail with an unrelated ImportError), but name the mismatch and the cure (a fresh
    # process: pythonfmu imports an FMU's module once per process and name)
    other = tmp_path / "ElevatorDrive.fmu"
    with zipfile.ZipFile(fmu_dir / "ElevatorDrive.fmu") as src, zipfile.ZipFile(other, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename.endswith("elevator_sway/profile.py"):
                data += b"\n# another version\n"
            dst.writestr(item, data)
    script = ("import sys\nfrom elevator_sway.fmu.master import CosimError, FMUInstance\n"
              "try:\n    FMUInstance(sys.argv[1], 'd').free()\nexcept CosimError as e:\n    print(e)\n")
    for fmu, want in ((other, "another version"), (fmu_dir / "ElevatorDrive.fmu", "")):
        out = subprocess.run([sys.executable, "-c", script, str(fmu)], capture_output=True, text=True, timeout=300)
        assert out.returncode == 0, out.stderr
        if want:
            assert want in out.stdout and "rebuild the FMU" in out.stdout, out.stdout
        else:
            assert out.stdout.strip() == "", out.stdout  # the same library loads


def test_the_fmus_need_nothing_but_their_requirements(fmu_dir):
    # the host's Python needs only what resources/requirements.txt lists (the issue: numpy, and numba): run all
    # three in a process where any other package fails to import, scipy and threadpoolctl included
    with zipfile.ZipFile(fmu_dir / "ElevatorRopeCarRail.fmu") as z:
        lines = z.read("resources/requirements.txt").decode().split()
    packages = [line.split(">")[0].split("=")[0].split("<")[0] for line in lines]
    assert packages == ["numpy", "numba"]
    script = Path(__file__).with_name("minimal_host.py")
    out = subprocess.run([sys.executable, str(script), str(fmu_dir), *packages], capture_output=True, text=True,
                         timeout=600)
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    assert "ran; refused:" in out.stdout and "scipy loaded: False" in out.stdout, out.stdout[-2000:]


def test_a_taller_building_cosimulates_like_the_monolithic_run(fmu_dir):
    # the drive FMU knows no building: its run is checked against the elevator's hoistway by the elevator
    p = es.Parameters(H=201.0, n_landings=65)
    mono = es.simulate("up-5", p, duration=10.0, progress=False)
    co = cosimulate("up-5", p, duration=10.0, fmu_dir=fmu_dir, progress=False)
    assert co["drive.l"][0] == pytest.approx(197.4)
    assert np.abs(co["rope.y_mid"]).max() == pytest.approx(np.abs(mono["rope.y_mid"]).max(), rel=0.01)


def test_a_drive_that_would_end_at_a_negative_rope_length_is_refused_naming_it(fmu_dir):
    with pytest.raises(CosimError, match=r"l_start = 100 m .* runs from a rope length of 100 m to -50 m: it must stay > 0"):
        with FMUInstance(fmu_dir / "ElevatorDrive.fmu", "d") as d:
            d.initialise(0.0, {"l_start": 100.0, "parked": False})
