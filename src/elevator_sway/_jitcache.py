"""Keep numba's on-disk cache consistent with the package sources.

numba keys a cached kernel on the modification time of the file that defines
it, not of the files it inlines: after an edit of ``rope.py`` the cached
``solver.advance`` (which inlines the rope) would be reused stale. Before any
kernel module is imported, this compares a hash of all the package's sources
with the one recorded beside the cache and removes the package's cached
kernels when they differ.
"""
from __future__ import annotations

import hashlib
from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent
_STAMP = _PACKAGE / "__pycache__" / "numba-sources.sha256"


def sources_hash() -> str:
    """SHA-256 of the package's kernel sources: every ``*.py`` file that defines a numba function."""
    digest = hashlib.sha256()
    for path in sorted(_PACKAGE.glob("*.py")):
        text = path.read_bytes()
        if b"@njit" in text:
            digest.update(path.name.encode())
            digest.update(text)
    return digest.hexdigest()


def ensure_fresh_cache() -> None:
    """Drop cached numba kernels of this package if any source changed since they were written."""
    try:
        current = sources_hash()
        if _STAMP.exists() and _STAMP.read_text().strip() == current:
            return
        cache_dir = _STAMP.parent
        if cache_dir.exists():
            for stale in list(cache_dir.glob("*.nbi")) + list(cache_dir.glob("*.nbc")):
                stale.unlink(missing_ok=True)
        cache_dir.mkdir(exist_ok=True)
        _STAMP.write_text(current + "\n")
    except OSError:  # read-only install: numba then keeps its cache elsewhere or not at all
        pass
