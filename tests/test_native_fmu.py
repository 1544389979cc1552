"""The native FMUs (``python build_fmu.py --native``, :mod:`elevator_sway.fmu.native`): binaries without Python.

Built once per session (about a minute: numba compiles the kernels afresh for the pinned CPU). Checked:
the binaries' undefined symbols (libc and libm only), fmpy.validate_fmu, the same variables as the pythonfmu
FMUs, a plain C master with no Python in its process, Ecos with no Python, the same numbers as the pythonfmu co-simulation, bad
input and frozen parameters refused with fmi2Error and a message, corrupt resources, FMU state, 16 instances.
"""
from __future__ import annotations

import math
import os
import re
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest

from elevator_sway import Parameters
from elevator_sway.fmu.components import ELEVATOR_OUTPUTS
from elevator_sway.fmu.master import CosimError, Cosimulation, FMUInstance
from elevator_sway.fmu.native import (
    ALLOWED_UNDEFINED,
    NATIVE_CPU,
    NATIVE_FMUS,
    RECORD_FILE_VARIABLES,
    read_resources,
    undefined_symbols,
)
from elevator_sway.solver import COLUMNS

ROOT = Path(__file__).resolve().parent.parent
pytestmark = pytest.mark.skipif(shutil.which("gcc") is None or sys.platform != "linux",
                                reason="the native build needs gcc on Linux")


def _unpack(fmu: Path, into: Path) -> Path:
    folder = into / fmu.stem
    with zipfile.ZipFile(fmu) as z:
        z.extractall(folder)
    return folder


def _variables(fmu: Path) -> dict[str, dict]:
    with zipfile.ZipFile(fmu) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    out = {}
    for sv in root.find("ModelVariables"):
        typ = sv[0]
        out[sv.get("name")] = {"vr": int(sv.get("valueReference")), "causality": sv.get("causality"),
                               "type": typ.tag, "unit": typ.get("unit"), "min": typ.get("min"), "max": typ.get("max"),
                               "variability": sv.get("variability")}
    return out


def _guid(fmu: Path) -> str:
    with zipfile.ZipFile(fmu) as z:
        return ET.fromstring(z.read("modelDescription.xml")).get("guid")


def test_binaries_need_libc_and_libm_only(native_dir, tmp_path):
    for name in NATIVE_FMUS:
        folder = _unpack(native_dir / f"{name}.fmu", tmp_path)
        so = folder / "binaries" / "linux64" / f"{name}.so"
        symbols = undefined_symbols(so)
        assert symbols, "nm -u listed nothing: the check would pass vacuously"
        assert set(symbols) <= ALLOWED_UNDEFINED, set(symbols) - ALLOWED_UNDEFINED
        assert not [s for s in symbols if s.startswith(("Py", "_Py", "NRT_", "numba"))]
        needed = subprocess.run(["readelf", "-d", str(so)], capture_output=True, text=True).stdout
        libs = sorted(line.split("[")[1].rstrip("]") for line in needed.splitlines() if "(NEEDED)" in line)
        assert set(libs) <= {"libc.so.6", "libm.so.6"}, libs


def test_native_fmus_validate_with_the_pythonfmu_variables(native_dir, fmu_dir):
    from fmpy.validation import validate_fmu

    for name in NATIVE_FMUS:
        path = native_dir / f"{name}.fmu"
        assert validate_fmu(str(path)) == []
        native, python = _variables(path), _variables(fmu_dir / f"{name}.fmu")
        # every variable but BuildingSway's record file and its qualifiers (the native wrapper has no Strings; a
        # record comes through ground.a)
        python = {k: v for k, v in python.items() if k not in RECORD_FILE_VARIABLES}
        assert all(p["type"] != "String" for p in python.values())
        assert list(native) == list(python)
        for var, p in python.items():
            n = native[var]
            assert (n["vr"], n["causality"], n["type"], n["unit"], n["min"], n["max"]) == \
                   (p["vr"], p["causality"], p["type"], p["unit"], p["min"], p["max"]), var
            if name == "BuildingSway":  # the elevator's and the drive's parameters are frozen: fixed
                assert n["variability"] == p["variability"], var
    with zipfile.ZipFile(native_dir / "ElevatorRopeCarRail.fmu") as z:
        md = z.read("modelDescription.xml").decode()
    assert f'cpu="{NATIVE_CPU}"' in md and '<Frozen name="k_sr" value="' in md
    assert 'needsExecutionTool="false"' in md
    with zipfile.ZipFile(native_dir / "ElevatorRopeCarRail.fmu") as z:
        arrays = read_resources(z.read("resources/native.bin"))
    keys = [tuple(k) for k in arrays["dt.keys"][:, :3]]
    assert keys == sorted(set(keys))  # the wrapper's binary search needs them sorted and unique
    assert (arrays["dt.keys"][:, 3] > 0).all()
    assert Parameters().rope_length_at_landing(1) in arrays["start.l"].tolist()


def _c_host(tmp_path: Path, platform: str = "linux64", source: str = "native_host") -> Path:
    """tests/<source>.c compiled for ``platform``: a Linux executable, or a Windows one (mingw-w64)."""
    from elevator_sway.fmu.native import PLATFORMS
    from elevator_sway.fmu.shim import _fmi_headers

    if platform == "linux64":
        exe, cmd = tmp_path / source, ["gcc", "-ldl"]
    else:
        exe, cmd = tmp_path / f"{source}.exe", [PLATFORMS["win64"][1], "-D__USE_MINGW_ANSI_STDIO=1",
                                                "-static-libgcc", "-lpsapi"]
    subprocess.run([cmd[0], "-O1", "-std=gnu99", "-Wall", "-Werror", f"-I{_fmi_headers()}", "-o", str(exe),
                    str(ROOT / "tests" / f"{source}.c"), *cmd[1:]], check=True)
    return exe


def _windows_path(path: Path) -> str:
    """A Linux path as Wine sees it: drive Z: is the root folder."""
    return "Z:" + str(path.resolve()).replace("/", "\\")


def _run_c_host(native_dir: Path, tmp_path: Path, steps: int, parked: bool, platform: str = "linux64",
                wine=None) -> tuple[str, np.ndarray]:
    """Run the C master on the native FMUs' ``platform`` binaries (win64: under ``wine``) over ``steps`` steps of
    10 ms; returns its first line and its rows (t, ELEVATOR_OUTPUTS, then _HOST_INPUTS: what the elevator takes
    from building and drive)."""
    exe = _c_host(tmp_path, platform)
    parts, names = [], ("BuildingSway", "ElevatorDrive", "ElevatorRopeCarRail")
    for name in names:
        folder = _unpack(native_dir / f"{name}.fmu", tmp_path)
        guid = _guid(native_dir / f"{name}.fmu")
        if platform == "linux64":
            parts.append(f"{folder / 'binaries' / 'linux64' / (name + '.so')} {(folder / 'resources').as_uri()} {guid}")
        else:  # as a Windows host passes them: a DLL path and a file:///Z:/... URI
            dll = _windows_path(folder / "binaries" / "win64" / f"{name}.dll")
            parts.append(f"{dll} file:///{_windows_path(folder / 'resources').replace(chr(92), '/')} {guid}")
    vb, vd, ve = (_variables(native_dir / f"{n}.fmu") for n in names)
    pairs = [(vb["y_roof"], "building.y_roof"), (vb["v_roof"], "building.v_roof"), (vd["l"], "drive.l"),
             (vd["v"], "drive.v"), (vd["a"], "drive.a")]
    plan = "\n".join(parts) + f"\n{steps} 0.01\n{vd['parked']['vr']} {int(parked)}\n"
    plan += " ".join(f"{s['vr']} {ve[d]['vr']}" for s, d in pairs) + "\n"
    plan += f"{len(ELEVATOR_OUTPUTS)} " + " ".join(str(ve[n]["vr"]) for n in ELEVATOR_OUTPUTS) + "\n"
    (tmp_path / "plan.txt").write_text(plan)
    if platform == "linux64":
        env = {"PATH": os.environ.get("PATH", "/usr/bin:/bin")}  # no PYTHONHOME, PYTHONPATH, LD_LIBRARY_PATH
        r = subprocess.run([str(exe), str(tmp_path / "plan.txt")], capture_output=True, text=True, env=env,
                           timeout=120)
    else:
        r = wine([str(exe), _windows_path(tmp_path / "plan.txt")])
    assert r.returncode == 0, r.stderr
    first, *rows = r.stdout.splitlines()
    return first, np.array([[float(x) for x in row.split()] for row in rows])


_HOST_INPUTS = ["building.y_roof", "building.v_roof", "drive.l", "drive.v", "drive.a"]


class Wine:
    """wine64 with a prefix of its own in a temporary folder, no display, no debug output."""

    def __init__(self, wine64: str, prefix: Path):
        self.wine64 = wine64
        self.env = {"PATH": os.environ.get("PATH", "/usr/bin:/bin"), "HOME": str(prefix), "WINEPREFIX": str(prefix),
                    "WINEDEBUG": "-all", "WINEDLLOVERRIDES": "mscoree,mshtml=", "TMPDIR": str(prefix)}
        server = Path(wine64).with_name("wineserver")
        self.server = str(server) if server.exists() else shutil.which("wineserver")

    def __call__(self, args: list[str], timeout: float = 600) -> subprocess.CompletedProcess:
        # the first call creates the prefix (about 5-30 s); a slow machine is given time, never skipped
        return subprocess.run([self.wine64, *args], capture_output=True, text=True, env=self.env, timeout=timeout)

    def stop(self) -> None:
        if self.server:
            subprocess.run([self.server, "-k"], env=self.env, capture_output=True, timeout=60)


def _find_wine64() -> str | None:
    for candidate in (shutil.which("wine64"), "/usr/lib/wine/wine64", "/usr/lib64/wine/wine64"):
        if candidate and os.access(candidate, os.X_OK):
            return candidate
    return None


@pytest.fixture(scope="session")
def wine(tmp_path_factory, native_dir):
    """A Wine to run the win64 binaries in; skipped (naming what is missing) only if wine64 or the cross compiler
    is not installed."""
    wine64 = _find_wine64()
    if wine64 is None or shutil.which("x86_64-w64-mingw32-gcc") is None:
        pytest.skip("the win64 test needs wine64 and x86_64-w64-mingw32-gcc (apt-get install wine64 "
                    "gcc-mingw-w64-x86-64)")
    w = Wine(wine64, tmp_path_factory.mktemp("wineprefix"))
    try:
        yield w
    finally:
        w.stop()


def test_plain_c_master_without_python_gives_the_fmpy_masters_numbers(native_dir, tmp_path):
    first, rows = _run_c_host(native_dir, tmp_path, 300, parked=False)  # up-5's first 3 s
    assert first == "libpython 0"
    rows = rows[:, :1 + len(ELEVATOR_OUTPUTS)]
    with Cosimulation("up-5", fmu_dir=native_dir) as c:
        ref = c.advance(300)
    idx = [COLUMNS.index(n) for n in ELEVATOR_OUTPUTS]
    assert np.array_equal(rows[:, 0], ref[:, 0])
    assert np.array_equal(rows[:, 1:], ref[:, idx])
    assert np.abs(ref[:, COLUMNS.index("rope.y_mid")]).max() > 0  # the car moved and the rope swung


def _relative(a: np.ndarray, b: np.ndarray) -> float:
    scale = np.maximum(np.abs(b).max(axis=0), 1e-300)
    return float((np.abs(a - b).max(axis=0) / scale).max())



_HAS_MINGW = shutil.which("x86_64-w64-mingw32-gcc") is not None


@pytest.mark.skipif(not _HAS_MINGW, reason="the win64 binaries are built only with x86_64-w64-mingw32-gcc "
                                           "(apt-get install gcc-mingw-w64-x86-64)")
def test_win64_dlls_import_kernel32_and_msvcrt_only_and_export_fmi2(native_dir, tmp_path):
    from elevator_sway.fmu.native import ALLOWED_WIN64_IMPORTS, WIN64_TESTED, dll_exports, dll_imports

    for name in NATIVE_FMUS:
        folder = _unpack(native_dir / f"{name}.fmu", tmp_path)
        dll = folder / "binaries" / "win64" / f"{name}.dll"
        imports = dll_imports(dll)
        assert "kernel32.dll" in imports and imports["msvcrt.dll"], imports  # the parse found the tables
        assert set(imports) <= ALLOWED_WIN64_IMPORTS, imports
        functions = [f for fs in imports.values() for f in fs]
        assert not [f for f in functions if f.startswith(("Py", "_Py", "NRT_", "numba"))]
        exports = dll_exports(dll)
        assert "fmi2Instantiate" in exports and "fmi2DoStep" in exports
        assert all(e.startswith("fmi2") for e in exports), exports
        md = (folder / "modelDescription.xml").read_text()
        assert 'platform="linux64 win64"' in md and f'tested="{WIN64_TESTED}"' in md and WIN64_TESTED in md


def _wine_against_linux(native_dir, tmp_path, wine, steps: int, parked: bool) -> tuple[np.ndarray, np.ndarray]:
    first_w, rows_w = _run_c_host(native_dir, tmp_path / "win64", steps, parked, "win64", wine)
    first_l, rows_l = _run_c_host(native_dir, tmp_path / "linux64", steps, parked)
    assert first_w == first_l == "libpython 0"
    assert rows_w.shape == rows_l.shape == (steps, 1 + len(ELEVATOR_OUTPUTS) + len(_HOST_INPUTS))
    return rows_w, rows_l


def test_win64_dlls_under_wine_give_the_linux_numbers(native_dir, tmp_path, wine):
    """The C master built for Windows runs the win64 DLLs under wine64: the whole of up-5 (46 s) equals the
    Linux binaries' run bit for bit, every output and the building's and drive's. The moving car's contacts
    amplify any last-bit difference of the sway to 1e-5 of a column's peak (test_the_library_amplifies_an_ulp_in_up5):
    this holds because the building takes elevator_sway.elementary's sin and cos on both platforms, not glibc's
    or mingw-w64's (with those, the run left 1e-9 at 39 s; docs/native-fmu.md)."""
    (tmp_path / "win64").mkdir()
    (tmp_path / "linux64").mkdir()
    rows_w, rows_l = _wine_against_linux(native_dir, tmp_path, wine, 4600, parked=False)
    assert np.array_equal(rows_w, rows_l)
    assert np.abs(rows_l[:, 1 + ELEVATOR_OUTPUTS.index("rope.y_mid")]).max() > 0.1  # the rope swung
    assert np.abs(rows_l[:, 1 + len(ELEVATOR_OUTPUTS) + 1]).max() > 0  # the building swayed (v_roof)
    assert np.abs(rows_l[:, 1 + ELEVATOR_OUTPUTS.index("plate.P_LL")]).max() > 0  # the plates were hit


def _binary_and_uri(native_dir: Path, tmp_path: Path, name: str, platform: str) -> str:
    """'<binary> <resources URI> <GUID>' of an unpacked native FMU, as a host of ``platform`` names them."""
    folder = _unpack(native_dir / f"{name}.fmu", tmp_path)
    guid = _guid(native_dir / f"{name}.fmu")
    if platform == "linux64":
        return f"{folder / 'binaries' / 'linux64' / (name + '.so')} {(folder / 'resources').as_uri()} {guid}"
    dll = _windows_path(folder / "binaries" / "win64" / f"{name}.dll")
    return f"{dll} file:///{_windows_path(folder / 'resources').replace(chr(92), '/')} {guid}"


def _building_host(native_dir: Path, tmp_path: Path, platform: str, wine=None) -> np.ndarray:
    """tests/native_building_host.c on the native BuildingSway of ``platform``: rows of t, y_roof, v_roof,
    a_roof."""
    exe = _c_host(tmp_path, platform, "native_building_host")
    v = _variables(native_dir / "BuildingSway.fmu")
    names = ["excitation", "T1", "A_roof", "t_start", "zeta", "participation", "modal_mass", "ground.a", "wind.F",
             "y_roof", "v_roof", "a_roof"]
    plan = _binary_and_uri(native_dir, tmp_path, "BuildingSway", platform) + "\n"
    plan += " ".join(str(v[n]["vr"]) for n in names) + "\n"
    (tmp_path / "plan.txt").write_text(plan)
    if platform == "linux64":
        r = subprocess.run([str(exe), str(tmp_path / "plan.txt")], capture_output=True, text=True, timeout=120,
                           env={"PATH": os.environ.get("PATH", "/usr/bin:/bin")})
    else:
        r = wine([str(exe), _windows_path(tmp_path / "plan.txt")])
    assert r.returncode == 0, r.stderr
    return np.array([[float(x) for x in row.split()] for row in r.stdout.splitlines()])


def test_win64_modal_building_tuned_mid_run_under_wine(native_dir, fmu_dir, tmp_path, wine):
    """The modal BuildingSway with its tunable parameters set between communication points and the step halved
    (tests/native_building_host.c, exact inputs): the Linux C master equals the pythonfmu FMU through fmpy bit
    for bit, and the win64 DLL under wine64 equals the Linux binary bit for bit (exp, expm1, sin, cos are
    elevator_sway.elementary's in both)."""
    (tmp_path / "win64").mkdir()
    (tmp_path / "linux64").mkdir()
    linux = _building_host(native_dir, tmp_path / "linux64", "linux64")
    windows = _building_host(native_dir, tmp_path / "win64", "win64", wine)
    inst = FMUInstance(fmu_dir / "BuildingSway.fmu", "building")
    try:  # the same run through fmpy on the pythonfmu FMU
        inst.initialise(0.0, {"excitation": 2, "T1": 3.0, "t_start": 0.25})
        read = inst.reader(("y_roof", "v_roof", "a_roof"))
        rows, t = [], 0.0
        for k in range(3000):
            h = 0.01 if k < 2000 else 0.005
            inst.set(_BUILDING_SETS.get(k, {}))
            inst.set({"ground.a": 1.5 * float((k * 37) % 200 - 100) / 100.0,
                      "wind.F": 2e5 * float((k * 11) % 90 - 45) / 45.0})
            inst.do_step(t, h)
            t += h
            rows.append(read())
    finally:
        inst.free()
    assert np.array_equal(linux[:, 1:], np.array(rows))
    assert np.abs(linux[:, 1]).max() > 1e-3  # the roof moved
    assert np.array_equal(windows, linux)


@pytest.mark.slow
def test_win64_under_wine_stationary_bottom_over_the_whole_run(native_dir, tmp_path, wine):
    (tmp_path / "win64").mkdir()
    (tmp_path / "linux64").mkdir()
    rows_w, rows_l = _wine_against_linux(native_dir, tmp_path, wine, 12000, parked=True)
    assert np.array_equal(rows_w, rows_l)  # the whole run, bit for bit
    with Cosimulation("stationary-bottom", fmu_dir=native_dir) as c:  # the C master is the fmpy master
        ref = c.advance(12000)
    assert np.array_equal(rows_l[:, 1:1 + len(ELEVATOR_OUTPUTS)],
                          ref[:, [COLUMNS.index(n) for n in ELEVATOR_OUTPUTS]])


@pytest.mark.slow
def test_the_library_amplifies_an_ulp_in_up5():
    """Why the building's sin and cos must give the same bits on every platform (elevator_sway.elementary): the
    library itself, with A_roof one ulp larger, leaves 1e-9 relative in up-5 (measured: 1.6e-5 of a column's
    peak), while the parked run stays within it."""
    from elevator_sway.simulate import simulate

    p0 = Parameters()
    p1 = Parameters(A_roof=math.nextafter(p0.A_roof, 1.0))
    moving = [np.asarray(simulate("up-5", p).data) for p in (p0, p1)]
    parked = [np.asarray(simulate("stationary-bottom", p).data) for p in (p0, p1)]
    assert _relative(moving[1], moving[0]) > 1e-9
    assert _relative(parked[1], parked[0]) < 1e-9


def test_native_equals_the_pythonfmu_cosimulation_short(native_dir, fmu_dir):
    """up-5's first 8 s: bit-identical on this machine; within 1e-9 relative (of each column's peak) wherever the
    host's JIT target differs from the native build's pinned one (fastmath permits FMA and vector width to differ)."""
    with Cosimulation("up-5", fmu_dir=native_dir) as c:
        native = c.advance(800)
    with Cosimulation("up-5", fmu_dir=fmu_dir) as c:
        python = c.advance(800)
    assert _relative(native, python) <= 1e-9


_PINNED_RUN = """
import sys, numpy as np
from elevator_sway.fmu.master import Cosimulation
with Cosimulation(sys.argv[1], fmu_dir=sys.argv[2]) as c:
    np.save(sys.argv[3], c.advance(int(sys.argv[4])))
"""


@pytest.mark.slow
@pytest.mark.parametrize("scenario, steps", [("stationary-bottom", 12000), ("up-5", 4600)])
def test_native_is_bit_identical_to_the_pinned_jit_over_the_whole_run(native_dir, fmu_dir, tmp_path, scenario, steps):
    with Cosimulation(scenario, fmu_dir=native_dir) as c:
        native = c.advance(steps)
    env = dict(os.environ, NUMBA_CPU_NAME=NATIVE_CPU, NUMBA_CPU_FEATURES="")
    subprocess.run([sys.executable, "-c", _PINNED_RUN, scenario, str(fmu_dir), str(tmp_path / "p.npy"), str(steps)],
                   env=env, check=True, timeout=900)
    assert np.array_equal(native, np.load(tmp_path / "p.npy"))


def _instance(native_dir: Path, name: str, label: str = "x") -> FMUInstance:
    return FMUInstance(native_dir / f"{name}.fmu", label)


def _refused(native_dir: Path, name: str, action, match: str) -> None:
    """``action(instance)`` on a fresh instance must fail with fmi2Error and a message matching ``match``; the
    instance then stays in error (as the pythonfmu FMUs) until fmi2Reset, after which it runs."""
    inst = _instance(native_dir, name)
    try:
        with pytest.raises(CosimError, match=match):
            action(inst)
        with pytest.raises(CosimError):
            inst.initialise(0.0)
        inst.call("reset", inst.fmu.reset)
        inst.initialise(0.0)
        inst.do_step(0.0, 0.01)
    finally:
        inst.free()


def test_frozen_parameter_and_bad_input_are_refused_with_a_message(native_dir):
    e = _instance(native_dir, "ElevatorRopeCarRail")
    try:
        e.set({"k_sr": Parameters().k_sr})  # the frozen value itself is accepted
    finally:
        e.free()
    elevator, building, drive = "ElevatorRopeCarRail", "BuildingSway", "ElevatorDrive"
    _refused(native_dir, elevator, lambda e: e.set({"k_sr": 1000.0}),
             r"k_sr = 1000: this native FMU was built for k_sr = .*rebuild with python build_fmu.py --native "
             r"--set k_sr=1000")
    _refused(native_dir, elevator, lambda e: e.set({"drive.v": math.nan}), r"drive.v = nan m/s is not finite")
    _refused(native_dir, elevator, lambda e: e.set({"car.y": 1.0}), "car.y is an output variable")

    def outside(e):
        e.initialise(0.0)
        e.set({"drive.l": 500.0})
        e.do_step(0.0, 0.01)

    _refused(native_dir, elevator, outside, r"drive.l = 500 m is outside the hoistway: the rope length must lie in "
                                            r"\[5.4, 167.4\] m")

    def gap(e):
        e.initialise(0.0)
        e.do_step(0.5, 0.01)

    _refused(native_dir, elevator, gap, "communication point t = 0.5 s does not match the component's time 0 s")
    def far(e):
        e.initialise(0.0, {"drive.v": -5.0})
        e.do_step(0.0, 1.0)  # 5 m of rope in one step: wider than the frozen ranges

    _refused(native_dir, elevator, far,
             r"no frozen stability bound for rope lengths \[162, 167.39999999999998\] m at accelerations down to -1.5")
    _refused(native_dir, elevator, lambda e: e.initialise(0.0, {"drive.l": 100.123}),
             "drive.l = 100.123 m at the start: this native build froze the parked equilibrium at the landings")
    _refused(native_dir, building, lambda b: b.set({"T1": 0.1}), r"T1 = 0.1 s is outside its range \[0.2, 30\] s")

    def retune_excitation(b):
        b.initialise(0.0, {"excitation": 2})
        b.do_step(0.0, 0.01)
        b.set({"excitation": 1})

    _refused(native_dir, building, retune_excitation, "excitation is a fixed parameter: it can be set only before")

    def retune_out_of_range(b):
        b.initialise(0.0)
        b.do_step(0.0, 0.01)
        b.set({"T1": 40.0})

    _refused(native_dir, building, retune_out_of_range, r"T1 = 40 s is outside its range \[0.2, 30\] s")
    _refused(native_dir, drive, lambda d: d.set({"v_max": 30.0}), r"v_max = 30 m/s is outside its range \(0, 20\] m/s")


def test_sine_building_beyond_its_phase_range_is_refused_with_the_pythonfmu_message(native_dir):
    """A step whose sine phase passes elementary.TRIG_MAX: fmi2Error with BuildingComponent's message (the phase,
    the limit, the last time reachable at this T1), the step before it run."""
    from elevator_sway import elementary
    from elevator_sway.fmu.components import BuildingComponent

    limit = elementary.TRIG_MAX * 0.2 / (2 * math.pi)
    comp = BuildingComponent("sine", T1=0.2, t0=limit - 1.0)
    comp.step(limit - 1.0, 0.5)
    with pytest.raises(ValueError) as python:
        comp.step(limit - 0.5, 1.0)

    def late(b):
        b.initialise(limit - 1.0, {"T1": 0.2})
        b.do_step(limit - 1.0, 0.5)
        b.do_step(limit - 0.5, 1.0)

    _refused(native_dir, "BuildingSway", late, re.escape(str(python.value)))


_BUILDING_SETS = {500: {"T1": 2.2, "A_roof": 0.3}, 1200: {"t_start": 15.0, "zeta": 0.1},
                  1900: {"participation": 1.2, "modal_mass": 5e6, "T1": 5.5}, 2500: {"T1": 5.5}}


def _building_steps(inst: FMUInstance, k0: int, t: float, k_end: int) -> list[np.ndarray]:
    """Steps k0 to k_end of the building run (from time t [s]): ground.a and wind.F changing every step, the tunable parameters of
    _BUILDING_SETS set between communication points (the last to the value it has), the step halved from step
    2000 on (the modal propagator set up again); rows of (y_roof, v_roof, a_roof)."""
    read = inst.reader(("y_roof", "v_roof", "a_roof"))
    rows = []
    for k in range(k0, k_end):
        h = 0.01 if k < 2000 else 0.005
        inst.set(_BUILDING_SETS.get(k, {}))
        inst.set({"ground.a": 1.5 * math.sin(0.37 * k), "wind.F": 2e5 * math.cos(0.11 * k)})
        inst.do_step(t, h)
        rows.append(read())
        t += h
    return rows


def _building_run(fmu: Path, excitation: int, checkpoint: bool = False) -> np.ndarray:
    """The building over 3000 steps (_building_steps). ``checkpoint``: the FMU state is taken and serialised
    after step 1900's sets, before its step (a retune pending), the run continued to its end, then the state
    deserialised and restored and the rest run again: the rows of that second pass."""
    inst = FMUInstance(fmu, "building")
    try:
        inst.initialise(0.0, {"excitation": excitation, "T1": 3.0, "t_start": 0.25})
        rows = _building_steps(inst, 0, 0.0, 1900)
        if not checkpoint:
            return np.array(rows + _building_steps(inst, 1900, 19.0, 3000))
        inst.set(_BUILDING_SETS[1900])
        state = inst.fmu.getFMUstate()
        blob = inst.fmu.serializeFMUstate(state)
        inst.fmu.freeFMUstate(state)
        _building_steps(inst, 1900, 19.0, 3000)
        state = inst.fmu.deSerializeFMUstate(blob)
        inst.fmu.setFMUstate(state)
        inst.fmu.freeFMUstate(state)
        return np.array(rows + _building_steps(inst, 1900, 19.0, 3000))
    finally:
        inst.free()


@pytest.mark.parametrize("excitation", [1, 2])
def test_building_tuned_mid_run_equals_the_pythonfmu_fmu(native_dir, fmu_dir, excitation):
    """The native BuildingSway, sine (1) or fundamental mode under ground.a and wind.F (2), with its tunable
    parameters changed between communication points, equals the pythonfmu FMU bit for bit (the building's
    kernels use no fastmath: the same IEEE operations and elementary's sin, cos, exp, expm1 in both), also after a
    serialised FMU state taken with a change pending is restored."""
    path = native_dir / "BuildingSway.fmu"
    native = _building_run(path, excitation)
    python = _building_run(fmu_dir / "BuildingSway.fmu", excitation)
    assert np.array_equal(native, python)
    assert np.array_equal(_building_run(path, excitation, checkpoint=True), native)
    assert np.abs(native[:, 0]).max() > 1e-3 and np.abs(np.diff(native[1190:1210, 0])).max() > 0
    with zipfile.ZipFile(path) as z:
        md = ET.fromstring(z.read("modelDescription.xml"))
    variability = {sv.get("name"): sv.get("variability") for sv in md.find("ModelVariables")}
    assert [n for n, v in variability.items() if v == "tunable"] == \
        ["T1", "A_roof", "t_start", "zeta", "participation", "modal_mass"]


@pytest.mark.parametrize("damage", ["missing", "truncated", "flipped"])
def test_missing_or_corrupt_resources_fail_instantiation_with_a_message(native_dir, tmp_path, damage):
    src = native_dir / "ElevatorRopeCarRail.fmu"
    bad = tmp_path / "ElevatorRopeCarRail.fmu"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(bad, "w") as zout:
        for info in zin.infolist():
            data = zin.read(info.filename)
            if info.filename == "resources/native.bin":
                if damage == "missing":
                    continue
                if damage == "truncated":
                    data = data[:len(data) // 2]
                else:
                    data = bytearray(data)
                    data[len(data) // 2] ^= 1
                    data = bytes(data)
            zout.writestr(info, data)
    expected = {"missing": "cannot open the frozen model", "truncated": "is corrupt",
                "flipped": "is corrupt .its hash does not match"}[damage]
    with pytest.raises(CosimError, match=expected):
        FMUInstance(bad, "damaged")


def test_state_get_set_and_serialize_continue_bit_identically(native_dir):
    with Cosimulation("up-5", fmu_dir=native_dir) as c:
        c.advance(100)
        blob = c.checkpoint()
        straight = c.advance(300)
        c.restore(blob)
        again = c.advance(300)
    with Cosimulation("up-5", fmu_dir=native_dir) as c:
        c.restore(blob)  # deserialised into fresh instances
        fresh = c.advance(300)
    assert np.array_equal(straight, again) and np.array_equal(straight, fresh)
    assert not np.array_equal(straight[0], straight[-1])


def test_sixteen_instances_interleaved_equal_one_alone(native_dir):
    def run(n: int) -> list[np.ndarray]:
        sims = [Cosimulation("up-5", fmu_dir=native_dir) for _ in range(n)]
        try:
            out = [[] for _ in range(n)]
            for _ in range(20):
                for i, s in enumerate(sims):
                    out[i].append(s.advance(10))
            return [np.concatenate(o) for o in out]
        finally:
            for s in sims:
                s.close()

    alone = run(1)[0]
    many = run(16)
    assert all(np.array_equal(alone, m) for m in many)


def test_a_set_the_setup_refuses_fails_the_build_with_the_librarys_message(tmp_path):
    cmd = [sys.executable, str(ROOT / "build_fmu.py"), "--out", str(tmp_path), "--native"]
    r = subprocess.run(cmd + ["--set", "k_sr=-1"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 2
    assert "k_sr = -1.0 [N/m] is outside the allowed range [1, 1e+09]" in r.stderr
    r = subprocess.run(cmd + ["--set", "n_landings=1.5"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 2 and "--set n_landings=1.5: not a value of type int" in r.stderr
    assert not (tmp_path / "fmu-native").exists() or not list((tmp_path / "fmu-native").iterdir())


@pytest.mark.parametrize("scenario", ["stationary-bottom", "up-5"])
def test_ecos_without_python_runs_the_native_ssp_like_the_fmpy_master(native_dir, tmp_path, scenario):
    """Ecos (no libpython) in an environment of PATH alone, on an SSP of the native FMUs (for up-5 the SSP's FMU
    copies carry their own start values and GUID): its CSV equals the fmpy master to the 6 decimals it writes."""
    pytest.importorskip("ecospy")
    from elevator_sway.fmu.ecos import _csv_config, ecos_executable
    from elevator_sway.fmu.ssp import write_ssp

    fmus = {n: native_dir / f"{n}.fmu" for n in NATIVE_FMUS}
    ssp = write_ssp(tmp_path / f"{scenario}.ssp", fmus, scenario)
    columns = [("elevator", c) for c in COLUMNS[1:]]
    (tmp_path / "csv.xml").write_text(_csv_config(columns))
    cmd = [str(ecos_executable()), "simulate", "--path", str(ssp), "--stepSize", "0.01", "--stopTime", "3.005",
           "--csvConfig", str(tmp_path / "csv.xml"), "-l", "debug", "--debugLogging"]
    r = subprocess.run(cmd, cwd=tmp_path, env={"PATH": "/usr/bin:/bin", "TMPDIR": str(tmp_path)},
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0 and "fmi2Error" not in r.stdout + r.stderr, (r.stdout + r.stderr)[-2000:]
    with open(tmp_path / f"{scenario}.csv") as f:
        head = [h.strip() for h in f.readline().split(",")]
        data = np.loadtxt(f, delimiter=",")
    with Cosimulation(scenario, fmu_dir=native_dir) as c:
        ref = c.advance(300)
    compared = 0
    for j, h in enumerate(head):
        name = h.removeprefix("elevator::").split("[")[0]
        if h.startswith("elevator::") and name in COLUMNS:
            assert np.abs(data[1:301, j] - ref[:, COLUMNS.index(name)]).max() <= 5.01e-7, name
            compared += 1
    assert compared == len(COLUMNS) - 1
    assert np.abs(ref[:, COLUMNS.index("rope.y_mid")]).max() > 1e-4  # the rope swung
