"""Four co-simulation masters on the same files (issue 12): the fmpy master, Ecos, libcosim and the FMUs through
their C API (tests/minimal_host.py). Each runs the default experiment and up-5, selected the way that master
selects one, and gives the fmpy master's numbers to the precision it writes. An SSP means one thing in every
reading; a host that sets nothing runs the default experiment; unknown set names and FMUs of another library
version are refused by every runner of ours."""
from __future__ import annotations

import io
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest

from elevator_sway.experiments import EXPERIMENTS, experiment_names
from elevator_sway.fmu.master import CosimError, FMUInstance, cosimulate
from elevator_sway.fmu.ssp import NS, SSP_RULE, SSPError, experiment_parameters, read_parameter_set
from elevator_sway.parameters import Parameters
from elevator_sway.solver import COLUMNS

pytest.importorskip("fmpy")
DURATION = {"stationary-bottom": 3.0, "up-5": 8.0,  # up-5 starts moving at t = 5 s
            "quake-down-5-operated": 18.0}  # four FMUs, the ground record in BuildingSway's resources; trips at 15.7 s
SSD = NS["ssd"]


def _ssp(built: Path, name: str | None) -> Path:
    return built / "ssp" / ("ElevatorInBuilding.ssp" if name is None else f"{name}.ssp")


def _starts(fmu: bytes) -> dict[str, float | int | bool]:
    root = ET.fromstring(zipfile.ZipFile(io.BytesIO(fmu)).read("modelDescription.xml"))
    out = {}
    for sv in root.iter("ScalarVariable"):
        typ = sv[0]
        if typ.get("start") is not None:
            text = typ.get("start")
            out[sv.get("name")] = (text == "true" if typ.tag == "Boolean" else int(text) if typ.tag == "Integer"
                                   else text if typ.tag == "String" else float(text))
    return out


@pytest.mark.parametrize("name", [None, "stationary-bottom", "stationary-middle", "up-5", "down-5",
                                  "quake-down-5-operated"])
def test_an_ssp_holds_one_experiment_in_every_reading(built, name):
    exp = name or "stationary-bottom"
    want = experiment_parameters(exp)
    with zipfile.ZipFile(_ssp(built, name)) as z:
        root = ET.fromstring(z.read("SystemStructure.ssd"))
        assert SSP_RULE in root.find(f"{{{SSD}}}System").get("description")
        for comp in root.iter(f"{{{SSD}}}Component"):
            bindings = list(comp.iter(f"{{{SSD}}}ParameterBinding"))
            assert len(bindings) == 1  # all in order = the first = the one by name
            set_name, values = read_parameter_set(z.read(bindings[0].get("source")))
            assert set_name == exp and values == pytest.approx(want[comp.get("name")])
            fmu = z.read(comp.get("source"))
            starts = _starts(fmu)  # none applied: the FMU's own start values are the set's
            assert {k: starts[k] for k in values} == pytest.approx(values)
            # an experiment's own copy of an FMU only where its values differ from the FMU's start values
            base = _starts((built / "fmu" / Path(comp.get("source")).name).read_bytes())
            shipped = zipfile.ZipFile(io.BytesIO(fmu)).namelist()
            assert ("resources/start_values.json" in shipped) == any(base[k] != v for k, v in values.items())
            assert exp != "stationary-bottom" or "resources/start_values.json" not in shipped
    three = [n for n in experiment_names() if EXPERIMENTS[n].has_fmu_equivalent]  # (not the quake ones)
    assert len(three) == 25 and len(experiment_names()) == 27  # every named experiment has its SSP
    assert sorted(p.stem for p in (built / "ssp").glob("*.ssp")) == sorted(
        experiment_names() + ["ElevatorInBuilding", "ElevatorInBuildingOperated"])


def test_the_bare_fmus_are_the_default_experiment(fmu_dir):
    res = cosimulate("stationary-bottom", duration=2.0, fmu_dir=fmu_dir, progress=False)
    with FMUInstance(fmu_dir / "ElevatorDrive.fmu", "d") as d, FMUInstance(fmu_dir / "BuildingSway.fmu", "b") as b, \
            FMUInstance(fmu_dir / "ElevatorRopeCarRail.fmu", "e") as e:
        for inst in (d, b):
            inst.initialise(0.0)
        e.initialise(0.0)  # nothing set: its inputs' start values
        assert e.reader(("drive.l",))()[0] == Parameters().rope_length_at_landing(1)
        read_d, read_b = d.reader(("l", "v", "a")), b.reader(("y_roof", "v_roof"))
        for k in range(200):
            t = 0.01 * k
            for inst in (d, b):
                inst.do_step(t, 0.01)
        assert np.allclose(read_d(), [res["drive.l"][-1], 0.0, 0.0], rtol=0, atol=0)
        assert np.allclose(read_b()[0], res["building.y_roof"][-1], rtol=0, atol=1e-15)


def test_an_unset_drive_l_follows_the_parameters_that_place_the_landings(fmu_dir):
    # the fuzz case of issue 12: h_T = 2.0 on a bare ElevatorRopeCarRail failed naming drive.l
    with FMUInstance(fmu_dir / "ElevatorRopeCarRail.fmu", "e") as e:
        e.initialise(0.0, {"h_T": 2.0})
        assert e.reader(("drive.l",))() == pytest.approx(Parameters(h_T=2.0).rope_length_at_landing(1), abs=0)
        e.do_step(0.0, 0.01)
    with FMUInstance(fmu_dir / "ElevatorRopeCarRail.fmu", "e") as e:  # set by the host, it stays and is judged
        with pytest.raises(CosimError, match=r"drive.l = 167.4.* outside the hoistway.*h_T = 2 place the landings.*"
                                             r"set drive.l \(or the drive's l_start\).*167.2 m"):
            e.initialise(0.0, {"h_T": 2.0, "drive.l": 167.4})


def _fmpy(built, name, tmp_path, duration):
    from elevator_sway.fmu.master import cosimulate_to_csv

    path = tmp_path / "fmpy.csv"
    kwargs = {} if name is None else {"scenario": name}  # the default: cosimulate's
    cosimulate_to_csv(path, duration=duration, fmu_dir=built / "fmu", progress=False,
                      **kwargs)
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    header = path.read_text().split("\n", 1)[0].split(",")
    return {h: data[:, i] for i, h in enumerate(header)}, 1e-8  # %.9g


def _ecos(built, name, tmp_path, duration):
    pytest.importorskip("ecospy")
    from elevator_sway.fmu.ecos import run_ecos

    out = run_ecos(_ssp(built, name), name, duration, 0.01, tmp_path)
    return {k.split("::")[-1]: v for k, v in out.items()}, 6e-6  # 6 decimals


def _libcosim(built, name, tmp_path, duration):
    pytest.importorskip("libcosimpy")
    from elevator_sway.fmu.libcosim import run_libcosim

    out = run_libcosim(_ssp(built, name), None, duration, workdir=tmp_path)
    source = {"building::y_roof": "building.y_roof", "building::v_roof": "building.v_roof", "drive::l": "drive.l",
              "drive::v": "drive.v", "drive::a": "drive.a"}
    return {source.get(k, k.split("::")[-1]): v for k, v in out.items()}, 1e-9  # all digits; its times in ns


def _capi(built, name, tmp_path, duration):
    path = tmp_path / "capi.csv"
    r = subprocess.run([sys.executable, str(Path(__file__).with_name("minimal_host.py")), "--ssp",
                        str(_ssp(built, name)), str(duration), str(path)],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    assert f"applied: {name or 'stationary-bottom'} ;" in r.stdout
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    header = path.read_text().split("\n", 1)[0].split(",")
    return {h: data[:, i] for i, h in enumerate(header)}, 0.0  # all digits, the same arithmetic


@pytest.mark.parametrize("name", [None, "up-5", "quake-down-5-operated"], ids=["default", "up-5", "quake-operated"])
@pytest.mark.parametrize("master", [_fmpy, _ecos, _libcosim, _capi], ids=["fmpy", "ecos", "libcosim", "capi"])
def test_every_master_gives_the_fmpy_masters_numbers(built, tmp_path, master, name):
    ref = cosimulate(name or "stationary-bottom", duration=DURATION[name or "stationary-bottom"],
                     fmu_dir=built / "fmu", progress=False)
    out, tol = master(built, name, tmp_path, DURATION[name or "stationary-bottom"])
    assert out["time"].shape == ref.time.shape and np.allclose(out["time"], ref.time, rtol=0, atol=1e-9)
    for col in COLUMNS[1:]:
        scale = max(1.0, np.abs(ref[col]).max())
        assert np.allclose(out[col], ref[col], rtol=0, atol=tol * scale), (col, np.abs(out[col] - ref[col]).max())
    moved = np.ptp(ref["drive.l"])
    assert (moved > 1.0) if name in ("up-5", "quake-down-5-operated") else (moved == 0.0)
    assert np.abs(ref["rope.y_mid"]).max() > 1e-4  # something happened


def test_ecos_without_a_set_runs_the_ssps_experiment(built, tmp_path):
    # the reading "none": Ecos without --parameterSet applies no binding, and up-5.ssp's FMUs start as up-5
    pytest.importorskip("ecospy")
    from elevator_sway.fmu.ecos import run_ecos

    out = run_ecos(_ssp(built, "up-5"), None, 8.0, 0.01, tmp_path, apply_set=False)
    ref = cosimulate("up-5", duration=8.0, fmu_dir=built / "fmu", progress=False)
    assert np.allclose(out["elevator::drive.l"], ref["drive.l"], rtol=0, atol=1e-6 * 200)
    assert np.allclose(out["elevator::rope.y_mid"], ref["rope.y_mid"], rtol=0, atol=6e-6)


def test_an_unknown_set_name_is_refused_with_the_known_names(built, tmp_path):
    main = _ssp(built, None)
    with pytest.raises(KeyError, match="unknown experiment 'up-6'; known: stationary-bottom, "):
        cosimulate("up-6", fmu_dir=built / "fmu")
    from elevator_sway.fmu.ecos import run_ecos
    from elevator_sway.fmu.libcosim import run_libcosim

    with pytest.raises(SSPError, match=r"has no parameter set 'up-6' \(known: stationary-bottom\); the named "):
        run_ecos(main, "up-6", 1.0, 0.01, tmp_path)
    with pytest.raises(SSPError, match=r"no parameter set 'up-5' \(known: stationary-bottom\); the SSP of "
                                       r"experiment 'up-5' is .*up-5.ssp"):
        run_ecos(main, "up-5", 1.0, 0.01, tmp_path)

    with pytest.raises(SSPError, match=r"no parameter set 'up-5' \(known: stationary-bottom\)"):
        run_libcosim(main, "up-5", 1.0, workdir=tmp_path)


def _altered(built: Path, tmp_path: Path, change) -> Path:
    """A copy of the main SSP with entries changed by ``change(name, data) -> data``."""
    src, dst = _ssp(built, None), tmp_path / "ElevatorInBuilding.ssp"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for n in zin.namelist():
            zout.writestr(n, change(n, zin.read(n)))
    return dst


def _other_library(name: str, data: bytes) -> bytes:
    if name != "resources/ElevatorDrive.fmu":
        return data
    buf = io.BytesIO()
    with zipfile.ZipFile(io.BytesIO(data)) as zin, zipfile.ZipFile(buf, "w") as zout:
        for n in zin.namelist():
            extra = b"\n# another version\n" if n == "resources/elevator_sway/__init__.py" else b""
            zout.writestr(n, zin.read(n) + extra)
    return buf.getvalue()


def test_an_ssp_built_from_another_library_version_is_refused_at_load(built, tmp_path):
    ssp = _altered(built, tmp_path, _other_library)
    from elevator_sway.fmu.ecos import run_ecos
    from elevator_sway.fmu.libcosim import run_libcosim

    for run in (lambda: run_ecos(ssp, None, 1.0, 0.01, tmp_path), lambda: run_libcosim(ssp, None, 1.0, workdir=tmp_path)):
        with pytest.raises(SSPError, match=r"resources/ElevatorDrive.fmu was built from another elevator_sway "
                                           r"version .*: rebuild the FMUs and SSPs with 'python build_fmu.py'"):
            run()


def test_libcosim_surfaces_an_fmu_error(built, tmp_path):
    pytest.importorskip("libcosimpy")
    from elevator_sway.fmu.libcosim import LibcosimError, run_libcosim

    def bad_k_sr(name: str, data: bytes) -> bytes:
        if name == "ssv/elevator/stationary-bottom.ssv":
            return data.replace(b"</ssv:Parameters>", b'<ssv:Parameter name="k_sr"><ssv:Real value="-1.0"/>'
                                b"</ssv:Parameter></ssv:Parameters>")
        return data

    ssp = _altered(built, tmp_path, bad_k_sr)
    log: list[str] = []
    with pytest.raises(LibcosimError, match=r"k_sr = -1.0 N/m is outside its range"):
        run_libcosim(ssp, None, 1.0, workdir=tmp_path, log=log, log_level="INFO")



@pytest.mark.slow
@pytest.mark.parametrize("name", ["stationary-bottom", "up-5"])
def test_the_four_masters_agree_over_the_whole_experiment(built, tmp_path, name):
    # the whole 120 s / 46 s: the peak rope midpoint of every master equals the fmpy master's to Ecos's 6 decimals
    # (measured: 0.777947 m and 0.494279 m in all four, benchmarks/bench_masters.py)
    from elevator_sway.experiments import experiment

    ref = cosimulate(name, fmu_dir=built / "fmu", progress=False)
    peak = np.abs(ref["rope.y_mid"]).max()
    for master in (_ecos, _libcosim, _capi):
        out, _ = master(built, None if name == "stationary-bottom" else name, tmp_path, experiment(name).duration)
        assert out["time"][-1] == pytest.approx(experiment(name).duration)
        assert np.abs(out["rope.y_mid"]).max() == pytest.approx(peak, abs=1e-6), master.__name__


def test_every_master_applies_the_ground_file_string_and_refuses_a_missing_record(built, tmp_path):
    """quake-down-5.ssp with its set's ground.file changed to a file that is not there: Ecos and libcosim apply
    the ssv:String (the FMU's start value is the shipped ground.csv, which would run) and surface BuildingSway's
    fmi2Error naming the file."""
    from elevator_sway.fmu.ecos import EcosError, run_ecos
    from elevator_sway.fmu.libcosim import LibcosimError, run_libcosim

    src, dst = _ssp(built, "quake-down-5"), tmp_path / "quake-down-5.ssp"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for n in zin.namelist():
            data = zin.read(n)
            if n == "ssv/building/quake-down-5.ssv":
                assert b'<ssv:String value="ground.csv" />' in data
                data = data.replace(b'value="ground.csv"', b'value="missing.csv"')
            zout.writestr(n, data)
    pytest.importorskip("ecospy")
    with pytest.raises(EcosError, match=r"fmi2Error initialisation: FileNotFoundError: ground.file = 'missing.csv'"):
        run_ecos(dst, None, 1.0, 0.01, tmp_path)
    pytest.importorskip("libcosimpy")
    with pytest.raises(LibcosimError, match=r"ground.file = 'missing.csv': no file"):
        run_libcosim(dst, None, 1.0, workdir=tmp_path)
