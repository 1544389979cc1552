"""The compiled fast path of the FMUs: communication steps and variable access without the Python interpreter.

A pythonfmu FMU calls into Python for every FMI call, and that call layer costs more per communication step
than the elevator model's own work (issue 3's benchmark). The components therefore keep every value the hot
calls touch in numpy arrays and advance with a compiled step function (numba ``cfunc``) that works on those
arrays alone. The C shim in front of pythonfmu's binary (``shim.c``) calls that function directly for
fmi2DoStep and reads and writes the published variables for fmi2GetReal / fmi2SetReal; everything else, and
every case the compiled step declines (a value out of range, a stability bound not yet computed, a
divergence to report), goes through Python as before. Both paths run the same compiled step, so a
co-simulation gives bit-identical results with the fast path on or off (``ELEVATOR_SWAY_FMU_FASTPATH=0``).

Pieces:

- :class:`ArrayTable` packs arrays into one int64 array of (address, n0, n1) entries that a compiled function
  unpacks with :func:`f64_1d`, :func:`f64_2d`, :func:`i64_1d` (the arrays stay owned by Python);
  :func:`pack_model` / :func:`unpack_model` do that for the kernel's :class:`~elevator_sway.system.Model`.
- :class:`ShimLink` is the Python side of the handshake with the shim: an instance claims its shim instance
  while pythonfmu constructs it, and publishes (step function, table, variables) whenever its arrays are ready.

Step functions return :data:`DONE` (or :data:`PLANNED`) when they advanced, anything else when Python must take
the step.
"""
from __future__ import annotations

import ctypes
import os
from pathlib import Path

import numpy as np
from numba import carray, njit, types
from numba.extending import intrinsic

from ..system import Model

__all__ = ["ArrayTable", "ShimLink", "f64_1d", "f64_2d", "i64_1d", "pack_model", "unpack_model", "STEP_SIGNATURE",
           "DONE", "DECLINED", "NEED_SETUP", "DIVERGED", "PLANNED", "IN_PROGRESS", "MODEL_ENTRIES", "fastpath_enabled"]

DONE, DECLINED, NEED_SETUP, DIVERGED, PLANNED = 1, 2, 3, 4, 5
"""Step results: advanced; declined before touching the state (Python takes the step and names what is wrong);
a cached quantity is missing (Python computes it and retries); diverged (the state is lost; Python reports);
advanced after acting on an input (the drive planned a run: a step as good as DONE, which Python may record)."""
IN_PROGRESS = 9.0
"""Status a step function writes before it changes the state and clears after: still set on the next call means
the compiled step stopped half way (an exception inside a cfunc is only printed), which Python reports."""

STEP_SIGNATURE = types.int32(types.CPointer(types.int64), types.float64, types.float64)
"""C signature of a step function: int step(int64_t *table, double t, double h)."""

# flags of a published variable (as in shim.c)
SETTABLE, HAS_LO, LO_OPEN, HAS_HI, HI_OPEN = 1, 2, 4, 8, 16


def fastpath_enabled() -> bool:
    """False when ``ELEVATOR_SWAY_FMU_FASTPATH=0``: every FMI call then goes through Python."""
    return os.environ.get("ELEVATOR_SWAY_FMU_FASTPATH", "1").strip() not in ("0", "false", "no", "off")


def _pointer_cast(element):
    """A compiled-code intrinsic turning an int64 address into a pointer to ``element``."""

    @intrinsic
    def cast(typingctx, address):
        sig = types.CPointer(element)(types.int64)

        def codegen(context, builder, signature, args):
            return builder.inttoptr(args[0], context.get_value_type(signature.return_type))

        return sig, codegen

    return cast


_f64_pointer = _pointer_cast(types.float64)
_i64_pointer = _pointer_cast(types.int64)


@njit(cache=True, inline="always")
def f64_1d(tab, i):
    """Entry i of an :class:`ArrayTable` as a float64 vector (a view, no copy)."""
    return carray(_f64_pointer(tab[3 * i]), (tab[3 * i + 1],))


@njit(cache=True, inline="always")
def f64_2d(tab, i):
    """Entry i of an :class:`ArrayTable` as a C-ordered float64 matrix (a view, no copy)."""
    return carray(_f64_pointer(tab[3 * i]), (tab[3 * i + 1], tab[3 * i + 2]))


@njit(cache=True, inline="always")
def i64_1d(tab, i):
    """Entry i of an :class:`ArrayTable` as an int64 vector (a view, no copy)."""
    return carray(_i64_pointer(tab[3 * i]), (tab[3 * i + 1],))


class ArrayTable:
    """Arrays for a compiled function, as one int64 array of (address, n0, n1) per entry.

    The table keeps every array referenced: the addresses stay valid as long as the table lives and the
    arrays are only changed in place.
    """

    def __init__(self) -> None:
        self._arrays: list[np.ndarray] = []

    def add(self, array: np.ndarray) -> int:
        """Add a C-contiguous float64 or int64 array of one or two dimensions; returns its entry index."""
        if not (isinstance(array, np.ndarray) and array.dtype in (np.float64, np.int64) and array.ndim in (1, 2)
                and array.flags.c_contiguous and array.flags.writeable):
            raise TypeError("an ArrayTable entry must be a writeable C-contiguous float64/int64 array of 1 or 2 dims")
        self._arrays.append(array)
        return len(self._arrays) - 1

    def packed(self) -> np.ndarray:
        """The table as int64 (3 per entry: address, n0, n1 (1 for vectors))."""
        out = np.zeros(3 * len(self._arrays), dtype=np.int64)
        for i, a in enumerate(self._arrays):
            out[3 * i] = a.ctypes.data
            out[3 * i + 1] = a.shape[0]
            out[3 * i + 2] = a.shape[1] if a.ndim == 2 else 1
        return out


_MODEL_SCALARS = ("n_seg", "n_modes", "rho", "m_car", "J_car", "g", "c_rope", "h_T", "h_B", "H", "sheave_psi", "f0",
                  "k_e", "k_cr", "delta0", "d0", "c_sr", "hitch_moment", "lookup_step")
_MODEL_ARRAYS = ("node_z", "elem_lookup", "phi", "omega2", "damping", "bracket_forcing", "residual",
                 "residual_bracket", "feedback_gain", "feedback_ref")
MODEL_ENTRIES = 1 + len(_MODEL_ARRAYS)
"""Entries :func:`pack_model` adds (the scalars, then each array)."""
assert set(_MODEL_SCALARS) | set(_MODEL_ARRAYS) == set(Model._fields)


def pack_model(table: ArrayTable, model: Model) -> int:
    """Add ``model`` to ``table`` (:data:`MODEL_ENTRIES` entries); returns the first entry's index."""
    first = table.add(np.array([float(getattr(model, f)) for f in _MODEL_SCALARS]))
    for f in _MODEL_ARRAYS:
        a = getattr(model, f)
        table.add(a if a.flags.writeable and a.flags.c_contiguous else np.ascontiguousarray(a).copy())
    return first


@njit(cache=True, inline="always")
def unpack_model(tab, i):
    """The :class:`~elevator_sway.system.Model` packed at entry i by :func:`pack_model` (arrays are views)."""
    s = f64_1d(tab, i)
    return Model(int(s[0]), int(s[1]), s[2], s[3], s[4], s[5], s[6], s[7], s[8], s[9], s[10], s[11], s[12], s[13],
                 s[14], s[15], s[16], s[17] != 0.0, f64_1d(tab, i + 1), i64_1d(tab, i + 2), s[18], f64_2d(tab, i + 3),
                 f64_1d(tab, i + 4), f64_1d(tab, i + 5), f64_1d(tab, i + 6), f64_2d(tab, i + 7), f64_1d(tab, i + 8),
                 f64_2d(tab, i + 9), f64_1d(tab, i + 10))


class ShimLink:
    """The Python side of the fast path: the shim instance this FMU instance runs behind.

    Created while pythonfmu constructs the slave (inside fmi2Instantiate or fmi2Reset), when the shim has its
    instance ready to be claimed. :attr:`active` is False when there is no shim (another platform's stock
    pythonfmu binary, a test that constructs the slave directly) or the fast path is switched off; then
    :meth:`publish` does nothing and every call goes through Python.
    """

    def __init__(self, resources: str | None, model_identifier: str) -> None:
        self.handle = None
        self._lib = None
        if not fastpath_enabled() or not resources:
            return
        path = Path(resources).parent / "binaries" / "linux64" / f"{model_identifier}.so"
        if not path.exists():
            return
        try:
            lib = ctypes.CDLL(str(path))  # the library the host loaded: dlopen returns the same one
            claim = lib.elevator_sway_shim_claim
        except (OSError, AttributeError):
            return
        claim.restype = ctypes.c_void_p
        claim.argtypes = []
        handle = claim()
        if not handle:
            return
        lib.elevator_sway_shim_withdraw.restype = None
        lib.elevator_sway_shim_withdraw.argtypes = [ctypes.c_void_p]
        lib.elevator_sway_shim_publish.restype = ctypes.c_int
        lib.elevator_sway_shim_publish.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p,
                                                   ctypes.c_void_p, ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p,
                                                   ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
        try:
            lib.elevator_sway_shim_publish_integers.restype = ctypes.c_int
            lib.elevator_sway_shim_publish_integers.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_void_p,
                                                                ctypes.c_void_p]
            self._integers = True
        except AttributeError:  # an older shim: Integers and Booleans go through Python
            self._integers = False
        self._lib, self.handle = lib, handle
        self._keep: tuple = ()

    @property
    def active(self) -> bool:
        """True when a shim instance was claimed (the fast path can be published)."""
        return self.handle is not None

    def withdraw(self) -> None:
        """Disarm the fast path (before the arrays it uses are replaced or freed, or when the instance fails)."""
        if self.handle is not None:
            self._lib.elevator_sway_shim_withdraw(self.handle)

    def publish(self, step_address: int, component, time: np.ndarray,
                variables: list[tuple[int, np.ndarray, int, float | None, float | None, int]],
                integers: list[tuple[int, np.ndarray, int]] = ()) -> bool:
        """Arm the fast path: the step function, the ``component`` whose ``table`` it steps, the time slot [s]
        and the variables.

        ``variables``: (value reference, array, index, lo, hi, flags) with :data:`SETTABLE`, :data:`LO_OPEN`,
        :data:`HI_OPEN` in flags (lo/hi None = unbounded). ``integers``: (value reference, int32 array, index) of
        Integer and Boolean variables that fmi2GetInteger/fmi2GetBoolean may read there (read only). The component
        and everything passed stay referenced until the next publish. Returns False if the shim refused (too many
        variables); then calls go through Python.
        """
        if self.handle is None:
            return False
        table = component.table
        n = len(variables)
        vrs = np.array([v[0] for v in variables], dtype=np.uint32)
        addrs = np.array([v[1].ctypes.data + 8 * v[2] for v in variables], dtype=np.int64)
        lo = np.array([-np.inf if v[3] is None else v[3] for v in variables], dtype=np.float64)
        hi = np.array([np.inf if v[4] is None else v[4] for v in variables], dtype=np.float64)
        flags = np.array([v[5] | (HAS_LO if v[3] is not None else 0) | (HAS_HI if v[4] is not None else 0)
                          for v in variables], dtype=np.int32)
        ivrs = np.array([v[0] for v in integers], dtype=np.uint32)
        iaddrs = np.array([v[1].ctypes.data + 4 * v[2] for v in integers], dtype=np.int64)
        self._keep = (component, table, time, vrs, addrs, lo, hi, flags, [v[1] for v in variables], ivrs, iaddrs,
                      [v[1] for v in integers])
        ok = self._lib.elevator_sway_shim_publish(self.handle, step_address, table.ctypes.data, time.ctypes.data, n,
                                                  vrs.ctypes.data, addrs.ctypes.data, lo.ctypes.data, hi.ctypes.data,
                                                  flags.ctypes.data)
        if ok == 1 and integers and self._integers:
            self._lib.elevator_sway_shim_publish_integers(self.handle, len(integers), ivrs.ctypes.data,
                                                          iaddrs.ctypes.data)
        return ok == 1
