"""Bootstrap shipped in every elevator-sway FMU's resources: make ``import elevator_sway`` fast and safe.

An FMU unpacks to a new temporary folder on every load, and numba keys its on-disk cache on the source
folder, so importing the shipped library from there would recompile every kernel (about 13 s) on every
load. :func:`prepare` copies the shipped package once to a per-user folder named by a hash of its content
(``$XDG_CACHE_HOME/elevator-sway-fmu/<hash>/``, default ``~/.cache``; ``ELEVATOR_SWAY_FMU_CACHE`` overrides)
and imports it from there, so the kernels compile once per user and library version. When the host has
already imported ``elevator_sway`` (an fmpy master in the same process), that copy is used if it is the same
library; if it is another version, loading fails with an ImportError that says so (one process cannot hold two
versions of one package). In a host that has not loaded numpy, it also sets ``OPENBLAS_NUM_THREADS=1`` unless
the host set it (see :func:`prepare`).
"""
from __future__ import annotations

import hashlib
import os
import shutil
import sys
import tempfile
from pathlib import Path

__all__ = ["prepare"]


def _content_hash(package: Path) -> str:
    digest = hashlib.sha256()
    for f in sorted(package.rglob("*.py")):
        digest.update(f.relative_to(package).as_posix().encode())
        digest.update(f.read_bytes())
    return digest.hexdigest()[:16]


def _check_same_library(host, shipped: Path) -> None:
    """Raise ImportError unless the host's imported ``elevator_sway`` has the shipped copy's content."""
    host_dir = Path(host.__file__).resolve().parent if getattr(host, "__file__", None) else None
    if host_dir is None or host_dir == shipped:
        return
    want, have = _content_hash(shipped), _content_hash(host_dir)
    if want != have:
        raise ImportError(f"this FMU ships elevator_sway {want}, but the host process has already imported another "
                          f"version ({have}, from {host_dir}): rebuild the FMU from that library (python "
                          "build_fmu.py), or load it in a process that has not imported elevator_sway")


def _cache_base() -> Path:
    if os.environ.get("ELEVATOR_SWAY_FMU_CACHE"):
        return Path(os.environ["ELEVATOR_SWAY_FMU_CACHE"])
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "elevator-sway-fmu"


def prepare() -> None:
    """Put a stable copy of the shipped ``elevator_sway`` first on sys.path (no-op outside an FMU)."""
    shipped = Path(__file__).resolve().parent / "elevator_sway"
    if not (shipped / "__init__.py").exists():
        return
    if "numpy" not in sys.modules:
        # the FMU's interpreter is the first to load numpy (a C/C++ host): one OpenBLAS thread, unless the host
        # says otherwise. An OpenBLAS thread pool is of no use to the FMUs' small problems, and its shutdown at
        # process exit (joining its threads in a library destructor, with the interpreter never finalised)
        # corrupted the heap in about 4 % of Ecos runs ("corrupted double-linked list", SIGABRT after the
        # results were written)
        os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    if "elevator_sway" in sys.modules:
        _check_same_library(sys.modules["elevator_sway"], shipped)
        return
    try:
        base = _cache_base()
        dest = base / _content_hash(shipped)
        if not (dest / "elevator_sway" / "__init__.py").exists():
            base.mkdir(parents=True, exist_ok=True)
            tmp = Path(tempfile.mkdtemp(dir=base, prefix=".tmp-"))
            shutil.copytree(shipped, tmp / "elevator_sway", ignore=shutil.ignore_patterns("__pycache__"))
            try:
                os.replace(tmp, dest)  # atomic: of two loads racing, one wins and the other cleans up
            except OSError:
                shutil.rmtree(tmp, ignore_errors=True)
        sys.path.insert(0, str(dest))
    except OSError:  # read-only home: import the shipped copy (slow first steps, but correct)
        pass
