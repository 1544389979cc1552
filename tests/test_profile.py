"""Seven-stage operating profile (MODEL.md §8) against hand formulas, calculus identities and refusals."""
from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid

from elevator_sway.profile import A_MAX_LIMIT, TABLE2, Profile, ProfileError, stage_times

L_TOTAL = 150.0
L_BOTTOM, L_TOP = 167.4, 17.4  # rope lengths at landings 1 and 51 (MODEL.md §1)

# Hand-computed (t_j, t_a, t_v) for Table 2, to 1e-6 s.
HAND_STAGES = {
    1: (0.333333, 1.333333, 148.0),
    2: (0.142857, 2.714286, 72.0),
    3: (1.25, 2.5, 45.0),
    4: (1.055556, 3.388889, 32.0),
    5: (1.0, 4.0, 24.0),
    6: (0.545455, 4.909091, 19.0),
    7: (0.738095, 5.095238, 14.857143),
    8: (1.096154, 5.057692, 11.5),
    9: (0.904762, 5.523810, 9.333333),
    10: (0.333333, 6.333333, 8.0),
}


def exact_stages(v, a, t_total, l_total=L_TOTAL):
    """Closed forms in exact rationals: t_j = T - l/v - v/a, t_a = 2v/a + l/v - T, t_v = 2l/v - T."""
    v, a, T, l = (Fraction(x).limit_denominator(10**6) for x in (v, a, t_total, l_total))
    return T - l / v - v / a, 2 * v / a + l / v - T, 2 * l / v - T


def test_table2_matches_paper():
    """TABLE2 holds the ten (v_max, a_max, t_total) cases of MODEL.md §8."""
    paper = {1: (1.0, 0.6, 152.0), 2: (2.0, 0.7, 78.0), 3: (3.0, 0.8, 55.0), 4: (4.0, 0.9, 43.0),
             5: (5.0, 1.0, 36.0), 6: (6.0, 1.1, 31.0), 7: (7.0, 1.2, 28.0), 8: (8.0, 1.3, 26.0),
             9: (9.0, 1.4, 24.0), 10: (10.0, 1.5, 22.0)}
    assert TABLE2 == paper
    assert sorted(TABLE2) == list(range(1, 11))
    assert A_MAX_LIMIT == 1.5


@pytest.mark.parametrize("case", sorted(HAND_STAGES))
def test_stage_times_table2(case):
    """stage_times of every Table 2 case equals the hand formulas and satisfies the three defining equations."""
    v, a, t_total = TABLE2[case]
    st = stage_times(L_TOTAL, t_total, v, a)
    tj, ta, tv = exact_stages(v, a, t_total)
    assert (st.t_j, st.t_a, st.t_v) == pytest.approx((float(tj), float(ta), float(tv)), abs=1e-9)
    assert (st.t_j, st.t_a, st.t_v) == pytest.approx(HAND_STAGES[case], abs=1e-6)
    assert min(st.t_j, st.t_a, st.t_v) >= 0
    assert 4 * st.t_j + 2 * st.t_a + st.t_v == pytest.approx(t_total, rel=1e-12)
    assert st.t_total == pytest.approx(t_total, rel=1e-12)
    assert a * (st.t_j + st.t_a) == pytest.approx(v, rel=1e-12)
    assert v * (2 * st.t_j + st.t_a + st.t_v) == pytest.approx(L_TOTAL, rel=1e-12)


def test_case5_exact():
    """Case 5 (5 m/s, 1 m/s2, 36 s) gives t_j = 1, t_a = 4, t_v = 24 s (MODEL.md §8)."""
    st = stage_times(150.0, 36.0, 5.0, 1.0)
    assert st.t_j == pytest.approx(1.0, abs=1e-12)
    assert st.t_a == pytest.approx(4.0, abs=1e-12)
    assert st.t_v == pytest.approx(24.0, abs=1e-12)


def _profile(case, direction, t_start=2.0):
    v, a, t_total = TABLE2[case]
    l_start = L_BOTTOM if direction == "up" else L_TOP
    return Profile(l_start, L_TOTAL, t_total, v, a, direction=direction, t_start=t_start)


def _boundaries(prof):
    st = prof.times
    durations = [st.t_j, st.t_a, st.t_j, st.t_v, st.t_j, st.t_a, st.t_j]
    return prof.t_start + np.concatenate([[0.0], np.cumsum(durations)])


CASES_DIRS = [(c, d) for c in sorted(TABLE2) for d in ("up", "down")]


@pytest.mark.parametrize("case, direction", CASES_DIRS)
def test_profile_endpoints_extrema_and_rest(case, direction):
    """l goes from l_start to l_start -/+ 150 m, max|v| = v_max, max|a| = a_max, v < 0 going up, rest outside."""
    prof = _profile(case, direction)
    v_max, a_max, t_total = TABLE2[case]
    sign = -1.0 if direction == "up" else 1.0
    l_start = L_BOTTOM if direction == "up" else L_TOP
    l_end = l_start + sign * L_TOTAL
    assert prof.l_end == pytest.approx(L_TOP if direction == "up" else L_BOTTOM, abs=1e-12)
    assert prof.t_end == pytest.approx(prof.t_start + t_total)

    t = np.linspace(prof.t_start, prof.t_end, 200001)
    l, v, a, j = prof.evaluate(t)
    assert l[0] == pytest.approx(l_start, abs=1e-12)
    assert l[-1] == pytest.approx(l_end, abs=1e-9)
    # just before the end the stage-accumulated polynomial (not the exact-rest override) must arrive too
    l_near = prof.evaluate(prof.t_end - 1e-7)[0][0]
    assert l_near == pytest.approx(l_end, abs=1e-6)
    assert np.max(np.abs(v)) == pytest.approx(v_max, rel=1e-9)
    assert np.max(np.abs(a)) == pytest.approx(a_max, rel=1e-9)
    inner = (t > prof.t_start + 1e-3) & (t < prof.t_end - 1e-3)
    assert np.all(sign * v[inner] > 0)
    assert np.all(np.diff(sign * l) >= -1e-12)  # monotone travel

    before = np.linspace(0.0, prof.t_start, 50)
    after = np.linspace(prof.t_end, prof.t_end + 20.0, 50)
    for times, l_rest in ((before, l_start), (after, l_end)):
        lr, vr, ar, jr = prof.evaluate(times)
        np.testing.assert_allclose(lr, l_rest, atol=1e-9)
        assert np.all(vr == 0.0) and np.all(ar == 0.0) and np.all(jr == 0.0)


@pytest.mark.parametrize("case, direction", CASES_DIRS)
def test_profile_calculus(case, direction):
    """v = dl/dt, a = dv/dt, jerk = da/dt: cumulative trapezoids and central differences reproduce them."""
    prof = _profile(case, direction, t_start=0.5)
    h = 1e-3
    t = np.arange(0.0, prof.t_end + 1.0, h)
    l, v, a, j = prof.evaluate(t)
    # integration: the trapezoid error over any interval is about h^2/12 [f'] (Euler-Maclaurin), so at most
    # h^2/6 max|f'|: a_max for v, 1.5 a_max / t_j for a; the jerk's derivative (6 a_max / t_j^2 at most) jumps
    # at the 8 smoothstep-stage ends, each kink costing up to h^2 |jump| / 8 more: allow 1.5 h^2 max|snap|
    v_max, a_max, _ = TABLE2[case]
    tj = prof.times.t_j
    np.testing.assert_allclose(l[0] + cumulative_trapezoid(v, t, initial=0.0), l, rtol=0, atol=1e-6)
    np.testing.assert_allclose(v[0] + cumulative_trapezoid(a, t, initial=0.0), v, rtol=0,
                               atol=h**2 / 6 * 1.5 * a_max / tj + 1e-9)
    np.testing.assert_allclose(a[0] + cumulative_trapezoid(j, t, initial=0.0), a, rtol=0,
                               atol=1.5 * h**2 * 6 * a_max / tj**2 + 1e-9)
    # differentiation at scattered times (central differences, step 1e-5 s)
    rng = np.random.default_rng(case)
    ts = rng.uniform(prof.t_start, prof.t_end, 400)
    ts = np.concatenate([ts, _boundaries(prof)[1:-1]])
    dh = 1e-5
    lp, vp, ap, _ = prof.evaluate(ts + dh)
    lm, vm, am, _ = prof.evaluate(ts - dh)
    _, v0, a0, j0 = prof.evaluate(ts)
    np.testing.assert_allclose((lp - lm) / (2 * dh), v0, rtol=0, atol=1e-6)
    np.testing.assert_allclose((vp - vm) / (2 * dh), a0, rtol=0, atol=1e-6)
    np.testing.assert_allclose((ap - am) / (2 * dh), j0, rtol=0, atol=2e-3)


@pytest.mark.parametrize("case, direction", CASES_DIRS)
def test_profile_continuity_at_stage_boundaries(case, direction):
    """l, v, a and jerk are continuous at every stage boundary: jumps over +-eps shrink like eps."""
    prof = _profile(case, direction)
    v_max, a_max, _ = TABLE2[case]
    tj = prof.times.t_j
    # bounds on the next derivative of each quantity: |v| <= v_max, |a| <= a_max,
    # |jerk| <= 1.5 a_max / t_j (smoothstep), |snap| <= 6 a_max / t_j^2
    next_bound = np.array([v_max, a_max, 1.5 * a_max / tj, 6 * a_max / tj**2])
    for b in _boundaries(prof):
        for eps in (1e-3, 1e-5, 1e-7):
            left = np.array(prof.evaluate(b - eps)).ravel()
            right = np.array(prof.evaluate(b + eps)).ravel()
            jump = np.abs(right - left)
            assert np.all(jump <= 2 * eps * next_bound * 1.001 + np.array([1e-12, 1e-12, 1e-12, 1e-9])), (b, eps, jump)


def test_profile_stage_shapes_case5():
    """Case 5 by hand: a = a_max/2 half-way through stage 1, a = a_max in stage 2, v = v_max and a = 0 cruising."""
    prof = Profile(L_TOP, 150.0, 36.0, 5.0, 1.0, direction="down", t_start=0.0)
    l, v, a, j = prof.evaluate(np.array([0.5, 1.0, 3.0, 5.0, 6.0, 18.0, 30.0, 31.0, 33.0, 35.0, 35.5]))
    assert a == pytest.approx([0.5, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0, -1.0, -1.0, -1.0, -0.5], abs=1e-12)
    # v after stage 1 = a_max t_j / 2 = 0.5 m/s; after stage 2 = 4.5 m/s; cruise 5 m/s
    assert v[1] == pytest.approx(0.5, abs=1e-12)
    assert v[3] == pytest.approx(4.5, abs=1e-12)
    assert v[5] == pytest.approx(5.0, abs=1e-12)
    # jerk peaks at 1.5 a_max / t_j mid-stage 1, vanishes in the constant stages
    assert j[0] == pytest.approx(1.5, abs=1e-12)
    assert j[2] == 0.0 and j[5] == 0.0
    # distance after the acceleration phase (stages 1-3, 6 s): v_max (2 t_j + t_a) / 2 = 15 m
    assert l[4] - L_TOP == pytest.approx(15.0, abs=1e-12)
    # distance after stage 1: a_max * t_j^2 * (1/4 - 1/10) = 0.15 m (double integral of the smoothstep)
    assert prof.evaluate(1.0)[0][0] - L_TOP == pytest.approx(0.15, abs=1e-12)


# ------------------------------------------------------------------------------------------- refusals


@pytest.mark.parametrize(
    "args, names",
    [
        ((150.0, 30.0, 5.0, 1.0), ("t_j", "t_total")),   # too short: t_j = 30 - 30 - 5 < 0
        ((150.0, 50.0, 5.0, 1.0), ("t_a", "t_total")),   # too long: t_a = 10 + 30 - 50 < 0
        ((20.0, 10.0, 5.0, 1.0), ("t_v", "l_total")),    # too short a run for v_max: t_v = 8 - 10 < 0
        ((150.0, 36.0, 5.0, 1.6), ("a_max",)),           # beyond 1.5 m/s2
        ((0.0, 36.0, 5.0, 1.0), ("l_total",)),
        ((-150.0, 36.0, 5.0, 1.0), ("l_total",)),
        ((150.0, 0.0, 5.0, 1.0), ("t_total",)),
        ((150.0, -36.0, 5.0, 1.0), ("t_total",)),
        ((150.0, 36.0, 0.0, 1.0), ("v_max",)),
        ((150.0, 36.0, -5.0, 1.0), ("v_max",)),
        ((150.0, 36.0, 5.0, 0.0), ("a_max",)),
        ((150.0, 36.0, 5.0, -1.0), ("a_max",)),
        ((math.nan, 36.0, 5.0, 1.0), ("l_total",)),
        ((150.0, math.nan, 5.0, 1.0), ("t_total",)),
        ((150.0, 36.0, math.nan, 1.0), ("v_max",)),
        ((150.0, 36.0, 5.0, math.nan), ("a_max",)),
        ((150.0, math.inf, 5.0, 1.0), ("t_total",)),
    ],
)
def test_refuses_impossible_profiles(args, names):
    """Impossible or invalid (l_total, t_total, v_max, a_max) raise ProfileError naming the quantity."""
    for build in (lambda: stage_times(*args), lambda: Profile(167.4, *args, direction="up")):
        with pytest.raises(ProfileError) as err:
            build()
        for name in names:
            assert name in str(err.value)


def test_accepts_limits():
    """a_max = 1.5 m/s2 exactly is allowed, and a profile with t_j = 0 (t_total at its lower end) is accepted."""
    assert stage_times(150.0, 22.0, 10.0, 1.5).t_a > 0
    st = stage_times(150.0, 35.0, 5.0, 1.0)  # t_j = 35 - 30 - 5 = 0
    assert st.t_j == pytest.approx(0.0, abs=1e-12) and st.t_a == pytest.approx(5.0) and st.t_v == pytest.approx(25.0)


@pytest.mark.parametrize("direction", ["sideways", "UP", "", None])
def test_refuses_bad_direction(direction):
    """A direction other than 'up'/'down' raises ProfileError naming direction."""
    with pytest.raises(ProfileError, match="direction"):
        Profile(167.4, 150.0, 36.0, 5.0, 1.0, direction=direction)


@pytest.mark.parametrize("t_start", [-1.0, -1e-9, math.nan, math.inf])
def test_refuses_bad_t_start(t_start):
    """A negative or non-finite t_start raises ProfileError naming t_start."""
    with pytest.raises(ProfileError, match="t_start"):
        Profile(167.4, 150.0, 36.0, 5.0, 1.0, direction="up", t_start=t_start)


def _python_table(l_start, l_total, t_total, v_max, a_max, direction, t_start):
    """The profile table as the Python class built it before the construction was compiled: the stage times in
    Python floats, the stage starts by np.cumsum, each stage's start state by stepping stage_kinematics's Python
    body (``py_func``) through the stages before it."""
    from elevator_sway.profile import stage_kinematics

    t_j = t_total - l_total / v_max - v_max / a_max
    t_a = v_max / a_max - t_j
    t_v = t_total - 4 * t_j - 2 * t_a
    tj, ta, tv = max(t_j, 0.0), max(t_a, 0.0), max(t_v, 0.0)
    durations = np.array([tj, ta, tj, tv, tj, ta, tj])
    starts = np.concatenate([[0.0], np.cumsum(durations)[:-1]])
    states = [(0.0, 0.0)]
    for k in range(6):
        s, v, _, _ = stage_kinematics.py_func(k, float(durations[k]), states[-1][0], states[-1][1], a_max,
                                               float(durations[k]))
        states.append((s, v))
    sign = -1.0 if direction == "up" else 1.0
    return np.concatenate([[l_start, sign, a_max, t_start, t_total, l_total], starts, durations,
                           [s for s, _ in states], [v for _, v in states]])


def test_compiled_construction_equals_the_python_one_bit_for_bit():
    """Profile.table comes from the compiled profile_fill (shared with the drive's planning and the native FMU):
    bit-identical to the construction in Python (_python_table) over the Table 2 cases and 400 seeded random runs
    across the whole feasible band of run times, both directions."""
    rng = np.random.default_rng(16)
    runs = [(L_BOTTOM, L_TOTAL, t, v, a, d, 5.0) for v, a, t in TABLE2.values() for d in ("up", "down")]
    while len(runs) < 400:
        l_total, v, a = rng.uniform(0.01, 300.0), rng.uniform(0.1, 10.0), rng.uniform(0.05, A_MAX_LIMIT)
        lo, hi = l_total / v + v / a, min(l_total / v + 2 * v / a, 2 * l_total / v)
        if hi > lo:
            runs.append((rng.uniform(0, 300.0), l_total, rng.uniform(lo, hi), v, a, ("up", "down")[len(runs) % 2],
                         rng.uniform(0.0, 20.0)))
    for run in runs:
        run = tuple(float(x) if not isinstance(x, str) else x for x in run)
        assert np.array_equal(Profile(*run).table, _python_table(*run)), run


def test_profile_fill_refuses_without_touching_the_table():
    """A run the compiled construction refuses returns its code and leaves the table as it was (the drive keeps
    its run when a re-plan cannot be constructed); the codes name the checks in order."""
    from elevator_sway.profile import PE_DIRECTION, PE_T_J, PE_T_START, PE_V_MAX, PROFILE_OK, profile_fill

    table = Profile(L_BOTTOM, L_TOTAL, 36.0, 5.0, 1.0, "up", 5.0).table
    before = table.copy()
    for args, code in (((L_BOTTOM, L_TOTAL, 10.0, 5.0, 1.0, 0.0, 5.0), PE_DIRECTION),
                       ((L_BOTTOM, L_TOTAL, 10.0, 5.0, 1.0, -1.0, -5.0), PE_T_START),
                       ((L_BOTTOM, L_TOTAL, 10.0, math.inf, 1.0, -1.0, 5.0), PE_V_MAX),
                       ((L_BOTTOM, L_TOTAL, 10.0, 5.0, 1.0, -1.0, 5.0), PE_T_J)):
        assert profile_fill(table, *args) == code
        assert np.array_equal(table, before)
    assert profile_fill(table, L_BOTTOM, 100.0, 30.0, 5.0, 1.0, 1.0, 0.0) == PROFILE_OK
    assert np.array_equal(table, Profile(L_BOTTOM, 100.0, 30.0, 5.0, 1.0, "down", 0.0).table)
