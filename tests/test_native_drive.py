"""The drive's planning, compiled (kernels.drive_plan), and the native ElevatorDrive that runs on it.

Library level: DriveComponent's steps, outputs and history equal those of its former Python planning (a
re-implementation here with Profile objects) over scripted command.l sequences. Native: the native ElevatorDrive
(``build_fmu.py --native``) against the pythonfmu ElevatorDrive, bit for bit, over the same kinds of sequences and
non-default runs; refused runs give fmi2Error with the pythonfmu FMU's message.
"""
from __future__ import annotations

import math
import os
import shutil
import struct
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest

from elevator_sway import Parameters
from elevator_sway.fmu import kernels
from elevator_sway.fmu.components import DriveComponent
from elevator_sway.profile import Profile, ProfileError

ROOT = Path(__file__).resolve().parent.parent

L1 = Parameters().rope_length_at_landing(1)  # the bottom landing (167.4 m)


class _PythonPlanning:
    """DriveComponent's planning as Python did it before it was compiled: Profile objects for a run from rest
    and for a re-planned cruise, on a component's own arrays (its compiled outputs and brake point)."""

    def __init__(self, **kw):
        self.c = DriveComponent(**kw)
        self.history = list(self.c.history)

    def _record(self, t):
        c = self.c
        self.history.append((t, bool(c.cfg[kernels.DC_PARKED]), float(c.cfg[kernels.DC_L_PARKED]),
                             c.profile_table.copy()))

    def plan(self, t, target):
        c = self.c
        if not kernels.drive_at_rest(c.table, t):
            if not self.replan(t, target):
                c.state[kernels.DS_DEFERRED] = target
            return
        l_now = c.out[0]
        d = abs(target - l_now)
        if d < 1e-3:
            c.cfg[kernels.DC_PARKED], c.cfg[kernels.DC_L_PARKED] = 1.0, l_now
        else:
            v_max, a_max = c.cfg[kernels.DC_V_MAX], c.cfg[kernels.DC_A_MAX]
            v = min(v_max, math.sqrt(a_max * d / 1.5))
            run = Profile(l_now, d, d / v + 1.5 * v / a_max, v, a_max, "up" if target < l_now else "down", t)
            c.profile_table[:] = run.table
            c.cfg[kernels.DC_PARKED], c.cfg[kernels.DC_L_PARKED] = 0.0, 0.0
        c.state[kernels.DS_HANDLED], c.state[kernels.DS_DEFERRED] = target, 0.0
        self._record(t)

    def replan(self, t, target):
        c = self.c
        table = c.profile_table
        l_start, sign, a_max, t_start, t_total, l_total = (float(x) for x in table[:6])
        v = float(table[6 + 3 * 7 + 3])  # stage 4's start speed: the cruise speed
        d = sign * (target - l_start)
        brake = sign * (float(kernels.drive_brake_point(table, t)) - l_start)
        if t - t_start >= table[6 + 4] or d < brake - 1e-9 or v <= 0.0:  # stage 5's start time
            return False
        delta = d - l_total
        try:
            run = Profile(l_start, l_total + delta, t_total + delta / v, v, a_max, "up" if sign < 0 else "down",
                          t_start)
        except ProfileError:
            return False
        c.profile_table[:] = run.table
        c.state[kernels.DS_HANDLED], c.state[kernels.DS_DEFERRED] = target, 0.0
        kernels.drive_outputs(c.table)
        self._record(t)
        return True

    def step(self, t, h, command):
        c = self.c
        c.inputs[0] = command
        if command != c.state[kernels.DS_HANDLED]:
            if command == 0.0:
                c.state[kernels.DS_HANDLED], c.state[kernels.DS_DEFERRED] = 0.0, 0.0
            elif kernels.drive_at_rest(c.table, t) or command != c.state[kernels.DS_DEFERRED]:
                self.plan(t, command)
        c.state[kernels.DS_T] = t + h
        kernels.drive_outputs(c.table)
        return np.concatenate([c.out, c.state])


# scripted command.l sequences: {step index: command.l}, 10 ms steps
SCRIPTS = {
    "start at rest": (dict(parked=True, l_start=L1), {100: L1 - 60.0}),
    "re-plan in flight, shorter": (dict(l_start=L1), {1000: L1 - 100.0}),
    "re-plan in flight, longer": (dict(l_start=L1, l_total=100.0, t_total=30.0), {900: L1 - 140.0}),
    "deferred": (dict(l_start=L1), {3000: L1 - 20.0}),
    "withdrawn": (dict(l_start=L1), {2000: L1 - 10.0, 2500: 0.0}),
    "park within 1 mm": (dict(parked=True, l_start=L1), {200: L1 - 0.0005, 300: L1 - 30.0, 2000: L1 - 29.9996}),
    "run not started cancelled": (dict(l_start=L1, t_start=20.0), {100: L1 - 50.0}),
    "down, then re-planned and deferred": (dict(l_start=L1 - 150.0, direction="down", t_start=2.0),
                                           {800: L1 - 40.0, 1200: L1 - 60.0, 4000: L1 - 120.0}),
    "many": (dict(parked=True, l_start=L1), {50: 100.0, 300: 120.0, 600: 90.0, 900: 60.0, 2000: 150.0, 3000: 0.0,
                                             3100: 149.0}),
}


def _library_rows(drive, script, n=5000, h=0.01):
    """Rows of (outputs, state) after each of n steps of a DriveComponent or a _PythonPlanning."""
    rows, command = [], 0.0
    for k in range(n):
        command = script.get(k, command)
        if isinstance(drive, DriveComponent):
            drive.step(drive.time, h, command)
            rows.append(np.concatenate([drive.out, drive.state]))
        else:
            rows.append(drive.step(drive.c.time, h, command))
    return np.array(rows)


def _history(history):
    return [(t, parked, l_parked, table.tolist()) for t, parked, l_parked, table in history]


@pytest.mark.parametrize("name", list(SCRIPTS))
def test_compiled_planning_equals_the_former_python_planning(name):
    """DriveComponent's compiled planning gives the steps, outputs, state and history of the planning Python did
    before (_PythonPlanning), bit for bit."""
    kw, script = SCRIPTS[name]
    drive, python = DriveComponent(**kw), _PythonPlanning(**kw)
    rows, ref = _library_rows(drive, script), _library_rows(python, script)
    assert np.array_equal(rows, ref)
    assert _history(drive.history) == _history(python.history)
    assert np.abs(np.diff(rows[:, 0])).max() > 0  # the car moved


def test_the_scripts_cover_every_kind_of_command():
    """The scripts above do what their names say (so the comparisons cover each rule of the planning)."""
    def run(name):
        kw, script = SCRIPTS[name]
        drive = DriveComponent(**kw)
        rows = _library_rows(drive, script)
        return drive, rows

    drive, _ = run("start at rest")
    assert [h[1] for h in drive.history] == [True, False] and drive.history[1][0] == pytest.approx(1.0)
    for name in ("re-plan in flight, shorter", "re-plan in flight, longer"):
        drive, rows = run(name)
        (t0, *_), (t1, parked, _, table) = drive.history
        assert len(drive.history) == 2 and not parked and table[3] == drive.history[0][3][3]  # the same t_start
        assert rows[-1, 0] == pytest.approx(SCRIPTS[name][1][int(round(t1 / 0.01))], abs=1e-9)
    drive, rows = run("deferred")
    deferred = rows[:, len(kernels.DRIVE_OUT) + kernels.DS_DEFERRED]
    assert deferred.max() == L1 - 20.0 and deferred[-1] == 0.0 and len(drive.history) == 2
    assert drive.history[1][0] == pytest.approx(41.0) and rows[-1, 4] == pytest.approx(L1 - 20.0, abs=1e-9)  # l_stop
    drive, rows = run("withdrawn")
    assert len(drive.history) == 1 and rows[-1, 0] == pytest.approx(L1 - 150.0, abs=1e-9)  # the run finished
    drive, rows = run("park within 1 mm")
    assert [(h[1], h[2]) for h in drive.history][:2] == [(True, L1), (True, L1)]  # 0.5 mm: parked where it was
    assert drive.history[-1][1] and drive.history[-1][2] == rows[1990, 0]
    drive, rows = run("run not started cancelled")
    assert len(drive.history) == 2 and drive.history[1][3][3] == pytest.approx(1.0)  # the new run starts at 1 s


# ---- the native ElevatorDrive ------------------------------------------------------------------------------
native = pytest.mark.skipif(shutil.which("gcc") is None or sys.platform != "linux",
                            reason="the native build needs gcc on Linux")
OUTPUTS = tuple(kernels.DRIVE_OUT)


@pytest.fixture(scope="module")
def native_drive(native_dir) -> Path:
    """The native ElevatorDrive.fmu of the session's native build (conftest.native_dir)."""
    return native_dir / "ElevatorDrive.fmu"


def _fmu_parameters(kw: dict) -> dict:
    """DriveComponent keywords as the FMUs' parameters (direction 1 up, -1 down; parked false unless given)."""
    out = {"parked": bool(kw.get("parked", False))}
    for k, v in kw.items():
        if k == "direction":
            out[k] = 1 if v == "up" else -1
        elif k != "parked":
            out[k] = float(v)
    return out


def _fmu_rows(fmu: Path, parameters: dict, script: dict, n: int = 5000, h: float = 0.01, t0: float = 0.0):
    """The drive FMU over n steps with command.l set before the steps of ``script``: its output rows and its
    fmu.python_steps count (0 for the native FMU, which has no Python)."""
    from elevator_sway.fmu.master import FMUInstance

    inst = FMUInstance(fmu, "drive")
    try:
        inst.initialise(t0, parameters)
        read = inst.reader(OUTPUTS)
        rows, t = [], t0
        for k in range(n):
            if k in script:
                inst.set({"command.l": script[k]})
            inst.do_step(t, h)
            t += h
            rows.append(read())
        steps = inst.fmu.getInteger([inst.variables["fmu.python_steps"].valueReference])[0]
        return np.array(rows), steps
    finally:
        inst.free()


# non-default runs, none starting at a landing: (DriveComponent keywords, script)
RUNS = {
    "down from 30 m, slow": (dict(l_start=30.0, l_total=120.0, t_total=50.0, v_max=3.0, a_max=0.6, direction="down",
                                  t_start=1.5), {600: 110.0, 2500: 60.0}),
    "up, short": (dict(l_start=100.0, l_total=10.0, t_total=7.5, v_max=2.5, a_max=1.0, t_start=0.0),
                           {100: 95.0, 900: 160.0}),
    "up, Table 2 case 10": (dict(l_start=L1, l_total=150.0, t_total=22.0, v_max=10.0, a_max=1.5, t_start=0.25),
                            {400: 60.0, 3000: 100.0}),
}


@native
@pytest.mark.parametrize("name", list(SCRIPTS) + list(RUNS))
def test_native_drive_equals_the_pythonfmu_drive_and_the_library(native_drive, fmu_dir, monkeypatch, name):
    """The native ElevatorDrive acts on command.l as the pythonfmu one: bit-identical outputs over the scripted
    sequences (start at rest, re-plans in flight, a deferred and a withdrawn command, parking within 1 mm, a
    run not yet started cancelled) and over non-default runs, against the pythonfmu FMU on its compiled fast path
    (which it keeps: no step in Python) and through Python, and against the library's DriveComponent."""
    kw, script = {**SCRIPTS, **RUNS}[name]
    parameters = _fmu_parameters(kw)
    rows, _ = _fmu_rows(native_drive, parameters, script)
    fast, python_steps = _fmu_rows(fmu_dir / "ElevatorDrive.fmu", parameters, script)
    assert python_steps == 0
    assert np.array_equal(rows, fast)
    monkeypatch.setenv("ELEVATOR_SWAY_FMU_FASTPATH", "0")
    slow, python_steps = _fmu_rows(fmu_dir / "ElevatorDrive.fmu", parameters, script)
    assert python_steps == len(rows)
    assert np.array_equal(rows, slow)
    library = _library_rows(DriveComponent(**kw), script)[:, :len(OUTPUTS)]
    assert np.array_equal(rows, library)
    assert np.abs(np.diff(rows[:, 0])).max() > 0


REFUSED = {  # run parameters the setup refuses, and what the message says
    "t_j < 0": ({"t_total": 10.0}, "negative stage time t_j = -25 s"),
    "t_a < 0": ({"t_total": 100.0}, "negative stage time t_a = -60 s"),
    "t_v < 0": ({"l_total": 10.0, "t_total": 8.0}, "negative stage time t_v = -4 s"),
    "rope length": ({"l_start": 50.0, "l_total": 100.0, "t_total": 28.0},
                    "ParameterError: l_start = 50 m with l_total = 100 m (up) runs from a rope length of 50 m to -50 m"),
}


@native
@pytest.mark.parametrize("name", list(REFUSED))
def test_a_run_the_setup_refuses_gives_fmi2error_with_the_pythonfmu_message(native_drive, fmu_dir, name):
    """A run the compiled setup refuses fails fmi2ExitInitializationMode with fmi2Error and the pythonfmu FMU's
    message, word for word (the native one built from the setup's code and the stage times it reports); after
    fmi2Reset the instance runs."""
    from elevator_sway.fmu.master import CosimError, FMUInstance

    bad, words = REFUSED[name]
    messages = []
    for fmu in (native_drive, fmu_dir / "ElevatorDrive.fmu"):
        inst = FMUInstance(fmu, "drive")
        try:
            with pytest.raises(CosimError):
                inst.initialise(0.0, {"parked": False, **bad})
            messages.append(inst.last_error())
            if fmu == native_drive:
                with pytest.raises(CosimError):
                    inst.do_step(0.0, 0.01)
                inst.call("reset", inst.fmu.reset)
                inst.initialise(0.0)
                inst.do_step(0.0, 0.01)
        finally:
            inst.free()
    assert messages[0] == messages[1]
    assert words in messages[0] and messages[0].startswith("initialisation: ")


@native
def test_a_command_the_drive_cannot_plan_is_refused_as_in_the_pythonfmu_drive(native_drive, fmu_dir):
    """A run from rest starts at the time of the command, and a profile starts at t >= 0: a command before t = 0
    is refused by both kinds of FMU with the same message; a range error on a parameter names it."""
    from elevator_sway.fmu.master import CosimError, FMUInstance

    messages = []
    for fmu in (native_drive, fmu_dir / "ElevatorDrive.fmu"):
        inst = FMUInstance(fmu, "drive")
        try:
            inst.initialise(-1.0)
            inst.set({"command.l": L1 - 10.0})
            with pytest.raises(CosimError):
                inst.do_step(-1.0, 0.01)
            messages.append(inst.last_error())
        finally:
            inst.free()
    assert messages[0] == messages[1] == "step at t = -1 s (h = 0.01 s): ProfileError: t_start = -1.0 must be >= 0"
    inst = FMUInstance(native_drive, "drive")
    try:
        with pytest.raises(CosimError, match=r"v_max = 30 m/s is outside its range \(0, 20\] m/s"):
            inst.set({"v_max": 30.0})
    finally:
        inst.free()


@native
def test_native_drive_state_restored_mid_run_continues_bit_identically(native_drive):
    """get/set and serialised FMU state of the native drive taken with a deferred command pending: the
    continuation equals the original one, in the same and in a fresh instance."""
    from elevator_sway.fmu.master import FMUInstance

    kw, script = SCRIPTS["down, then re-planned and deferred"]
    inst = FMUInstance(native_drive, "drive")
    fresh = FMUInstance(native_drive, "fresh")
    try:
        inst.initialise(0.0, _fmu_parameters(kw))
        fresh.initialise(0.0)
        read, read_fresh = inst.reader(OUTPUTS), fresh.reader(OUTPUTS)

        times = [0.0]
        for _ in range(5000):
            times.append(times[-1] + 0.01)  # (as _fmu_rows and _library_rows take them)

        def steps(x, read, k0, k1):
            rows = []
            for k in range(k0, k1):
                if k in script:
                    x.set({"command.l": script[k]})
                x.do_step(times[k], 0.01)
                rows.append(read())
            return np.array(rows)

        steps(inst, read, 0, 1300)  # re-planned at 8 s, the command of 12 s deferred
        state = inst.fmu.getFMUstate()
        blob = inst.fmu.serializeFMUstate(state)
        first = steps(inst, read, 1300, 5000)
        inst.fmu.setFMUstate(state)
        inst.fmu.freeFMUstate(state)
        assert np.array_equal(steps(inst, read, 1300, 5000), first)
        state = fresh.fmu.deSerializeFMUstate(blob)
        fresh.fmu.setFMUstate(state)
        fresh.fmu.freeFMUstate(state)
        assert np.array_equal(steps(fresh, read_fresh, 1300, 5000), first)
        library = _library_rows(DriveComponent(**kw), script)[1300:, :len(OUTPUTS)]
        assert np.array_equal(first, library)
    finally:
        inst.free()
        fresh.free()


@native
def test_native_drive_model_description_and_binary(native_drive, tmp_path):
    """The native drive validates (fmpy), needs libc and libm only, has its run's parameters settable before
    initialisation (fixed, none frozen), command.l an input, and says so in its description."""
    from fmpy.validation import validate_fmu

    from elevator_sway.fmu.native import ALLOWED_UNDEFINED, DRIVE_RUN, undefined_symbols

    assert validate_fmu(str(native_drive)) == []
    with zipfile.ZipFile(native_drive) as z:
        md = ET.fromstring(z.read("modelDescription.xml"))
        so = tmp_path / "ElevatorDrive.so"  # (not into the shared native_dir)
        so.write_bytes(z.read("binaries/linux64/ElevatorDrive.so"))
    symbols = undefined_symbols(so)
    assert symbols and set(symbols) <= ALLOWED_UNDEFINED
    variables = {sv.get("name"): sv for sv in md.find("ModelVariables")}
    for name in DRIVE_RUN:
        assert (variables[name].get("causality"), variables[name].get("variability")) == ("parameter", "fixed")
    assert (variables["command.l"].get("causality"), variables["command.l"].get("variability")) == \
        ("input", "continuous")
    assert md.find("VendorAnnotations/Tool/NativeBuild").findall("Frozen") == []
    assert "command.l plans runs as in the pythonfmu FMU" in md.get("description")


def _bits(x: float) -> str:
    return str(struct.unpack("<Q", struct.pack("<d", x))[0])


def _drive_host(native_drive: Path, tmp_path: Path, platform: str, kw: dict, script: dict, n: int,
                wine=None) -> np.ndarray:
    """tests/native_drive_host.c on the native drive's ``platform`` binary: rows of t and the outputs."""
    from elevator_sway.fmu.native import PLATFORMS
    from elevator_sway.fmu.shim import _fmi_headers

    folder = tmp_path / platform
    with zipfile.ZipFile(native_drive) as z:
        z.extractall(folder)
        md = ET.fromstring(z.read("modelDescription.xml"))
    vr = {sv.get("name"): int(sv.get("valueReference")) for sv in md.find("ModelVariables")}
    if platform == "linux64":
        exe, cmd = folder / "host", ["gcc", "-ldl"]
        binary, uri = folder / "binaries" / "linux64" / "ElevatorDrive.so", (folder / "resources").as_uri()
    else:
        exe, cmd = folder / "host.exe", [PLATFORMS["win64"][1], "-D__USE_MINGW_ANSI_STDIO=1", "-static-libgcc"]
        binary = "Z:" + str((folder / "binaries" / "win64" / "ElevatorDrive.dll").resolve()).replace("/", "\\")
        uri = "file:///Z:" + str((folder / "resources").resolve())
    subprocess.run([cmd[0], "-O1", "-std=gnu99", "-Wall", "-Werror", f"-I{_fmi_headers()}", "-o", str(exe),
                    str(ROOT / "tests" / "native_drive_host.c"), *cmd[1:]], check=True)
    p = _fmu_parameters(kw)
    reals = [(vr[k], v) for k, v in p.items() if k not in ("parked", "direction")]
    plan = [f"{binary} {uri} {md.get('guid')}",
            f"{vr['parked']} {int(p['parked'])} {vr['direction']} {p.get('direction', 1)}",
            f"{len(reals)} " + " ".join(f"{r} {_bits(v)}" for r, v in reals),
            f"{vr['command.l']} {len(OUTPUTS)} " + " ".join(str(vr[o]) for o in OUTPUTS),
            f"{n} {_bits(0.01)}",
            f"{len(script)} " + " ".join(f"{k} {_bits(c)}" for k, c in script.items())]
    (folder / "plan.txt").write_text("\n".join(plan) + "\n")
    if platform == "linux64":
        r = subprocess.run([str(exe), str(folder / "plan.txt")], capture_output=True, text=True, timeout=120,
                           env={"PATH": os.environ.get("PATH", "/usr/bin:/bin")})
    else:
        r = wine([str(exe), "Z:" + str((folder / "plan.txt").resolve()).replace("/", "\\")])
    assert r.returncode == 0, r.stderr
    return np.array([[float(x) for x in row.split()] for row in r.stdout.splitlines()])


def _find_wine64() -> str | None:
    for candidate in (shutil.which("wine64"), "/usr/lib/wine/wine64", "/usr/lib64/wine/wine64"):
        if candidate and os.access(candidate, os.X_OK):
            return candidate
    return None


@native
def test_native_drive_from_a_plain_c_master(native_drive, tmp_path):
    """A plain C master (tests/native_drive_host.c, run with an environment of PATH alone) runs the native drive
    with a run set and command.l scripted, and gives the rows fmpy gives for the same run."""
    kw, script = SCRIPTS["down, then re-planned and deferred"]
    linux = _drive_host(native_drive, tmp_path, "linux64", kw, script, 5000)
    rows, _ = _fmu_rows(native_drive, _fmu_parameters(kw), script)
    assert np.array_equal(linux[:, 1:], rows)


@native
@pytest.mark.slow
@pytest.mark.skipif(_find_wine64() is None or shutil.which("x86_64-w64-mingw32-gcc") is None,
                    reason="needs wine64 and x86_64-w64-mingw32-gcc (apt-get install wine64 gcc-mingw-w64-x86-64)")
def test_native_drive_under_wine_gives_the_linux_rows(native_drive, tmp_path):
    """The same C master built for Windows runs the win64 DLL under wine64 (a prefix of its own; Wine, not
    Windows) and gives the Linux rows bit for bit (the drive's code is IEEE arithmetic and sqrt only: no libm
    function). About 10 s (Wine's first start), so under -m slow."""
    kw, script = SCRIPTS["down, then re-planned and deferred"]
    linux = _drive_host(native_drive, tmp_path, "linux64", kw, script, 5000)
    prefix = tmp_path / "wineprefix"
    prefix.mkdir()
    env = {"PATH": os.environ.get("PATH", "/usr/bin:/bin"), "HOME": str(prefix), "WINEPREFIX": str(prefix),
           "WINEDEBUG": "-all", "WINEDLLOVERRIDES": "mscoree,mshtml=", "TMPDIR": str(prefix)}
    wine64 = _find_wine64()

    def wine(args):
        return subprocess.run([wine64, *args], capture_output=True, text=True, env=env, timeout=600)

    try:
        windows = _drive_host(native_drive, tmp_path, "win64", kw, script, 5000, wine)
    finally:
        server = Path(wine64).with_name("wineserver")
        subprocess.run([str(server) if server.exists() else "wineserver", "-k"], env=env, capture_output=True,
                       timeout=60)
    assert np.array_equal(windows, linux)


@native
@pytest.mark.slow
def test_native_drive_in_the_operated_quake_cosimulation(native_drive, fmu_dir, tmp_path):
    """The native drive in place of the pythonfmu one in the operated quake co-simulation (the pythonfmu elevator,
    modal building on the ground record and SwayOperation; fmpy master): the operation's command parks the car
    at a landing, and every row equals the all-pythonfmu run bit for bit. About 8 s, so under -m slow."""
    from elevator_sway.fmu.master import Cosimulation
    from elevator_sway.solver import COLUMNS

    mixed = tmp_path / "fmu"
    mixed.mkdir()
    for name in ("ElevatorRopeCarRail", "BuildingSway", "SwayOperation"):
        shutil.copy(fmu_dir / f"{name}.fmu", mixed)
    shutil.copy(native_drive, mixed)
    runs = []
    for folder in (fmu_dir, mixed):
        with Cosimulation("quake-down-5-operated", fmu_dir=folder) as c:
            runs.append(c.advance(6000))  # 60 s
    assert np.array_equal(runs[0], runs[1])
    l = runs[1][:, COLUMNS.index("drive.l")]
    import elevator_sway as es

    run = es.experiment("down-5").drive
    landings = [Parameters().rope_length_at_landing(k) for k in range(1, Parameters().n_landings + 1)]
    assert l[0] == pytest.approx(run.l_start)  # down-5's run, ...
    assert l[-1] < run.l_end - 1.0 and min(abs(l[-1] - x) for x in landings) < 1e-9  # ... parked at a landing before its end
