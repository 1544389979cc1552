"""The library's own sin, cos, exp and expm1: the same bits on every platform (docs/numerics.md).

The building's sine sway and its modal oscillator's exact step are the only elementary functions of the physics.
Computed by the platform's libm they differ in the last bit between glibc (the library, the Linux FMUs) and
mingw-w64's x87 code (the win64 DLLs), and the car's contacts amplify a last bit to 1e-5 of a run's peak. These
functions use only IEEE additions and multiplications in a fixed order (compiled without fastmath, so no FMA
contraction and no reassociation), so the JIT, the Linux .so and the win64 DLL compute the same bits.

Method (textbook, written here): Cody-Waite range reduction, x = k pi/2 + r (sin, cos) or x = k ln 2 + r (exp,
expm1) with the constant split into parts whose products with k are exact, r carried as a double-double
(r_hi + r_lo); then the Taylor series of the reduced argument to enough terms (truncation below 2^-58 of the
result), evaluated by Horner, with the leading terms added last and compensated. Measured error against mpmath:
below one ulp (tests/test_elementary.py).

Ranges:

- sin, cos: |x| <= TRIG_MAX = 2^23 rad (k < 2^23 keeps k times each 30-bit part of pi/2 exact); beyond it, and
  for inf and nan, they return nan. sin(-0) = -0.
- exp: every double (overflow to inf above 709.78, gradual underflow below -708.4, 0 below -745.2).
  exp and expm1 take a series of seven terms, without reduction, for |x| <= 2^-7, sin and cos of five and
  four for |x| <= 2^-5 (the modal building's step setup: 2.2 times libm's cost, bench_elementary.py).
- expm1: every double (-1 below -40, exp(x) above 40, x itself for |x| < 2^-54 (so -0 stays -0)).
"""
from __future__ import annotations

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

__all__ = ["sin", "cos", "sincos", "exp", "expm1", "sincos_array", "TRIG_MAX"]

TRIG_MAX = 8388608.0
"""Largest |x| [rad] for which :func:`sin` and :func:`cos` reduce exactly (2^23); beyond it they return nan."""

# pi/2 = _PIO2_1 + _PIO2_2 + _PIO2_3 + _PIO2_4 (+ 5e-45): the first three of 30 significant bits each, so that
# k * part is exact for |k| < 2^23 (nearest-rounded splits of pi/2, computed with mpmath at 400 bits)
_PIO2_1 = float.fromhex("0x1.921fb54800000p+0")
_PIO2_2 = float.fromhex("-0x1.de973dc800000p-31")
_PIO2_3 = float.fromhex("-0x1.9d9cceb800000p-62")
_PIO2_4 = float.fromhex("-0x1.1fc8f8cbb5bf7p-93")
_TWO_OVER_PI = float.fromhex("0x1.45f306dc9c883p-1")
# ln 2 = _LN2_1 + _LN2_2 (+ 2e-31): _LN2_1 of 42 bits, so that k * _LN2_1 is exact for |k| < 2^11
_LN2_1 = float.fromhex("0x1.62e42fefa3800p-1")
_LN2_2 = float.fromhex("0x1.ef35793c76730p-45")
_INV_LN2 = float.fromhex("0x1.71547652b82fep+0")
_ROUND = 6755399441055744.0  # 1.5 * 2^52: (y + _ROUND) - _ROUND is y rounded to the nearest integer, |y| < 2^51
_SPLIT = 134217729.0  # 2^27 + 1: Veltkamp's split of a double into two 26-bit halves

# Taylor coefficients (-1)^n / (2n+1)!, (-1)^n / (2n)!, 1 / n! as nearest doubles
_S3, _S5, _S7, _S9 = -1.0 / 6.0, 1.0 / 120.0, -1.0 / 5040.0, 1.0 / 362880.0
_S11, _S13, _S15, _S17 = -1.0 / 39916800.0, 1.0 / 6227020800.0, -1.0 / 1307674368000.0, 1.0 / 355687428096000.0
_C4, _C6, _C8, _C10 = 1.0 / 24.0, -1.0 / 720.0, 1.0 / 40320.0, -1.0 / 3628800.0
_C12, _C14, _C16, _C18 = 1.0 / 479001600.0, -1.0 / 87178291200.0, 1.0 / 20922789888000.0, -1.0 / 6402373705728000.0
_E2, _E3, _E4, _E5, _E6 = 1.0 / 2.0, 1.0 / 6.0, 1.0 / 24.0, 1.0 / 120.0, 1.0 / 720.0
_E7, _E8, _E9, _E10 = 1.0 / 5040.0, 1.0 / 40320.0, 1.0 / 362880.0, 1.0 / 3628800.0
_E11, _E12, _E13, _E14 = 1.0 / 39916800.0, 1.0 / 479001600.0, 1.0 / 6227020800.0, 1.0 / 87178291200.0
_E15 = 1.0 / 1307674368000.0


@intrinsic
def _f64_from_bits(typingctx, bits):
    """The double whose IEEE bit pattern is the int64 ``bits`` (an LLVM bitcast; no library call)."""
    sig = types.float64(types.int64)

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.DoubleType())

    return sig, codegen


@njit(cache=True)
def _pow2(k):
    """2^k (a double, exact) for an integer -1022 <= k <= 1023."""
    return _f64_from_bits(np.int64(k + 1023) << 52)


@njit(cache=True)
def _two_sum(a, b):
    """(s, e) with s = fl(a + b) and s + e = a + b exactly (Knuth)."""
    s = a + b
    bb = s - a
    return s, (a - (s - bb)) + (b - bb)


@njit(cache=True)
def _square(a):
    """(p, e) with p = fl(a * a) and p + e = a * a exactly (Dekker, Veltkamp's split), |a| < 2^995."""
    p = a * a
    c = _SPLIT * a
    hi = c - (c - a)
    lo = a - hi
    return p, ((hi * hi - p) + 2.0 * hi * lo) + lo * lo


@njit(cache=True)
def _reduce_pio2(x):
    """(k, r_hi, r_lo): x = k pi/2 + r_hi + r_lo, |r| <= pi/4 (plus rounding), r as a double-double; |x| <=
    TRIG_MAX."""
    kd = (x * _TWO_OVER_PI + _ROUND) - _ROUND
    a = x - kd * _PIO2_1  # exact: a multiple of ulp(x) not larger than |x|
    s, e1 = _two_sum(a, -kd * _PIO2_2)  # kd * part exact (30-bit parts, |k| < 2^23)
    s, e2 = _two_sum(s, -kd * _PIO2_3)
    s, e3 = _two_sum(s, -kd * _PIO2_4)
    r_hi, r_lo = _two_sum(s, (e1 + e2) + e3)
    return np.int64(kd), r_hi, r_lo


@njit(cache=True)
def _sin_kernel(r_hi, r_lo, z):
    """sin(r_hi + r_lo) for |r| <= pi/4, z = fl(r_hi^2): r + r^3 S(r^2) with sin's Taylor series to r^17
    (truncation 1e-19 relative), the r_lo term as r_lo cos(r)."""
    s = _S5 + z * (_S7 + z * (_S9 + z * (_S11 + z * (_S13 + z * (_S15 + z * _S17)))))
    return r_hi + (r_hi * z * (_S3 + z * s) + r_lo * (1.0 - 0.5 * z))


@njit(cache=True)
def _cos_kernel(r_hi, r_lo, z, z_lo):
    """cos(r_hi + r_lo) for |r| <= pi/4, z + z_lo = r_hi^2 exactly: 1 - z/2 + z^2 C(z) with cos's Taylor series to
    r^18 (truncation 4e-21), 1 - z/2 compensated, the r_lo term as -r_lo sin(r)."""
    c = _C4 + z * (_C6 + z * (_C8 + z * (_C10 + z * (_C12 + z * (_C14 + z * (_C16 + z * _C18))))))
    hz = 0.5 * z
    t = 1.0 - hz
    return t + ((((1.0 - t) - hz) - 0.5 * z_lo) + (z * z * c - r_hi * r_lo))


@njit(cache=True)
def _sincos_small(x):
    """(sin x, cos x) for |x| <= 2^-5, no reduction: the series to x^9 and x^8 (truncation 2^-71 relative); the
    modal building's step angles w_d h are this small (the setup then costs 2.2 times libm's, bench_elementary.py)."""
    z, z_lo = _square(x)
    s = x + x * z * (_S3 + z * (_S5 + z * (_S7 + z * _S9)))
    hz = 0.5 * z
    t = 1.0 - hz
    return s, t + ((((1.0 - t) - hz) - 0.5 * z_lo) + z * z * (_C4 + z * (_C6 + z * _C8)))


@njit(cache=True)
def sincos(x):
    """(sin x, cos x) of x [rad], both from one range reduction; within an ulp for |x| <= TRIG_MAX, (nan, nan)
    beyond it and for inf and nan. Dimensionless."""
    if not abs(x) <= TRIG_MAX:
        return np.nan, np.nan
    if abs(x) < 7.450580596923828e-09:  # 2^-27: sin x = x, cos x = 1 in doubles
        return x, 1.0
    if abs(x) <= 0.03125:
        return _sincos_small(x)
    k, r_hi, r_lo = _reduce_pio2(x)
    z, z_lo = _square(r_hi)
    s, c = _sin_kernel(r_hi, r_lo, z), _cos_kernel(r_hi, r_lo, z, z_lo)
    n = k & 3
    if n == 0:
        return s, c
    if n == 1:
        return c, -s
    if n == 2:
        return -s, -c
    return -c, s


@njit(cache=True)
def sin(x):
    """sin x of x [rad] (dimensionless): within an ulp for |x| <= TRIG_MAX, nan beyond it and for inf and nan."""
    return sincos(x)[0]


@njit(cache=True)
def cos(x):
    """cos x of x [rad] (dimensionless): within an ulp for |x| <= TRIG_MAX, nan beyond it and for inf and nan."""
    return sincos(x)[1]


@njit(cache=True)
def sincos_array(x):
    """(sin x, cos x) elementwise of a 1-D float64 array x [rad], as two new arrays (:func:`sincos`)."""
    s, c = np.empty(x.size), np.empty(x.size)
    for i in range(x.size):
        s[i], c[i] = sincos(x[i])
    return s, c


@njit(cache=True)
def _reduce_ln2(x):
    """(k, r_hi, r_lo): x = k ln 2 + r_hi + r_lo, |r| <= ln2/2 (plus rounding), r as a double-double; |x| < 746."""
    kd = (x * _INV_LN2 + _ROUND) - _ROUND
    a = x - kd * _LN2_1  # exact (42-bit part, |k| < 2^11)
    r_hi, r_lo = _two_sum(a, -kd * _LN2_2)
    return np.int64(kd), r_hi, r_lo


@njit(cache=True)
def _expm1_kernel(r):
    """r^2 (1/2 + r/6 + ... + r^13/15!): expm1(r) - r by exp's Taylor series to r^15 (|r| <= ln2/2: truncation
    3e-20 relative)."""
    p = _E4 + r * (_E5 + r * (_E6 + r * (_E7 + r * (_E8 + r * (_E9 + r * (_E10 + r * (_E11 + r * (
        _E12 + r * (_E13 + r * (_E14 + r * _E15))))))))))
    z, z_lo = _square(r)
    return z * (_E2 + r * (_E3 + r * p)) + 0.5 * z_lo


@njit(cache=True)
def _expm1_small(r):
    """expm1(r) - r for |r| <= 2^-7 by the series to r^7 (truncation 2^-64 relative): the modal building's
    arguments, zeta w h, are this small (the setup then costs 2.2 times libm's, bench_elementary.py)."""
    z, z_lo = _square(r)
    return z * (_E2 + r * (_E3 + r * (_E4 + r * (_E5 + r * (_E6 + r * _E7))))) + 0.5 * z_lo


@njit(cache=True)
def exp(x):
    """e^x of x (dimensionless): within an ulp; inf above 709.78, 0 below -745.2, nan for nan."""
    if not x < 710.0:
        return x if x != x else np.inf
    if not x > -746.0:
        return 0.0
    if abs(x) < 5.551115123125783e-17:  # 2^-54: e^x rounds to 1 + x
        return 1.0 + x
    if abs(x) <= 0.0078125:  # 2^-7: no reduction, the short series
        s, s_err = _two_sum(x, _expm1_small(x))
        hi, lo = _two_sum(1.0, s)
        return hi + (lo + s_err)
    k, r_hi, r_lo = _reduce_ln2(x)
    q = _expm1_kernel(r_hi) + r_lo * (1.0 + r_hi)  # expm1(r) - r_hi
    s, s_err = _two_sum(r_hi, q)
    hi, lo = _two_sum(1.0, s)
    p = hi + (lo + s_err)  # e^r
    if k > 1023:
        return (2.0 * p) * _pow2(k - 1)
    if k < -1022:
        return (p * _pow2(k + 1000)) * _pow2(-1000)  # one rounding, into the subnormals
    return p * _pow2(k)


@njit(cache=True)
def expm1(x):
    """e^x - 1 of x (dimensionless), accurate for small |x|: within an ulp; -1 below -40, inf above 709.78, nan
    for nan."""
    if abs(x) < 5.551115123125783e-17 or x != x:  # 2^-54 (and +-0, nan): e^x - 1 rounds to x
        return x
    if x > 40.0:
        return exp(x)  # the -1 is below half an ulp of e^x
    if x < -40.0:
        return -1.0  # e^x below half an ulp of 1
    if abs(x) <= 0.0078125:  # 2^-7: the short series
        return x + _expm1_small(x)
    if abs(x) <= 0.34657359027997264:  # ln2/2: the series directly
        return x + _expm1_kernel(x)
    k, r_hi, r_lo = _reduce_ln2(x)
    # e^x - 1 = 2^k (1 + e) - 1, e = expm1(r) as e_hi + e_lo: summed (2^k - 1) + 2^k e_hi + 2^k e_lo compensated
    q = _expm1_kernel(r_hi) + r_lo * (1.0 + r_hi)
    e_hi, e_lo = _two_sum(r_hi, q)
    scale = _pow2(k)
    a, a_err = _two_sum(scale, -1.0)
    t, t_err = _two_sum(a, scale * e_hi)
    return t + ((t_err + a_err) + scale * e_lo)
