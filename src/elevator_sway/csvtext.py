"""CSV rows as text, fast: what ``np.savetxt(fh, data, delimiter=",", fmt="%.9g")`` writes, byte for byte.

``np.savetxt`` formats every value with Python's ``%`` operator, about 0.3 us a value: 0.35 s for the
24 001 x 32 values of a 120 s run, longer than its simulation. :func:`format_rows` formats them in a
compiled loop. Python's ``%.9g`` is correctly rounded (the exact binary value decides the 9th digit);
the loop scales each value to nine integer digits in floating point, which is exact to a few units in
the last place, and hands every value whose rounding that error could change (its scaled fraction
within 1e-5 of one half, about 2 values in 100 000) back to Python's own ``%.9g``. So the text is
Python's in every case, which ``tests/test_csvtext.py`` checks on values of every magnitude.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["format_rows", "write_rows"]

MAX_CHARS = 17
"""The longest ``%.9g`` text of a float64 and its separator: ``-1.23456789e-308,``."""

_AMBIGUOUS = 1e-5
"""A scaled value (nine integer digits, computed to ~1e-6 absolute) whose fraction lies this close to one
half is rounded by Python instead."""

_P10 = np.array([float(f"1e{k}") for k in range(0, 309)])  # correctly rounded powers of ten


@njit(cache=True)
def _scaled(ax, e):
    """|x| * 10**(8 - e) [-]: |x| with nine digits before the point if e is its decimal exponent."""
    s = 8 - e
    if s >= 0:
        if s > 300:
            return ax * _P10[300] * _P10[s - 300]
        return ax * _P10[s]
    return ax / _P10[-s]


@njit(cache=True)
def _put_int(out, pos, value, width):
    """Write ``value`` as ``width`` decimal digits at ``out[pos:]``; returns the position after them."""
    for k in range(width - 1, -1, -1):
        out[pos + k] = 48 + value % 10
        value //= 10
    return pos + width


@njit(cache=True)
def _format_g9(x, out, pos):
    """Write ``%.9g`` of ``x`` at ``out[pos:]``; returns the position after it, or -1 if the rounding is too
    close to call (nothing is then written that counts)."""
    if x != x:
        out[pos], out[pos + 1], out[pos + 2] = 110, 97, 110  # nan
        return pos + 3
    if x < 0.0 or (x == 0.0 and math.copysign(1.0, x) < 0.0):
        out[pos] = 45  # '-'
        pos += 1
    ax = abs(x)
    if ax == 0.0:
        out[pos] = 48
        return pos + 1
    if ax == math.inf:
        out[pos], out[pos + 1], out[pos + 2] = 105, 110, 102  # inf
        return pos + 3
    e = int(math.floor(math.log10(ax)))
    y = _scaled(ax, e)
    for _ in range(3):  # log10 may be one off near a power of ten
        if y >= 999999999.5:
            e += 1
        elif y < 99999999.5:
            e -= 1
        else:
            break
        y = _scaled(ax, e)
    frac = y - math.floor(y)
    if abs(frac - 0.5) < _AMBIGUOUS or y >= 999999999.5 - _AMBIGUOUS or y < 99999999.5 + _AMBIGUOUS:
        return -1
    m = int(math.floor(y + 0.5))  # nine digits, 1e8 <= m < 1e9
    n_digits = 9
    while m % 10 == 0:
        m //= 10
        n_digits -= 1
    if -4 <= e < 9:  # fixed notation
        if e < 0:
            out[pos], out[pos + 1] = 48, 46  # "0."
            pos += 2
            for _ in range(-e - 1):
                out[pos] = 48
                pos += 1
            return _put_int(out, pos, m, n_digits)
        if n_digits <= e + 1:  # an integer
            pos = _put_int(out, pos, m, n_digits)
            for _ in range(e + 1 - n_digits):
                out[pos] = 48
                pos += 1
            return pos
        tail = n_digits - (e + 1)
        p10 = 10 ** tail
        pos = _put_int(out, pos, m // p10, e + 1)
        out[pos] = 46
        return _put_int(out, pos + 1, m % p10, tail)
    p10 = 10 ** (n_digits - 1)
    out[pos] = 48 + m // p10
    pos += 1
    if n_digits > 1:
        out[pos] = 46
        pos = _put_int(out, pos + 1, m % p10, n_digits - 1)
    out[pos] = 101  # 'e'
    out[pos + 1] = 45 if e < 0 else 43
    ae = abs(e)
    return _put_int(out, pos + 2, ae, 3 if ae >= 100 else 2)


@njit(cache=True)
def _format_from(data, start, out, pos):
    """Format the values of the C-ordered 2-D ``data`` from flat index ``start`` on into ``out[pos:]``, commas
    between the values of a row and a newline after each row. Returns (flat index reached, position): the
    index equals ``data.size`` when done, else it names the value whose rounding Python must decide."""
    n_cols = data.shape[1]
    flat = data.ravel()
    for k in range(start, flat.size):
        end = _format_g9(flat[k], out, pos)
        if end < 0:
            return k, pos
        out[end] = 10 if (k + 1) % n_cols == 0 else 44
        pos = end + 1
    return flat.size, pos


def format_rows(data: np.ndarray) -> bytes:
    """The text (ASCII bytes) that ``np.savetxt(fh, data, delimiter=",", fmt="%.9g")`` writes for the 2-D float
    array ``data``: one line per row, values separated by commas, each line ending in a newline."""
    data = np.ascontiguousarray(data, dtype=np.float64)
    if data.ndim != 2:
        raise ValueError(f"data: expected a 2-D array, got {data.ndim} dimensions")
    if data.size == 0:
        return b""
    out = np.empty(data.size * MAX_CHARS, dtype=np.uint8)
    k, pos = 0, 0
    while True:
        k, pos = _format_from(data, k, out, pos)
        if k == data.size:
            return out[:pos].tobytes()
        text = (b"%.9g" % float(data.flat[k])) + (b"\n" if (k + 1) % data.shape[1] == 0 else b",")
        out[pos:pos + len(text)] = np.frombuffer(text, dtype=np.uint8)
        pos += len(text)
        k += 1


def write_rows(fh, data: np.ndarray) -> None:
    """Write :func:`format_rows` of ``data`` to the text file ``fh`` (as ``np.savetxt`` with ``%.9g`` would)."""
    fh.write(format_rows(data).decode("ascii"))
