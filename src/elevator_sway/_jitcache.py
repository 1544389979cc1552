"""Keep numba's on-disk cache consistent with the package sources.

numba keys a cached kernel on the modification time of the file that defines
it, not of the files it inlines: after an edit of ``rope.py`` the cached
``solver.advance`` (which inlines the rope) would be reused stale. Before any
kernel module is imported, this compares a hash of all the package's kernel
sources (the FMU kernels in ``fmu/`` included, which inline the solver) with
the one recorded beside the cache and removes the package's cached kernels
when they differ.
"""
from __future__ import annotations

import hashlib
from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent
_STAMP = _PACKAGE / "__pycache__" / "numba-sources.sha256"


def _kernel_sources() -> list[Path]:
    """Every ``*.py`` file of the package (subpackages included) that defines a numba function."""
    out = []
    for path in sorted(_PACKAGE.rglob("*.py")):
        text = path.read_bytes()
        if b"@njit" in text or b"@cfunc" in text:
            out.append(path)
    return out


def sources_hash() -> str:
    """SHA-256 of the package's kernel sources (:func:`_kernel_sources`)."""
    digest = hashlib.sha256()
    for path in _kernel_sources():
        digest.update(path.relative_to(_PACKAGE).as_posix().encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


def ensure_fresh_cache() -> None:
    """Drop cached numba kernels of this package if any source changed since they were written."""
    try:
        current = sources_hash()
        if _STAMP.exists() and _STAMP.read_text().strip() == current:
            return
        for cache_dir in {p.parent / "__pycache__" for p in _kernel_sources()}:
            if cache_dir.exists():
                for stale in list(cache_dir.glob("*.nbi")) + list(cache_dir.glob("*.nbc")):
                    stale.unlink(missing_ok=True)
        _STAMP.parent.mkdir(exist_ok=True)
        _STAMP.write_text(current + "\n")
    except OSError:  # read-only install: numba then keeps its cache elsewhere or not at all
        pass


def will_compile(*functions) -> bool:
    """True if one of these numba functions has no build in numba's on-disk cache, so that its first call in
    this process compiles it (seconds, not milliseconds). False when it cannot tell (another numba version)."""
    import os

    for function in functions:
        try:
            index = function._cache._cache_file._index_path  # numba's cache index of the function
        except AttributeError:
            return False
        if not os.path.exists(index):
            return True
    return False
