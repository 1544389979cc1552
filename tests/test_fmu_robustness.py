"""Robustness of the FMUs (issue 7): fuzzed values through fmpy, many instances, long runs split by save/restore."""
from __future__ import annotations

import ctypes
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from elevator_sway.fmu.master import Cosimulation, FMUInstance, cosimulate, cosimulate_to_csv
from elevator_sway.fmu.ssp import SSPError, read_parameter_set
from elevator_sway.parameters import parameter_table
from helpers import drive_swayed, test_sway

pytest.importorskip("fmpy")
FMI_OK, FMI_WARNING, FMI_ERROR = 0, 1, 3
NASTY = st.one_of(st.sampled_from([math.nan, math.inf, -math.inf, 0.0, -0.0, -1.0, 1e300, -1e300, 1e-300, 5e-324]),
                  st.floats(allow_nan=True, allow_infinity=True, width=64))
PARAMS = [r["name"] for r in parameter_table() if isinstance(r["default"], float)]
INPUTS = ("building.y_roof", "building.v_roof", "drive.l", "drive.v", "drive.a", "actuator.F", "actuator.M")
OUTPUTS = ("rope.y_mid", "car.y", "car.a_y", "shoe.F_UL", "plate.P_LR", "rope.T_top")


def _template(message: str) -> str:
    """The error path of a message: numbers removed."""
    import re

    return re.sub(r"[-+]?(\d+\.?\d*(e[-+]?\d+)?|nan|inf)", "#", message.split(": ", 1)[-1])[:90]


def _set_raw(inst, name, value):
    vr = (ctypes.c_uint * 1)(inst.variables[name].valueReference)
    return inst._raw("fmi2SetReal")(inst.fmu.component, vr, 1, (ctypes.c_double * 1)(value))


@pytest.fixture(scope="module")
def elevator(fmu_dir):
    inst = FMUInstance(fmu_dir / "ElevatorRopeCarRail.fmu", "fuzz")
    yield inst
    inst.free()


def _reset(inst):
    assert inst.fmu.fmi2Reset(inst.fmu.component) == FMI_OK


def fuzz_parameter(e, name: str, value: float) -> str | None:
    """Set one parameter of a reset instance, initialise, step: None if it ran to finite outputs, else the error
    path of the fmi2Error it gave (after checking the logged message names the parameter)."""
    _reset(e)
    status = _set_raw(e, name, value)
    assert status in (FMI_OK, FMI_ERROR)
    if status == FMI_OK:
        s = [e._raw(f)(e.fmu.component) for f in ("fmi2EnterInitializationMode", "fmi2ExitInitializationMode")]
        status = max(s)
        if status == FMI_OK:
            status = e._raw("fmi2DoStep")(e.fmu.component, 0.0, 0.01, 1)
    assert status in (FMI_OK, FMI_WARNING, FMI_ERROR)
    if status == FMI_ERROR:
        msg = e.last_error()
        assert name in msg or "stability bound" in msg or "degenerate" in msg, msg
        return _template(msg)
    assert all(math.isfinite(x) for x in e.reader(OUTPUTS)())
    return None


def fuzz_input(e, name: str, value: float, at: int) -> str | None:
    """Step a reset instance 8 times with one input set at step ``at``: None if every output stayed finite, else
    the error path of the fmi2Error it gave (after checking the logged message names the input)."""
    _reset(e)
    e.initialise(0.0)
    read = e.reader(OUTPUTS)
    for k in range(8):
        if k == at:
            status = _set_raw(e, name, value)
            if status == FMI_ERROR:
                break
        status = e._raw("fmi2DoStep")(e.fmu.component, k * 0.01, 0.01, 1)
        assert status in (FMI_OK, FMI_WARNING, FMI_ERROR)
        if status == FMI_ERROR:
            break
        assert all(math.isfinite(x) for x in read())
    if status == FMI_ERROR:
        msg = e.last_error()
        assert name in msg or "diverged" in msg or "division by zero" in msg, msg
        return _template(msg)
    return None


@pytest.mark.fuzz
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(name=st.sampled_from(PARAMS), value=NASTY)
def test_fuzzed_parameter_gives_ok_or_a_named_error(elevator, name, value):
    fuzz_parameter(elevator, name, value)


@pytest.mark.fuzz
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(name=st.sampled_from(INPUTS), value=NASTY, at=st.integers(0, 5))
def test_fuzzed_input_jump_gives_ok_or_a_named_error(elevator, name, value, at):
    fuzz_input(elevator, name, value, at)


@pytest.mark.fuzz
def test_fuzzing_hit_several_error_paths(elevator):
    """On a fixed grid of its own (every real parameter at NaN and -1, every input at NaN and 1e300 from step 2),
    the FMU reaches several distinct named error paths: whatever else ran, alone, under -k or under xdist."""
    seen = {"parameter": {fuzz_parameter(elevator, n, v) for n in PARAMS for v in (math.nan, -1.0)},
            "input": {fuzz_input(elevator, n, v, 2) for n in INPUTS for v in (math.nan, 1e300)}}
    for paths in seen.values():
        paths.discard(None)
    print(f"\nFMU fuzzing: {len(seen['parameter'])} parameter and {len(seen['input'])} input error paths")
    for kind, paths in seen.items():
        for p in sorted(paths):
            print(f"  {kind}: {p}")
    assert len(seen["parameter"]) >= 2 and len(seen["input"]) >= 2


def test_sixteen_instances_in_one_process_equal_one_alone(fmu_dir):
    with FMUInstance(fmu_dir / "ElevatorRopeCarRail.fmu", "alone") as e:
        e.initialise(0.0)
        alone = drive_swayed(e, 0, 100, e.reader(OUTPUTS), e.writer(("building.y_roof", "building.v_roof")))
    insts = [FMUInstance(fmu_dir / "ElevatorRopeCarRail.fmu", f"i{j}") for j in range(16)]
    try:
        for inst in insts:
            inst.initialise(0.0)
        rw = [(inst.reader(OUTPUTS), inst.writer(("building.y_roof", "building.v_roof"))) for inst in insts]
        outs = [[] for _ in insts]
        for k in range(100):  # interleaved step by step
            t = k * 0.01
            for inst, (r, w), out in zip(insts, rw, outs):
                w(test_sway(t))
                inst.do_step(t, 0.01)
                out.append(r())
    finally:
        for inst in insts:
            inst.free()
    for out in outs:
        assert np.array_equal(np.array(out), alone)


_CHILD = r"""
import math, sys
import numpy as np
from elevator_sway.fmu.master import FMUInstance
with FMUInstance(sys.argv[1], "child") as e:
    e.initialise(0.0)
    r = e.reader(("rope.y_mid", "car.y", "car.a_y", "shoe.F_UL", "plate.P_LR", "rope.T_top"))
    w = e.writer(("building.y_roof", "building.v_roof"))
    out = []
    for k in range(100):
        t = k * 0.01
        w([0.1 * math.sin(1.5 * t), 0.15 * math.cos(1.5 * t)])  # helpers.test_sway
        e.do_step(t, 0.01)
        out.append(r())
np.save(sys.argv[2], np.array(out))
"""


def test_sixteen_instances_in_parallel_processes_equal_one_alone(fmu_dir, tmp_path):
    with FMUInstance(fmu_dir / "ElevatorRopeCarRail.fmu", "alone") as e:
        e.initialise(0.0)
        alone = drive_swayed(e, 0, 100, e.reader(OUTPUTS), e.writer(("building.y_roof", "building.v_roof")))
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    procs = [subprocess.Popen([sys.executable, "-c", _CHILD, str(fmu_dir / "ElevatorRopeCarRail.fmu"),
                               str(tmp_path / f"p{j}.npy")], env=env, stderr=subprocess.PIPE) for j in range(16)]
    for p in procs:
        _, err = p.communicate(timeout=600)
        assert p.returncode == 0, err.decode()[-2000:]
    for j in range(16):
        assert np.array_equal(np.load(tmp_path / f"p{j}.npy"), alone), j


def test_a_run_split_by_checkpoints_into_new_instances_equals_one_run(fmu_dir):
    name, n = "up-5", 1200  # 12 s: into the run (it starts at 5 s)
    with Cosimulation(name, fmu_dir=fmu_dir) as whole:
        straight = whole.advance(n)
    pieces = []
    blob = None
    for _ in range(3):
        with Cosimulation(name, fmu_dir=fmu_dir) as part:
            if blob is not None:
                part.restore(blob)
            pieces.append(part.advance(n // 3))
            blob = part.checkpoint()
    assert np.array_equal(np.vstack(pieces), straight)


def test_streamed_cosimulation_equals_the_in_memory_one(fmu_dir, tmp_path):
    res = cosimulate("stationary-top", duration=3.0, fmu_dir=fmu_dir, progress=False)
    path = res.save_csv(tmp_path / "mem.csv")
    streamed = cosimulate_to_csv(tmp_path / "stream.csv", "stationary-top", duration=3.0, fmu_dir=fmu_dir,
                                 progress=False)
    assert streamed.rows_written == res.data.shape[0]
    assert (tmp_path / "stream.csv").read_bytes() == path.read_bytes()
    assert not list(tmp_path.glob("*.part"))


@pytest.mark.slow
def test_one_hour_through_the_fmus_split_by_checkpoints(fmu_dir):
    """3600 s co-simulated: six 600 s pieces, each in new FMU instances restored from a checkpoint."""
    name, n = "stationary-bottom", 360000
    with Cosimulation(name, fmu_dir=fmu_dir, duration=3600.0) as whole:
        whole.advance(n - 1, every=10**9)
        last = whole.advance(1)
    blob = None
    for j in range(6):
        with Cosimulation(name, fmu_dir=fmu_dir, duration=3600.0) as part:
            if blob is not None:
                part.restore(blob)
            part.advance(n // 6 - (1 if j == 5 else 0), every=10**9)
            if j == 5:
                final = part.advance(1)
            blob = part.checkpoint()
    assert np.array_equal(final, last)


# ---- SSP parameter sets: safe parsing -----------------------------------------------------------------------
SSV = b'<?xml version="1.0"?>\n<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" ' \
      b'version="1.0" name="x">\n<ssv:Parameters>\n%s\n</ssv:Parameters>\n</ssv:ParameterSet>\n'


def test_parameter_set_parses_values():
    body = b'<ssv:Parameter name="k_sr"><ssv:Real value="5e4"/></ssv:Parameter>\n' \
           b'<ssv:Parameter name="n_ropes"><ssv:Integer value="6"/></ssv:Parameter>\n' \
           b'<ssv:Parameter name="parked"><ssv:Boolean value="true"/></ssv:Parameter>'
    assert read_parameter_set(SSV % body) == ("x", {"k_sr": 5e4, "n_ropes": 6, "parked": True})


@pytest.mark.parametrize("body, message", [
    (b'<ssv:Parameter name="k_sr"><ssv:Real value="abc"/></ssv:Parameter>', r"line 4: parameter 'k_sr': value 'abc'"),
    (b'<ssv:Parameter name="k_sr"><ssv:Real value="nan"/></ssv:Parameter>', r"line 4: parameter 'k_sr'.*not finite"),
    (b'<ssv:Parameter name="k_sr"><ssv:Real/></ssv:Parameter>', r"line 4: parameter 'k_sr': ssv:Real has no value"),
    (b'<ssv:Parameter name="k_sr"><ssv:Real value="1"/></ssv:Parameter>\n'
     b'<ssv:Parameter name="k_sr"><ssv:Real value="2"/></ssv:Parameter>', r"'k_sr' is given twice"),
    (b'<ssv:Parameter name="s"><ssv:Enumeration value="x"/></ssv:Parameter>', r"ssv:Enumeration is not supported"),
    (b'<ssv:Parameter name="k_sr"><ssv:Real value="1">', r"line \d+, column \d+: malformed XML"),
])
def test_malformed_parameter_set_is_refused_naming_line_and_element(body, message):
    with pytest.raises(SSPError, match=message):
        read_parameter_set(SSV % body, "p.ssv")


def test_parameter_set_with_entities_is_refused():
    bomb = b'<?xml version="1.0"?><!DOCTYPE x [<!ENTITY a "aaaa"><!ENTITY b "&a;&a;&a;">]>' \
           b'<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" name="&b;"/>'
    with pytest.raises(SSPError, match="DOCTYPE/ENTITY"):
        read_parameter_set(bomb)


def test_cosim_cli_writes_csv_inside_out_only(fmu_dir, tmp_path):
    r = subprocess.run([sys.executable, "-m", "elevator_sway.cli", "cosim", "stationary-top", "--duration", "0.5",
                        "--out", str(tmp_path / "o"), "--fmu-dir", str(fmu_dir), "--quiet"],
                       capture_output=True, text=True, cwd=tmp_path, timeout=600)
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in (tmp_path / "o").iterdir()) == ["stationary-top-cosim.csv", "stationary-top-cosim.png"]
    assert sorted(p.name for p in Path(tmp_path).iterdir()) == ["o"]
    r = subprocess.run([sys.executable, "-m", "elevator_sway.cli", "cosim", "stationary-top", "--duration", "0.2",
                        "--out", str(tmp_path / "n"), "--fmu-dir", str(fmu_dir), "--quiet", "--no-plot"],
                       capture_output=True, text=True, cwd=tmp_path, timeout=600)
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in (tmp_path / "n").iterdir()) == ["stationary-top-cosim.csv"]
