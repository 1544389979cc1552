"""Speed of elevator_sway.elementary (the library's own sin, cos, exp, expm1) against libm, side by side.

Prints, in one process, warm, best of REPEATS:

- ns per call, compiled: elementary.sincos against math.sin + math.cos of the same argument, and elementary's
  exp + expm1 against math's, over N_CALLS arguments (a numba loop summing the results);
- SineSway.evaluate (elementary) against the same sine with np.sin and np.cos, over the time grid of
  stationary-bottom (120 s at its automatic step);
- the share of that sine in a whole ``simulate("stationary-bottom")`` (wall time of the run, printed beside);
- building.oscillator_propagator (elementary's exp, expm1, sin, cos) against the same closed form with math's,
  per call, and that difference times one call per Zhai step of ``simulate("quake-down-5")`` (the modal
  building evaluates the propagator at each time between its record's samples) against the run's wall time.

``--accuracy`` prints instead the largest error in ulps against mpmath (200 bits) of each function over
ACCURACY_POINTS seeded arguments per range (sin, cos: |x| <= 10, 1e5, 2^23, tiny, and the doubles nearest
k pi/2; exp: the whole range, near the subnormals, tiny; expm1: |x| <= 45, 2, tiny), and how often each
differs from the platform's (math.*).

    python benchmarks/bench_elementary.py [--accuracy]
"""
from __future__ import annotations

import math
import sys
import time

import numpy as np
from numba import njit

from elevator_sway import Parameters, elementary
from elevator_sway.building import SineSway, oscillator_propagator
from elevator_sway.simulate import simulate

N_CALLS = 1_000_000
REPEATS = 5
ACCURACY_POINTS = 3000


@njit
def _sincos_elementary(x):
    a = 0.0
    for v in x:
        s, c = elementary.sincos(v)
        a += s + c
    return a


@njit
def _sincos_libm(x):
    a = 0.0
    for v in x:
        a += math.sin(v) + math.cos(v)
    return a


@njit
def _exp_elementary(x):
    a = 0.0
    for v in x:
        a += elementary.exp(-1e-3 * v) + elementary.expm1(-1e-5 * v)
    return a


@njit
def _exp_libm(x):
    a = 0.0
    for v in x:
        a += math.exp(-1e-3 * v) + math.expm1(-1e-5 * v)
    return a


@njit
def _propagator_libm(omega, zeta, h):
    """building.oscillator_propagator's closed form with math's exp, expm1, sin, cos (as it was)."""
    w, z = omega, zeta
    wd = w * math.sqrt(1.0 - z * z)
    k, e, c, s = z * w / wd, math.exp(-z * w * h), math.cos(wd * h), math.sin(wd * h)
    p11, p12 = e * (c + k * s), e * s / wd
    p21, p22 = -e * w * w / wd * s, e * (c - k * s)
    em1, cm1 = math.expm1(-z * w * h), -2.0 * math.sin(0.5 * wd * h) ** 2
    one_minus_p11 = -(cm1 + k * s + em1 * (1.0 + cm1 + k * s))
    return p11, p12, p21, p22, one_minus_p11 / (w * w), p12


@njit
def _propagators(fn, h):
    a = 0.0
    for v in h:
        a += fn(1.5708, 0.02, v)[4]
    return a


def _best(fn, *args) -> float:
    """Best wall time [s] of REPEATS calls of fn(*args), after one untimed call."""
    fn(*args)
    times = []
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        fn(*args)
        times.append(time.perf_counter() - t0)
    return min(times)


def _sine_libm(sway: SineSway, t: np.ndarray):
    """SineSway.evaluate as it was with numpy's (libm's) sin and cos."""
    w = 2 * math.pi / sway.period
    tau = t - sway.t_start
    on = tau >= 0
    return (np.where(on, sway.amplitude * np.sin(w * tau), 0.0),
            np.where(on, sway.amplitude * w * np.cos(w * tau), 0.0))


def main() -> None:
    x = np.random.default_rng(0).uniform(0.0, 2000.0, N_CALLS)
    rows = [("sin + cos of one argument", _sincos_elementary, _sincos_libm),
            ("exp + expm1", _exp_elementary, _exp_libm)]
    print(f"compiled, ns per call ({N_CALLS} arguments, best of {REPEATS}):")
    for label, own, libm in rows:
        a, b = _best(own, x) / N_CALLS * 1e9, _best(libm, x) / N_CALLS * 1e9
        print(f"  {label:28s} elementary {a:6.1f}   libm {b:6.1f}   ratio {a / b:.2f}")
    p = Parameters()
    simulate("stationary-bottom", p, duration=1.0)  # warm: loads the compiled kernels
    t_run = _best(lambda: simulate("stationary-bottom", p))
    run = simulate("stationary-bottom", p)
    dt = float(run.dt)  # the run's automatic step [s]
    grid = np.arange(0.0, 120.0 + dt / 2, dt)
    sway = SineSway(p.A_roof, p.T1)
    a, b = _best(sway.evaluate, grid), _best(_sine_libm, sway, grid)
    print(f"SineSway.evaluate over {grid.size} times (120 s at dt = {dt:g} s): elementary {a * 1e3:.2f} ms, "
          f"np.sin/np.cos {b * 1e3:.2f} ms, ratio {a / b:.2f}")
    print(f"simulate('stationary-bottom') 120 s: {t_run:.3f} s wall; the sine's difference is "
          f"{(a - b) / t_run * 100:+.2f} % of it")
    h = np.random.default_rng(1).uniform(1e-5, 0.01, N_CALLS)
    a = _best(_propagators, oscillator_propagator, h) / N_CALLS
    b = _best(_propagators, _propagator_libm, h) / N_CALLS
    simulate("quake-down-5", p, duration=1.0)
    t_quake = _best(lambda: simulate("quake-down-5", p))
    calls = simulate("quake-down-5", p).steps  # the sway is evaluated once per Zhai step
    print(f"oscillator_propagator per call: elementary {a * 1e9:.1f} ns, math {b * 1e9:.1f} ns, ratio {a / b:.2f}; "
          f"simulate('quake-down-5') {t_quake:.3f} s wall, {calls} Zhai steps: {(a - b) * calls * 1e3:+.2f} ms "
          f"({(a - b) * calls / t_quake * 100:+.2f} % of the run)")


def accuracy() -> None:
    import mpmath

    rng = np.random.default_rng(1)
    n = ACCURACY_POINTS
    with mpmath.workprec(200):
        ks = np.concatenate([np.arange(1, 2000), rng.integers(1, int(elementary.TRIG_MAX * 2 / math.pi), 2000)])
        near = np.array([float(int(k) * mpmath.pi / 2) for k in ks])
    trig = np.concatenate([rng.uniform(-10, 10, n), rng.uniform(-1e5, 1e5, n), rng.uniform(-2**23, 2**23, n),
                           10 ** rng.uniform(-10, 0, n), near, -near])
    tiny = 10 ** rng.uniform(-18, 0, n) * rng.choice([-1.0, 1.0], n)
    cases = [("sin", elementary.sin, mpmath.sin, trig), ("cos", elementary.cos, mpmath.cos, trig),
             ("exp", elementary.exp, mpmath.exp, np.concatenate([rng.uniform(-745, 709.7, n), rng.uniform(-2, 2, n),
                                                                  rng.uniform(-745.13, -708, 300), tiny])),
             ("expm1", elementary.expm1, mpmath.expm1, np.concatenate([rng.uniform(-45, 45, n), rng.uniform(-2, 2, n),
                                                                        tiny]))]
    print("largest error against mpmath (200 bits), ulps of the exact value:")
    for name, fn, exact, xs in cases:
        worst, at = 0.0, 0.0
        with mpmath.workprec(200):
            for x in xs:
                e = exact(mpmath.mpf(float(x)))
                u = math.ulp(float(e)) if float(e) != 0.0 else 5e-324
                err = float(abs(mpmath.mpf(fn(float(x))) - e) / u)  # divided in mpmath: subnormal errors too
                if err > worst:
                    worst, at = err, float(x)
        libm = getattr(math, name)
        other = sum(fn(float(x)) != libm(float(x)) for x in xs)
        print(f"  {name:6s} {xs.size:6d} arguments: {worst:.3f} ulp (at x = {at!r}); differs from math.{name} "
              f"for {other / xs.size * 100:.1f} %")


if __name__ == "__main__":
    accuracy() if "--accuracy" in sys.argv[1:] else main()
