"""The modified Zhai scheme (MODEL.md §9) against exact solutions of linear and piecewise-linear oscillators."""
from __future__ import annotations

import math

import numpy as np
import pytest

from elevator_sway.zhai import MAX_SPLITS, amplification, crossing_fraction, integrate, predict, stability_limit

# ------------------------------------------------------------------------------------------- helpers


def oscillator(w, zeta=0.0):
    """accel(t, x, v) of x'' + 2 zeta w x' + w^2 x = 0."""
    return lambda t, x, v: -w * w * x - 2.0 * zeta * w * v


def exact_free(t, w, zeta, x0=1.0, v0=0.0):
    """Exact (x, v) of the damped oscillator from (x0, v0)."""
    wd = w * math.sqrt(1.0 - zeta**2)
    s = zeta * w
    e = math.exp(-s * t)
    c, sn = math.cos(wd * t), math.sin(wd * t)
    b = (v0 + s * x0) / wd
    x = e * (x0 * c + b * sn)
    v = e * (-s * (x0 * c + b * sn) + (-x0 * wd * sn + b * wd * c))
    return x, v


def state_error(x, v, xe, ve, w):
    """Error norm sqrt(dx^2 + (dv/w)^2)."""
    return math.hypot(x - xe, (v - ve) / w)


class Counting:
    """Wrap accel to count its calls: integrate calls it once at t = 0 and once per (sub-)step."""

    def __init__(self, accel):
        self.accel, self.calls = accel, 0

    def __call__(self, t, x, v):
        self.calls += 1
        return self.accel(t, x, v)


def run_counting(accel, x0, v0, t_end, dt, **kw):
    counted = Counting(accel)
    t, x, v = integrate(counted, x0, v0, t_end, dt, **kw)
    splits = counted.calls - 1 - (len(t) - 1)
    return t, x, v, splits


# ------------------------------------------------------------------------------ second-order accuracy


@pytest.mark.parametrize("zeta", [0.0, 0.05])
def test_second_order_convergence(zeta):
    """Global error at t = 5 s against the exact solution falls ~4x per halving of dt (psi = phi = 1/2)."""
    w, t_end = 3.0, 5.0
    xe, ve = exact_free(t_end, w, zeta)
    errors = []
    for dt in (0.02, 0.01, 0.005):
        t, x, v = integrate(oscillator(w, zeta), 1.0, 0.0, t_end, dt)
        assert t[-1] == pytest.approx(t_end)
        errors.append(state_error(x[-1, 0], v[-1, 0], xe, ve, w))
    ratios = [errors[0] / errors[1], errors[1] / errors[2]]
    assert all(3.5 < r < 4.5 for r in ratios), (errors, ratios)
    assert errors[-1] < 2e-4


def test_convergence_measure_detects_first_order():
    """Control: the same measurement shows the one-step form (psi = phi = 0) is only first order (ratio ~2)."""
    w, t_end = 3.0, 5.0
    xe, ve = exact_free(t_end, w, 0.05)
    errors = []
    for dt in (0.02, 0.01, 0.005):
        t, x, v = integrate(oscillator(w, 0.05), 1.0, 0.0, t_end, dt, psi=0.0, phi=0.0)
        errors.append(state_error(x[-1, 0], v[-1, 0], xe, ve, w))
    ratios = [errors[0] / errors[1], errors[1] / errors[2]]
    assert all(1.7 < r < 2.4 for r in ratios), (errors, ratios)


def test_predict_matches_formula():
    """predict implements the variable-step formulas of MODEL.md §9 (hand evaluation, r != 1)."""
    X, V = np.array([0.3, -1.0]), np.array([2.0, 0.5])
    A, Ap = np.array([-4.0, 1.5]), np.array([-3.0, 2.5])
    dt, r, psi, phi = 0.01, 1.7, 0.5, 0.45
    Xo, Vo = np.empty(2), np.empty(2)
    predict(X, V, A, Ap, dt, r, psi, phi, Xo, Vo)
    X_hand = X + V * dt + (0.5 + psi * r) * A * dt**2 - psi * r * Ap * dt**2
    V_hand = V + (1 + phi * r) * A * dt - phi * r * Ap * dt
    np.testing.assert_allclose(Xo, X_hand, rtol=1e-14)
    np.testing.assert_allclose(Vo, V_hand, rtol=1e-14)
    # r = 1 is Zhai's uniform scheme
    predict(X, V, A, Ap, dt, 1.0, 0.5, 0.5, Xo, Vo)
    np.testing.assert_allclose(Xo, X + V * dt + A * dt**2 - 0.5 * Ap * dt**2, rtol=1e-14)
    np.testing.assert_allclose(Vo, V + 1.5 * A * dt - 0.5 * Ap * dt, rtol=1e-14)


# ------------------------------------------------------------------------------------------- stability


@pytest.mark.parametrize("w", [1.0, 7.5, 1234.0])
def test_undamped_stability_limit_is_two_over_omega(w):
    """stability_limit(w) = 2 / w for psi = phi = 1/2 without damping (MODEL.md §9)."""
    assert stability_limit(w) * w == pytest.approx(2.0, rel=1e-6)


def test_damped_stability_limit():
    """With 5 % damping the limit drops to about 1.8 / w (between 1.7 and 1.95) and falls as damping grows."""
    w = 10.0
    lim5 = stability_limit(w, 0.05) * w
    assert 1.7 < lim5 < 1.95
    limits = [stability_limit(w, z) * w for z in (0.0, 0.01, 0.02, 0.05, 0.1)]
    assert all(a > b for a, b in zip(limits[:-1], limits[1:], strict=True)), limits


@pytest.mark.parametrize("zeta", [0.0, 0.02, 0.05])
def test_amplification_below_and_above_limit(zeta):
    """The spectral radius is <= 1 for every w dt below the limit and > 1 just above it."""
    limit = stability_limit(1.0, zeta)
    for wdt in np.linspace(0.01, 0.995 * limit, 60):
        assert amplification(wdt, zeta) <= 1.0 + 1e-9
    for wdt in (1.005 * limit, 1.05 * limit, 1.5 * limit):
        assert amplification(wdt, zeta) > 1.0 + 1e-3


@pytest.mark.parametrize("wdt, zeta", [(2.1, 0.0), (2.02, 0.0), (1.0, 0.05), (1.5, 0.02), (1.9, 0.05)])
def test_amplification_equals_measured_growth(wdt, zeta):
    """amplification() equals the per-step growth (or decay) of an actual integrate() run."""
    w = 3.0
    dt = wdt / w
    with np.errstate(over="ignore", invalid="ignore"):
        t, x, v = integrate(oscillator(w, zeta), 1.0, 0.0, 400 * dt, dt)
    size = np.hypot(x[:, 0], v[:, 0] / w)
    measured = (np.max(size[350:400]) / np.max(size[100:150])) ** (1.0 / 250.0)
    assert measured == pytest.approx(amplification(wdt, zeta), rel=2e-3)


@pytest.mark.parametrize("zeta", [0.0, 0.05])
def test_run_blows_up_just_above_limit_and_not_below(zeta):
    """10,000 steps at 0.99 x the limit stay bounded (no growth); at 1.01 x the limit the run blows up."""
    w = 3.0
    limit = stability_limit(w, zeta)
    assert limit == pytest.approx((2.0 if zeta == 0 else 1.80998) / w, rel=1e-4)
    n = 10_000
    dt = 0.99 * limit
    t, x, v = integrate(oscillator(w, zeta), 1.0, 0.0, n * dt, dt)
    size = np.hypot(x[:, 0], v[:, 0] / w)
    assert len(t) == n + 1 and np.all(np.isfinite(size))
    assert np.max(size[-1000:]) <= 1.0001 * np.max(size[:1000])
    assert np.max(np.abs(x)) <= 1.0 + 1e-9
    dt = 1.01 * limit
    with np.errstate(over="ignore", invalid="ignore"):
        t, x, v = integrate(oscillator(w, zeta), 1.0, 0.0, n * dt, dt)
    assert not np.all(np.isfinite(x)) or np.max(np.abs(x)) > 1e6


# ------------------------------------------------------------------------------- variable-step form

W_SPLIT = 2 * math.pi * 5.0  # 5 Hz oscillator, amplitude 1


def thresholds(x):
    """Two fake breakpoints at x = 0.3 and x = -0.55: four crossings per period."""
    return np.array([x[0] - 0.3, x[0] + 0.55])


def test_variable_step_second_order_with_splits():
    """With a split at every threshold crossing the scheme stays second order (error ~4x smaller per halving)."""
    w, t_end = W_SPLIT, 5.0
    xe, ve = exact_free(t_end, w, 0.0)
    errors, splits = [], []
    for dt in (0.004, 0.002, 0.001):
        t, x, v, n_split = run_counting(oscillator(w), 1.0, 0.0, t_end, dt, breakpoints=thresholds)
        errors.append(state_error(x[-1, 0], v[-1, 0], xe, ve, w))
        splits.append(n_split)
    ratios = [errors[0] / errors[1], errors[1] / errors[2]]
    assert all(3.0 < r < 5.5 for r in ratios), (errors, ratios)
    # 25 periods x 4 crossings; crossings within split_min of a step end are not split
    assert all(70 <= s <= 104 for s in splits), splits


def _restart_integrate(accel, x0, v0, t_end, dt, breakpoints, split_min=0.05):
    """Reference of what MODEL.md forbids: integrate's splitting, but restarting (psi = phi = 0) after a split."""
    x, v = np.array([x0], float), np.array([v0], float)
    a = accel(0.0, x, v)
    a_prev, dt_prev, t = a.copy(), dt, 0.0
    xn, vn = np.empty(1), np.empty(1)
    restart, n_split = False, 0
    for _ in range(int(round(t_end / dt))):
        remaining = dt
        while remaining > 0:
            h = remaining
            psi = 0.0 if restart else 0.5
            predict(x, v, a, a_prev, h, h / dt_prev, psi, psi, xn, vn)
            pairs = zip(breakpoints(x), breakpoints(xn), strict=True)
            alpha = min([crossing_fraction(p, q, 0.0) for p, q in pairs] + [1.0])
            restart = split_min * dt < alpha * h < h - split_min * dt
            if restart:
                h = alpha * h
                n_split += 1
                predict(x, v, a, a_prev, h, h / dt_prev, psi, psi, xn, vn)
            a_prev, a = a, accel(t + h, xn, vn)
            x, v = xn.copy(), vn.copy()
            dt_prev, t, remaining = h, t + h, remaining - h
            if remaining < 1e-12 * dt:
                remaining = 0.0
    return x[0], v[0], n_split


def test_thousands_of_splits_stable_no_restart_growth():
    """Over ~2000 splits the energy stays within 2 % of its start, while restarting after each split blows it up."""
    w, dt, t_end = W_SPLIT, 0.002, 120.0
    energy0 = 0.5 * w * w
    t, x, v, n_split = run_counting(oscillator(w), 1.0, 0.0, t_end, dt, breakpoints=thresholds)
    assert n_split >= 2000
    energy = 0.5 * v[:, 0] ** 2 + 0.5 * w * w * x[:, 0] ** 2
    assert abs(energy[-1] / energy0 - 1.0) < 0.02
    assert np.max(np.abs(energy / energy0 - 1.0)) < 0.03
    # the same run without any split keeps the energy too (the scheme's own energy oscillation, ~(w dt)^2)
    t, xu, vu = integrate(oscillator(w), 1.0, 0.0, t_end, dt)
    assert abs((0.5 * vu[-1, 0] ** 2 + 0.5 * w * w * xu[-1, 0] ** 2) / energy0 - 1.0) < 0.01
    # restarting with the one-step form after each split: det of the one-step map is 1 + (w dt)^2 / 2
    xr, vr, n_restart = _restart_integrate(oscillator(w), 1.0, 0.0, t_end, dt, thresholds)
    assert abs(n_restart - n_split) < 0.05 * n_split
    growth = (0.5 * vr**2 + 0.5 * w * w * xr**2) / energy0
    assert growth > 5.0
    assert growth < (1.0 + (w * dt) ** 2 / 2) ** n_restart  # at most the area growth of the restarts


# ---------------------------------------------------------------------- piecewise-linear impact oscillator

W1 = 2 * math.pi            # free oscillator, 1 Hz, unit mass
K1 = W1**2
K2 = 400.0 * K1             # contact spring engaging beyond the gap (like the retainer plate)
GAP = 0.5
WC = math.sqrt(K1 + K2)     # contact circular frequency, 125.7 rad/s
V0S = (5.6, 6.0, 6.4, 6.9)  # initial speeds from x = 0 (impact speed and crossing phase vary)
T_IMPACT = 2.2              # long enough for two or three impacts


def impact_accel(record):
    def accel(t, x, v):
        f = K2 * max(x[0] - GAP, 0.0)
        record.append((t, x[0], v[0], f))
        return np.array([-K1 * x[0] - f])
    return accel


def impact_exact(v0):
    """Exact peak displacement and contact impulse of each impact (energy 0.5 v0^2 is conserved)."""
    energy = 0.5 * v0**2
    a, b, c = 0.5 * (K1 + K2), -K2 * GAP, 0.5 * K2 * GAP**2 - energy
    peak = (-b + math.sqrt(b * b - 4 * a * c)) / (2 * a)
    x_eq = K2 * GAP / (K1 + K2)
    v_gap = math.sqrt(2 * energy - K1 * GAP**2)
    amp = math.hypot(GAP - x_eq, v_gap / WC)
    half = math.acos((GAP - x_eq) / amp) / WC           # half the contact time
    impulse = K2 * (2 * (x_eq - GAP) * half + 2 * amp * math.sin(WC * half) / WC)
    return peak, impulse


def impact_run(v0, dt, split, t_end=T_IMPACT):
    """Per-impact (peak, impulse) and the free-flight energy after the first impact.

    The peak is that of the contact oscillation through the state nearest the maximum (x_eq + amplitude),
    so that it measures the integrator's state and not the sampling; the impulse is the trapezoidal
    integral of the contact force over the integrator's own nodes (split points included).
    """
    record = []
    t, x, v = integrate(impact_accel(record), 0.0, v0, t_end, dt,
                        breakpoints=(lambda x: np.array([x[0] - GAP])) if split else None)
    tr, xr, vr, fr = (np.array(c) for c in zip(*record, strict=True))
    inside = fr > 0
    edges = np.flatnonzero(np.diff(inside.astype(np.int8)))
    x_eq = K2 * GAP / (K1 + K2)
    out = []
    n_complete = len(edges) // 2            # an impact still going on at t_end is left out
    for s, e in zip(edges[0:2 * n_complete:2], edges[1:2 * n_complete:2], strict=True):
        seg = slice(s, e + 2)               # last node before contact .. first node after it
        i = s + int(np.argmax(xr[seg]))
        peak = x_eq + math.hypot(xr[i] - x_eq, vr[i] / WC)
        out.append((peak, np.trapezoid(fr[seg], tr[seg])))
    k = int(round(0.5 / dt))                # t = 0.5 s: in free flight after the first impact
    energy = (0.5 * v[k, 0] ** 2 + 0.5 * K1 * x[k, 0] ** 2) / (0.5 * v0**2)
    return np.array(out), energy


@pytest.fixture(scope="module")
def impact_reference():
    """dt/20 runs (dt = 0.2 / WC, the 'moderate' step) with splitting, per initial speed."""
    dt_ref = 0.2 / WC / 20
    return {v0: impact_run(v0, dt_ref, True) for v0 in V0S}


def impact_errors(v0, dt, split, reference):
    ref, _ = reference[v0]
    got, energy = impact_run(v0, dt, split)
    assert len(got) == len(ref) >= 2
    rel = np.abs(got / ref - 1.0)
    return rel[:, 0].mean(), rel[:, 1].mean(), abs(energy - 1.0)


def test_impact_reference_matches_exact(impact_reference):
    """The dt/20 reference agrees with the exact piecewise-sinusoidal peak and impulse to 1e-4."""
    for v0, (ref, energy) in impact_reference.items():
        peak, impulse = impact_exact(v0)
        np.testing.assert_allclose(ref[:, 0], peak, rtol=1e-4)
        np.testing.assert_allclose(ref[:, 1], impulse, rtol=1e-4)
        assert abs(energy - 1.0) < 1e-4


@pytest.mark.parametrize("split", [False, True])
def test_impact_converges_to_reference(split, impact_reference):
    """With or without splitting, peak and impulse errors against the reference fall >= 2.5x per halving of dt."""
    table = []
    for omega_dt in (0.4, 0.2, 0.1):
        errs = np.array([impact_errors(v0, omega_dt / WC, split, impact_reference) for v0 in V0S])
        table.append(errs.mean(axis=0))
    table = np.array(table)  # rows: dt; columns: peak, impulse, rebound energy
    ratios = table[:-1, :2] / table[1:, :2]
    assert np.all(ratios > 2.5), (table, ratios)
    assert table[-1, 0] < 1e-3 and table[-1, 1] < 5e-3


@pytest.mark.parametrize("omega_dt", [0.4, 0.2])
def test_splitting_moves_impact_toward_reference(omega_dt, impact_reference):
    """At a moderate dt, splitting at the contact breakpoint brings impulse and rebound energy closer to dt/20."""
    dt = omega_dt / WC
    plain = np.array([impact_errors(v0, dt, False, impact_reference) for v0 in V0S]).mean(axis=0)
    split = np.array([impact_errors(v0, dt, True, impact_reference) for v0 in V0S]).mean(axis=0)
    assert split[1] < 0.5 * plain[1], (plain, split)   # contact impulse
    assert split[2] < plain[2], (plain, split)         # energy after the impact


def test_impact_splits_happen():
    """The impact run really splits: two splits (entry and exit) per impact at a moderate dt."""
    record = []
    counted = Counting(impact_accel(record))
    dt = 0.2 / WC
    t, x, v = integrate(counted, 0.0, 6.0, T_IMPACT, dt, breakpoints=lambda x: np.array([x[0] - GAP]))
    splits = counted.calls - 1 - (len(t) - 1)
    impacts, _ = impact_run(6.0, dt, True)
    assert 1.5 * len(impacts) <= splits <= 2 * len(impacts)


# --------------------------------------------------------------------------------------- crossing_fraction


@pytest.mark.parametrize(
    "g_old, g_new, threshold, expected",
    [
        (0.2, -0.3, 0.0, 0.4),          # downward through 0
        (-1.0, 3.0, 0.0, 0.25),         # upward through 0
        (0.5, 1.5, 1.0, 0.5),           # non-zero threshold
        (4.0, 1.0, 3.4, 0.2),           # downward through 3.4
        (-0.0033, -0.0030, -0.0032, 1.0 / 3.0),
        (0.1, 0.3, 0.0, 1.0),           # no crossing, positive side
        (-0.1, -0.3, 0.0, 1.0),         # no crossing, negative side
        (0.1, 0.0, 0.0, 1.0),           # lands exactly on the threshold: no split
        (0.0, 0.2, 0.0, 1.0),           # starts exactly on it
    ],
)
def test_crossing_fraction(g_old, g_new, threshold, expected):
    """crossing_fraction gives the linear-interpolation fraction, and 1 without a crossing."""
    alpha = crossing_fraction(g_old, g_new, threshold)
    assert alpha == pytest.approx(expected, rel=1e-12)
    if expected < 1.0:
        assert g_old + alpha * (g_new - g_old) == pytest.approx(threshold, abs=1e-15)


def test_split_patterns_leave_modes_neutral_with_one_over_r_weights():
    """Worst-case periodic splits: the 1/r weights keep every mode neutral up to w dt ~ 1; MODEL.md's r weights grow it.

    This is why the default variable-step weights are 1/r and why, with
    splitting on, the stability bound is split_stability_limit (~1/w) rather than 2/w.
    """
    from elevator_sway.zhai import split_pattern_growth, split_stability_limit

    alphas = np.linspace(0.05, 0.95, 19)
    for wdt in (0.1, 0.3, 0.6, 0.9):
        worst_inv = max(split_pattern_growth(wdt, a, k, ratio_power=-1.0) for a in alphas for k in (0, 1, 2, 3, 5))
        worst_r = max(split_pattern_growth(wdt, a, k, ratio_power=1.0) for a in alphas for k in (0, 1, 2, 3, 5))
        assert worst_inv < 1.005, (wdt, worst_inv)
        assert worst_r > 1.0 + 0.005 * wdt, (wdt, worst_r)  # grows at every w dt
    assert 0.9 < split_stability_limit(1.0) <= 1.0
    assert split_stability_limit(1.0, ratio_power=1.0) < 0.5
    # at 1.8 (0.9 x the uniform limit) a split pattern pumps a mode by > 10 % per step even with 1/r
    assert max(split_pattern_growth(1.8, a, k) for a in alphas for k in (0, 1, 2, 3, 5)) > 1.1


def test_tabulated_split_limits_match_the_scan():
    """The w dt limits kept in zhai.SPLIT_LIMITS (to start fast) are what the pattern scan computes."""
    from elevator_sway.zhai import SPLIT_LIMITS, _split_limit_scan

    for (psi, phi, power), value in SPLIT_LIMITS.items():
        assert _split_limit_scan(psi, phi, power) == pytest.approx(value, abs=1e-9)


def test_a_step_is_split_at_most_max_splits_times():
    """The split loop caps the splits of one step (the rule of the compiled solver, zhai.accept_split): with
    breakpoints every 20 mm and a step that travels up to 0.2 m, a step would split some ten times; it
    splits MAX_SPLITS times and takes the rest whole."""
    dt, times = 0.2, []

    def accel(t, x, v):
        times.append(t)
        return -x

    thresholds = np.linspace(-1.0, 1.0, 101)
    t, x, v = integrate(accel, 1.0, 0.0, 20 * dt, dt, breakpoints=lambda x: x[0] - thresholds)
    per_step = np.bincount(np.minimum(np.ceil(np.array(times[1:]) / dt - 1e-9).astype(int) - 1, len(t) - 2))
    assert per_step.max() == MAX_SPLITS + 1 and per_step.sum() == len(times) - 1
    assert per_step.min() >= 1
    # the capped run still follows the oscillator (second order between the breakpoints)
    assert abs(x[-1, 0] - math.cos(t[-1])) < 5e-2
