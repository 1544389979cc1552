"""Bootstrap shipped in every elevator-sway FMU's resources: make ``import elevator_sway`` fast and safe.

An FMU unpacks to a new temporary folder on every load, and numba keys its on-disk cache on the source
folder, so importing the shipped library from there would recompile every kernel (about 13 s) on every
load. :func:`prepare` copies the shipped package once to a per-user folder named by a hash of its content
(``$XDG_CACHE_HOME/elevator-sway-fmu/<hash>/``, default ``~/.cache``; ``ELEVATOR_SWAY_FMU_CACHE`` overrides)
and imports it from there, so the kernels compile once per user and library version. When the host has
already imported ``elevator_sway`` (an fmpy master in the same process), that copy is used.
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


def _cache_base() -> Path:
    if os.environ.get("ELEVATOR_SWAY_FMU_CACHE"):
        return Path(os.environ["ELEVATOR_SWAY_FMU_CACHE"])
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "elevator-sway-fmu"


def prepare() -> None:
    """Put a stable copy of the shipped ``elevator_sway`` first on sys.path (no-op outside an FMU)."""
    shipped = Path(__file__).resolve().parent / "elevator_sway"
    if "elevator_sway" in sys.modules or not (shipped / "__init__.py").exists():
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
