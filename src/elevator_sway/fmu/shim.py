"""Build the C shim (``shim.c`` beside this file) that goes in front of a pythonfmu FMU's Linux binary.

pythonfmu's ``binaries/linux64/<id>.so`` leaves the Python C API undefined and expects the host process to
provide it, so a C/C++ co-simulation master cannot load it; and a pythonfmu slave has no way to return
fmi2Error without destroying its instance. The shim (see the comment at the top of ``shim.c``) loads
libpython with RTLD_GLOBAL when the host has none (after a no-op ``Py_FinalizeEx``, so that the
interpreter is not finalised at exit), returns fmi2Error while the slave's ``fmu.failed`` flag is set, and runs
the compiled fast path (:mod:`elevator_sway.fmu.fastpath`). :func:`wrap_binary` returns the archive entries
that replace the binary: the shim as ``<id>.so``, pythonfmu's library as ``<id>.pythonfmu.so`` and the stub as
``<id>.nofinalize.so``. Needs gcc and fmpy's FMI headers.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sysconfig
import tempfile
from pathlib import Path

__all__ = ["libpython_path", "compile_shim", "wrap_binary"]

SHIM_SOURCE = Path(__file__).with_name("shim.c")


def libpython_path() -> str:
    """Absolute path of this interpreter's shared libpython (the shim's default) [raises if static]."""
    libdir, soname = sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("INSTSONAME")
    path = Path(libdir or "") / (soname or "")
    if not soname or not path.exists() or soname.endswith(".a"):
        raise RuntimeError(f"this Python has no shared libpython ({path}); the FMUs need a Python built with "
                           "--enable-shared to run in a C/C++ host")
    return str(path)


def _fmi_headers() -> Path:
    import fmpy

    headers = Path(fmpy.__file__).parent / "c-code"
    if not (headers / "fmi2Functions.h").exists():
        raise RuntimeError(f"fmpy's FMI 2.0 headers are missing in {headers}")
    return headers


NOFINALIZE_SOURCE = """/* elevator-sway: loaded before libpython in C/C++ hosts, so that pythonfmu's exit-time finalisation of the
 * interpreter (which can crash in compiled extensions) does nothing; the interpreter lives to the process end. */
int Py_FinalizeEx(void) { return 0; }
void Py_Finalize(void) {}
"""


def _compiler() -> str:
    cc = os.environ.get("CC") or shutil.which("gcc") or shutil.which("cc")
    if not cc:
        raise RuntimeError("building the FMU shim needs a C compiler (apt-get install gcc)")
    return cc


def _run(cmd: list[str]) -> None:
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"compiling the FMU shim failed:\n{' '.join(cmd)}\n{r.stderr}")


def compile_shim(real_name: str, failed_vr: int, out: str | os.PathLike, libpython: str | None = None,
                 nofinalize_name: str = "nofinalize.so") -> Path:
    """Compile the shim for one FMU into ``out`` (a shared library) and return its path."""
    out = Path(out)
    _run([_compiler(), "-shared", "-fPIC", "-O2", "-fvisibility=hidden", f"-I{_fmi_headers()}",
          f'-DLIBPYTHON="{libpython or libpython_path()}"', f'-DREAL_NAME="{real_name}"', f"-DFAILED_VR={failed_vr}",
          f'-DNOFINALIZE_NAME="{nofinalize_name}"', "-o", str(out), str(SHIM_SOURCE), "-ldl"])
    return out


def compile_nofinalize(out: str | os.PathLike) -> Path:
    """Compile the no-op Py_FinalizeEx library the shim loads before libpython in a C/C++ host."""
    out = Path(out)
    src = out.with_suffix(".c")
    src.write_text(NOFINALIZE_SOURCE)
    _run([_compiler(), "-shared", "-fPIC", "-O2", "-o", str(out), str(src)])
    return out


def wrap_binary(model_identifier: str, original: bytes, failed_vr: int) -> dict[str, bytes]:
    """Archive entries that put the shim in front of pythonfmu's Linux binary ``original``."""
    real_name = f"{model_identifier}.pythonfmu.so"
    nofinalize_name = f"{model_identifier}.nofinalize.so"
    with tempfile.TemporaryDirectory() as tmp:
        shim = compile_shim(real_name, failed_vr, Path(tmp) / f"{model_identifier}.so", nofinalize_name=nofinalize_name)
        stub = compile_nofinalize(Path(tmp) / nofinalize_name)
        data, stub_data = shim.read_bytes(), stub.read_bytes()
    return {f"binaries/linux64/{model_identifier}.so": data, f"binaries/linux64/{real_name}": original,
            f"binaries/linux64/{nofinalize_name}": stub_data}
