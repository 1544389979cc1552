"""Shared fixtures: the FMUs, built once per test session from fmu_src/ by build_fmu.py."""
from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="session")
def built(tmp_path_factory) -> Path:
    """Folder with fmu/<Name>.fmu for the three FMUs and ssp/ElevatorInBuilding.ssp, freshly built."""
    pytest.importorskip("pythonfmu")
    pytest.importorskip("fmpy")
    out = tmp_path_factory.mktemp("build")
    spec = importlib.util.spec_from_file_location("build_fmu", ROOT / "build_fmu.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("build_fmu", module)
    spec.loader.exec_module(module)
    assert module.main(["--out", str(out)]) == 0
    return out


@pytest.fixture(scope="session")
def fmu_dir(built) -> Path:
    """Folder of the three freshly built .fmu files."""
    return built / "fmu"
