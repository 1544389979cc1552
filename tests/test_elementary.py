"""elevator_sway.elementary: the library's own sin, cos, exp, expm1 against mpmath (independent, 200-bit) and
against the platform's libm (math.*), special values, symmetry, and the sine's range."""
from __future__ import annotations

import math

import mpmath
import numpy as np
import pytest
from numba import njit

from elevator_sway import elementary
from elevator_sway.building import SineSway, SwayError
from elevator_sway.fmu.components import BuildingComponent

RNG = np.random.default_rng(20261218)


@njit(cache=True)
def _map(which, x):
    """elementary's function ``which`` (0 sin, 1 cos, 2 exp, 3 expm1) of every element of x."""
    out = np.empty(x.size)
    for i in range(x.size):
        v = x[i]
        out[i] = (elementary.sin(v) if which == 0 else elementary.cos(v) if which == 1
                  else elementary.exp(v) if which == 2 else elementary.expm1(v))
    return out


FUNCTIONS = {  # name: (index in _map, mpmath's function, math's function)
    "sin": (0, mpmath.sin, math.sin), "cos": (1, mpmath.cos, math.cos),
    "exp": (2, mpmath.exp, math.exp), "expm1": (3, mpmath.expm1, math.expm1),
}


def _near_multiples_of_half_pi(ks) -> np.ndarray:
    """The doubles nearest k pi/2: the reduction's hardest arguments (the reduced argument smallest)."""
    with mpmath.workprec(200):
        return np.array([float(int(k) * mpmath.pi / 2) for k in ks])


def _arguments(name: str) -> np.ndarray:
    """A few hundred arguments over the ranges the library uses and well beyond (seeded)."""
    if name in ("sin", "cos"):
        ks = np.concatenate([np.arange(1, 40), RNG.integers(40, 5_000_000, 60)])
        short = RNG.uniform(-2.0**-5, 2.0**-5, 60)  # the short series, its ends included
        short[:4] = [2.0**-5, -2.0**-5, np.nextafter(2.0**-5, 1.0), np.nextafter(-2.0**-5, -1.0)]
        return np.concatenate([short, RNG.uniform(-7, 7, 100), RNG.uniform(-1e5, 1e5, 100),
                               RNG.uniform(-elementary.TRIG_MAX, elementary.TRIG_MAX, 60),
                               10.0 ** RNG.uniform(-12, 0, 40), _near_multiples_of_half_pi(ks)])
    short = RNG.uniform(-2.0**-7, 2.0**-7, 60)  # exp, expm1: the short series (no reduction), its ends included
    short[:4] = [2.0**-7, -2.0**-7, np.nextafter(2.0**-7, 1.0), np.nextafter(-2.0**-7, -1.0)]
    if name == "exp":
        return np.concatenate([short, RNG.uniform(-745.0, 709.7, 150), RNG.uniform(-1, 1, 100),
                               RNG.uniform(-745.1, -708.5, 30), 10.0 ** RNG.uniform(-17, -1, 40) * -1.0])
    return np.concatenate([short, RNG.uniform(-45, 45, 100), RNG.uniform(-1.5, 1.5, 150),
                           10.0 ** RNG.uniform(-17, -1, 60) * RNG.choice([-1.0, 1.0], 60)])


def _ulps(got: float, exact) -> float:
    """|got - exact| in units of the last place of the exact value rounded to a double (subnormal ulp below)."""
    nearest = float(exact)
    ulp = math.ulp(nearest) if nearest != 0.0 else 5e-324
    return float(abs(mpmath.mpf(got) - exact) / ulp)  # divided in mpmath (a subnormal difference would round)


@pytest.mark.parametrize("name", list(FUNCTIONS))
def test_within_an_ulp_of_mpmath(name):
    """Each function within 1 ulp of the exact value (mpmath at 200 bits) over a few hundred arguments, the
    hardest reductions (the doubles nearest k pi/2, k up to 5e6) included; measured: at most 0.75 ulp."""
    which, exact, _ = FUNCTIONS[name]
    x = _arguments(name)
    got = _map(which, x)
    with mpmath.workprec(200):
        errors = [_ulps(g, exact(mpmath.mpf(float(v)))) for g, v in zip(got, x)]
    assert max(errors) <= 1.0, (name, x[int(np.argmax(errors))], max(errors))
    assert max(errors) > 0.0  # not the exact values (a test that could not fail otherwise)


@pytest.mark.parametrize("name", list(FUNCTIONS))
def test_within_an_ulp_of_libm_over_many_arguments(name):
    """Against the platform's libm (glibc: correctly rounded in practice) over 20000 arguments: never more than
    1 ulp apart, and most equal."""
    which, _, libm = FUNCTIONS[name]
    lo, hi = {"sin": (-1e5, 1e5), "cos": (-1e5, 1e5), "exp": (-740.0, 709.0), "expm1": (-40.0, 40.0)}[name]
    x = np.concatenate([RNG.uniform(lo, hi, 10000), RNG.uniform(-2, 2, 10000)])
    got = _map(which, x)
    ref = np.array([libm(v) for v in x])
    ulp = np.array([math.ulp(v) for v in ref])
    diff = np.abs(got - ref) / ulp
    assert diff.max() <= 1.0
    assert (diff == 0).mean() > 0.9


def test_the_building_arguments_of_the_library_are_within_an_ulp():
    """The arguments the library takes: the sine's phase 2 pi t / T1 over a 120 s run at 0.625 ms steps (T1 =
    4 s), and the modal step's exp(-zeta w h), expm1, sin(w_d h) at h from 1e-5 to 0.2 s."""
    t = np.arange(0, 192001) * 0.000625
    phase = (2 * math.pi / 4.0) * t
    s, c = elementary.sincos_array(phase)
    for got, libm in ((s, np.sin(phase)), (c, np.cos(phase))):
        assert (np.abs(got - libm) <= np.array([math.ulp(v) for v in libm])).all()
    h = np.geomspace(1e-5, 0.2, 200)
    for fn, arg in ((2, -0.02 * 1.5 * h), (3, -0.02 * 1.5 * h), (0, 1.5 * h), (0, 0.75 * h)):
        got = _map(fn, arg)
        with mpmath.workprec(200):
            exact = [FUNCTIONS[["sin", "cos", "exp", "expm1"][fn]][1](mpmath.mpf(float(v))) for v in arg]
        assert max(_ulps(g, e) for g, e in zip(got, exact)) <= 1.0


def test_special_values():
    sin, cos, exp, expm1 = elementary.sin, elementary.cos, elementary.exp, elementary.expm1
    for x in (0.0, -0.0, 1e-300, -1e-300, 5e-324):
        assert sin(x) == x and math.copysign(1.0, sin(x)) == math.copysign(1.0, x)
        assert cos(x) == 1.0 and exp(x) == 1.0
        assert expm1(x) == x and math.copysign(1.0, expm1(x)) == math.copysign(1.0, x)
    for x in (math.inf, -math.inf, math.nan, elementary.TRIG_MAX * (1 + 2**-52), -1e300):
        assert math.isnan(sin(x)) and math.isnan(cos(x)) and math.isnan(elementary.sincos(x)[1])
    assert not math.isnan(sin(elementary.TRIG_MAX)) and abs(sin(elementary.TRIG_MAX)) <= 1.0
    assert exp(math.inf) == math.inf and exp(-math.inf) == 0.0 and math.isnan(exp(math.nan))
    assert exp(709.78) == math.exp(709.78) and exp(709.79) == math.inf and exp(1000.0) == math.inf
    assert exp(-745.2) == 0.0 and exp(-745.0) == math.exp(-745.0) == 5e-324  # the smallest subnormal
    assert exp(-720.0) == math.exp(-720.0)  # gradual underflow
    assert exp(1.0) == math.e and exp(-1.0) == 1 / math.e
    assert expm1(math.inf) == math.inf and expm1(-math.inf) == -1.0 and math.isnan(expm1(math.nan))
    assert expm1(-50.0) == -1.0 and expm1(709.0) == math.exp(709.0) and expm1(710.0) == math.inf
    assert sin(math.pi / 2) == 1.0 and cos(math.pi) == -1.0 and sin(math.pi) == math.sin(math.pi)


def test_sin_is_odd_and_cos_even_bit_for_bit():
    x = np.concatenate([RNG.uniform(-1e6, 1e6, 5000), RNG.uniform(-4, 4, 5000)])
    s, c = elementary.sincos_array(x)
    sm, cm = elementary.sincos_array(-x)
    assert np.array_equal(sm, -s) and np.array_equal(cm, c)
    assert np.array_equal(s, _map(0, x)) and np.array_equal(c, _map(1, x))  # sincos is sin and cos


def test_the_sine_building_refuses_a_phase_beyond_the_range():
    """Beyond TRIG_MAX of phase (t - t_start > 2^23 T1 / 2 pi: 267 000 s at T1 = 0.2 s) SineSway raises,
    naming the limit, and the BuildingSway component refuses the step naming the phase, the limit and the last
    time it can reach; within it both run."""
    limit = elementary.TRIG_MAX * 0.2 / (2 * math.pi)
    sway = SineSway(0.1, 0.2)
    y, _ = sway.evaluate([0.0, limit * 0.999])
    assert np.isfinite(y).all()
    with pytest.raises(SwayError, match=rf"SineSway: the sine building's phase 839\d{{4}}\.\d+ rad at t = "
                       rf"{limit * 1.001!r} s exceeds elementary.TRIG_MAX = 8388608.0 rad: at T1 = 0.2 s it cannot "
                       rf"run beyond t = {limit!r} s"):
        sway.evaluate([0.0, limit * 1.001])
    comp = BuildingComponent("sine", T1=0.2, t0=limit - 1.0)
    comp.step(limit - 1.0, 0.5)
    message = (rf"the sine building's phase 838862\d\.\d+ rad at t = {limit + 0.5!r} s exceeds "
               rf"elementary.TRIG_MAX = 8388608.0 rad: at T1 = 0.2 s it cannot run beyond t = 267017\.68\d+ s")
    with pytest.raises(ValueError, match=message):
        comp.step(limit - 0.5, 1.0)
