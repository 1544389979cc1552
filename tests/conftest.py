"""Shared fixtures (the FMUs, pythonfmu and native, built once per test session by build_fmu.py) and the hypothesis profiles.

The default run is deterministic: hypothesis draws the same examples every time (``derandomize``: a seed from
each test's source) and keeps no example database, so neither chance nor a database left by an earlier run
decides whether a clone is green. Random exploration is a separate run of the ``fuzz`` tests:
``HYPOTHESIS_PROFILE=explore python -m pytest -m fuzz`` (fresh random examples each run, failures replayed
from ``.hypothesis/``).
"""
from __future__ import annotations

import importlib.util
import os
import sys
from pathlib import Path

import pytest
from hypothesis import settings

ROOT = Path(__file__).resolve().parent.parent

settings.register_profile("deterministic", derandomize=True, database=None, deadline=None, print_blob=True)
settings.register_profile("explore", derandomize=False, deadline=None, print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "deterministic"))


@pytest.fixture(scope="session")
def built(tmp_path_factory) -> Path:
    """Folder with fmu/<Name>.fmu for the four FMUs and ssp/ElevatorInBuilding.ssp, freshly built."""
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
    """Folder of the four freshly built .fmu files."""
    return built / "fmu"


@pytest.fixture(scope="session")
def native_dir(tmp_path_factory) -> Path:
    """Folder of the three native FMUs (``build_fmu.py --native``: the kernels compiled afresh for the pinned
    CPU), built once for the session and shared by tests/test_native_fmu.py and tests/test_native_drive.py."""
    from elevator_sway.fmu.native import build_native

    out = tmp_path_factory.mktemp("native") / "fmu-native"
    build_native(out, log=lambda *_: None)
    return out


def pytest_sessionfinish(session, exitstatus):
    session.config._elevator_sway_exitstatus = int(exitstatus)


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config):
    """Leave the test process without running native libraries' exit-time destructors.

    The suite loads FMU binaries, OpenSees and several BLAS builds into one process; in about one full run in
    six, after every test had passed and pytest had printed its summary, one of their exit handlers corrupted
    the heap (glibc: "corrupted double-linked list") and the process died with SIGABRT, failing CI at random.
    By now pytest has reported and written its cache, so the status is final: exit with it at once (not in an
    xdist worker, whose controller still talks to it). ``ELEVATOR_SWAY_TEST_HARD_EXIT=0`` keeps the normal exit.
    """
    status = getattr(config, "_elevator_sway_exitstatus", None)
    if status is None or hasattr(config, "workerinput") or os.environ.get("ELEVATOR_SWAY_TEST_HARD_EXIT") == "0":
        return
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(status)
