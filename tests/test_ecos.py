"""The SSP runs in Ecos, an independent C++ co-simulation master, and agrees with the fmpy master; a C host
exits normally."""
from __future__ import annotations

import zipfile

import numpy as np
import pytest

from elevator_sway.fmu.master import cosimulate

pytest.importorskip("ecospy")


@pytest.mark.parametrize("name", ["stationary-middle", "up-5"])
def test_ecos_runs_the_ssp_like_the_fmpy_master(built, tmp_path, name):
    from elevator_sway.fmu.ecos import run_ecos

    duration = 3.0 if name.startswith("stationary") else 8.0  # up-5 starts moving at t = 5 s
    log: list[str] = []
    out = run_ecos(built / "ssp" / f"{name}.ssp", name, duration, 0.01, tmp_path, log=log)
    # the FMUs' compiled fast path runs in the C++ host too (each logs when the shim armed it)
    armed = {fmu for fmu in ("ElevatorRopeCarRail", "BuildingSway", "ElevatorDrive")
             for line in log if f"{fmu}.fmu" in line and "compiled fast path armed" in line}
    assert armed == {"ElevatorRopeCarRail", "BuildingSway", "ElevatorDrive"}
    ref = cosimulate(name, duration=duration, fmu_dir=built / "fmu", progress=False)
    t = out["time"]
    assert t[-1] == pytest.approx(duration)
    assert np.allclose(t, ref.time, atol=1e-9)
    assert np.ptp(out["elevator::drive.l"]) > (1.0 if name == "up-5" else -1.0)  # the car does move in up-5
    # Ecos prints 6 decimals; both masters are Jacobi with the same order, so the rest is the same arithmetic
    for col, tol in (("rope.y_mid", 2e-6), ("car.y", 2e-6), ("shoe.F_UL", 2e-5), ("shoe.F_LL", 2e-5),
                     ("plate.gap_UL", 2e-6)):
        assert np.allclose(out[f"elevator::{col}"], ref[col], rtol=1e-6, atol=tol), col
    assert np.abs(ref["rope.y_mid"]).max() > 1e-4  # something happened


HOST_C = r"""
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
static FILE* out;
static void before(void) { fputs("before\n", out); fclose(out); }
static void after(void) { fputs("after\n", out); }
int main(int argc, char** argv) {
    out = fopen(argv[2], "w");
    atexit(before);                      /* registered before the FMU's library loads */
    void* h = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!h) { fprintf(stderr, "%s\n", dlerror()); return 2; }
    void (*free_instance)(void*) = (void (*)(void*))dlsym(h, "fmi2FreeInstance");
    free_instance(NULL);                 /* loads libpython and pythonfmu's library behind the shim */
    atexit(after);
    return 0;
}
"""


def test_a_c_host_exits_normally_with_all_its_exit_handlers(built, tmp_path):
    # the shim keeps pythonfmu from finalising the interpreter at exit (a no-op Py_FinalizeEx) instead of
    # leaving through _exit, which would skip the handlers the host registered before the FMU loaded
    import shutil
    import subprocess

    gcc = shutil.which("gcc")
    if gcc is None:
        pytest.skip("needs gcc")
    (tmp_path / "host.c").write_text(HOST_C)
    subprocess.run([gcc, "-o", str(tmp_path / "host"), str(tmp_path / "host.c"), "-ldl"], check=True)
    with zipfile.ZipFile(built / "fmu" / "ElevatorDrive.fmu") as z:
        z.extractall(tmp_path / "fmu")
    log = tmp_path / "exit.txt"
    r = subprocess.run([str(tmp_path / "host"), str(tmp_path / "fmu" / "binaries" / "linux64" / "ElevatorDrive.so"),
                        str(log)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert log.read_text() == "after\nbefore\n"


@pytest.mark.slow
def test_ecos_exits_cleanly_run_after_run(built, tmp_path):
    # before the FMU boot kept OpenBLAS to one thread, about 4 % of these runs ended in SIGABRT after the results
    # were written (the thread pool's shutdown in a library destructor, "corrupted double-linked list"): 100 runs
    # without one would then have had a chance of 1.7 %
    from elevator_sway.fmu.ecos import run_ecos

    for k in range(100):
        run_ecos(built / "ssp" / "stationary-middle.ssp", "stationary-middle", 1.0, 0.01, workdir=tmp_path / str(k))
