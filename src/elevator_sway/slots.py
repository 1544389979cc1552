"""Named slots of the flat arrays that compiled kernels share, as the Reference FMUs' ``config.h`` names each value
reference: every index is derived from one tuple of names, so adding a field cannot shift the others silently.
The indices are plain module-level integers, which numba compiles as constants."""
from __future__ import annotations

__all__ = ["offsets", "indices"]


def offsets(fields) -> tuple[int, ...]:
    """For fields ((name, size), ...) laid out one after the other in a flat array: the offset of each field,
    then the array's size."""
    out, at = [], 0
    for _, size in fields:
        out.append(at)
        at += size
    return (*out, at)


def indices(names, *wanted: str) -> tuple[int, ...]:
    """The positions of ``wanted`` in the tuple ``names`` (ValueError naming a missing one)."""
    return tuple(names.index(w) for w in wanted)
