"""Tests of the traction rope (MODEL.md §3): rope.py.

Every check is against something independent of the code under test: the
original PDE differentiated by sympy, the continuous equation evaluated on a
manufactured solution, an exact Bessel solution and its WKB / uniform-string
limits, and closed-form formulas written out here.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp
from numpy.testing import assert_allclose
from scipy import integrate

from elevator_sway import rope
from elevator_sway.parameters import Parameters

M_CAR = 3000.0
RHO = 4 * 1.005
G = 9.81
C_ROPE = 0.13
LANDING_LENGTHS = (167.4, 86.4, 5.4)  # bottom, middle, top landing (MODEL.md §1)


# ---------------------------------------------------------------- manufactured solution
def _manufactured():
    """Sympy l(t), q(xi, t) and the numeric callables of q and its derivatives."""
    xi, t = sp.symbols("xi t", real=True)
    l_expr = 100 + 20 * sp.sin(sp.Rational(3, 10) * t)
    q_expr = sp.sin(sp.pi * xi) * sp.cos(sp.Rational(13, 10) * t) + xi**2 * t + sp.Rational(1, 5) * xi**3 * sp.sin(t)
    return xi, t, l_expr, q_expr


def _q_derivatives(xi, t, q_expr):
    """Numeric q, q_t, q_xi, q_xixi, q_xit, q_tt as functions of (xi, t)."""
    exprs = {
        "q": q_expr,
        "q_t": sp.diff(q_expr, t),
        "q_xi": sp.diff(q_expr, xi),
        "q_xixi": sp.diff(q_expr, xi, 2),
        "q_xit": sp.diff(q_expr, xi, t),
        "q_tt": sp.diff(q_expr, t, 2),
    }
    return {k: sp.lambdify((xi, t), e, "numpy") for k, e in exprs.items()}


def _continuous_qtt(d, xi_val, t_val, l, v, a, c):
    """q_tt from the transformed equation (coefficients from rope.transformed_coefficients)."""
    C = rope.transformed_coefficients(xi_val, l, v, a, M_CAR, RHO, G, c)
    return (C["C_xixi"] * d["q_xixi"](xi_val, t_val) + C["C_xi"] * d["q_xi"](xi_val, t_val)
            + C["C_xit"] * d["q_xit"](xi_val, t_val) + C["C_t"] * d["q_t"](xi_val, t_val))


# ---------------------------------------------------------------- 1. transformed equation == original PDE
def test_rope_transformed_equation_equals_original_pde():
    """The xi = x / l transformation of the moving-string PDE is exact (sympy, manufactured l(t), q(xi, t))."""
    xi, t, l_expr, q_expr = _manufactured()
    x = sp.symbols("x", real=True)
    rho, m, g, c = sp.Float(RHO), sp.Float(M_CAR), sp.Float(G), sp.Float(C_ROPE)
    v_expr = sp.diff(l_expr, t)
    a_expr = sp.diff(l_expr, t, 2)
    u = q_expr.subs(xi, x / l_expr)
    T = (m + rho * (l_expr - x)) * (g - a_expr)
    residual = (rho * (sp.diff(u, t, 2) + 2 * v_expr * sp.diff(u, x, t) + v_expr**2 * sp.diff(u, x, 2)
                       + a_expr * sp.diff(u, x))
                - sp.diff(T * sp.diff(u, x), x) + c * (sp.diff(u, t) + v_expr * sp.diff(u, x)))
    residual_f = sp.lambdify((x, t), residual, "numpy")
    l_f, v_f, a_f = (sp.lambdify(t, e, "numpy") for e in (l_expr, v_expr, a_expr))
    d = _q_derivatives(xi, t, q_expr)

    for xi_val, t_val in [(0.1, 0.3), (0.37, 1.7), (0.5, 4.2), (0.83, 7.9), (0.97, 11.3), (0.0, 2.0), (1.0, 5.5)]:
        l, v, a = float(l_f(t_val)), float(v_f(t_val)), float(a_f(t_val))
        original = float(residual_f(xi_val * l, t_val))
        C = rope.transformed_coefficients(xi_val, l, v, a, M_CAR, RHO, G, C_ROPE)
        terms = {"C_xixi": C["C_xixi"] * d["q_xixi"](xi_val, t_val), "C_xi": C["C_xi"] * d["q_xi"](xi_val, t_val),
                 "C_xit": C["C_xit"] * d["q_xit"](xi_val, t_val), "C_t": C["C_t"] * d["q_t"](xi_val, t_val)}
        transformed = RHO * (d["q_tt"](xi_val, t_val) - sum(float(v_) for v_ in terms.values()))
        scale = RHO * (abs(d["q_tt"](xi_val, t_val)) + sum(abs(float(v_)) for v_ in terms.values()))
        assert abs(original - transformed) <= 1e-9 * scale, (xi_val, t_val, original, transformed)
        # inside the rope the manufactured solution exercises every coefficient, so a wrong one would show
        # (at the ends (1 - xi) = 0 or q_t = 0 switch some terms off)
        if 0.0 < xi_val < 1.0:
            for name, term in terms.items():
                assert RHO * abs(float(term)) > 1e-4 * scale, (name, xi_val, t_val)


# ---------------------------------------------------------------- 2. discrete operator -> continuous equation
def _discrete_error(N, t_val, l, v, a, c, d):
    xi_nodes = np.arange(1, N) / N
    X = d["q"](xi_nodes, t_val) * np.ones(N - 1)
    V = d["q_t"](xi_nodes, t_val) * np.ones(N - 1)
    out = np.full(N + 3, np.nan)  # longer than needed: only out[0 : N-1] may be written
    rope.rope_accelerations(X, V, N, float(d["q"](0.0, t_val)), float(d["q_t"](0.0, t_val)),
                            float(d["q"](1.0, t_val)), float(d["q_t"](1.0, t_val)), l, v, a, RHO, M_CAR, G, c, out)
    assert np.all(np.isnan(out[N - 1:])), "rope_accelerations wrote beyond out[N-2]"
    exact = _continuous_qtt(d, xi_nodes, t_val, l, v, a, c)
    return np.max(np.abs(out[:N - 1] - exact)) / np.max(np.abs(exact))


def test_rope_accelerations_converge_second_order_to_continuous_equation():
    """rope_accelerations at interior nodes -> the continuous q_tt at O(h^2) (error ratio ~4 when N doubles)."""
    xi, t, _, q_expr = _manufactured()
    d = _q_derivatives(xi, t, q_expr)
    t_val = 2.3
    for l, v, a in [(100.0, 5.0, 1.2), (20.0, -4.0, -0.9), (160.0, 0.0, 0.0)]:
        errors = [_discrete_error(N, t_val, l, v, a, C_ROPE, d) for N in (50, 100, 200)]
        ratios = [errors[0] / errors[1], errors[1] / errors[2]]
        assert errors[1] < 1e-3, (l, v, a, errors)
        assert_allclose(ratios, 4.0, rtol=0.1, err_msg=f"l={l} v={v} a={a} errors={errors}")


# ---------------------------------------------------------------- 3. natural frequencies of the parked rope
def _rope_jacobian(N, l, m_car=M_CAR):
    """d(accelerations)/dq of the interior nodes, v = a = 0, no damping, both ends clamped (column by column)."""
    A = np.empty((N - 1, N - 1))
    X, V, out = np.zeros(N - 1), np.zeros(N - 1), np.empty(N - 1)
    for j in range(N - 1):
        X[:] = 0.0
        X[j] = 1.0
        rope.rope_accelerations(X, V, N, 0.0, 0.0, 0.0, 0.0, l, 0.0, 0.0, RHO, m_car, G, 0.0, out)
        A[:, j] = out
    return A


def _discrete_frequencies(N, l, n=3):
    A = _rope_jacobian(N, l)
    # a parked rope is a conservative chain of links: its stiffness is symmetric (rope.py docstring)
    assert_allclose(A, A.T, rtol=0, atol=1e-12 * np.abs(A).max())
    eig = np.linalg.eigvalsh(0.5 * (A + A.T))
    assert np.all(eig < 0)
    return np.sort(np.sqrt(-eig))[:n] / (2 * math.pi)


@pytest.mark.parametrize("l", LANDING_LENGTHS)
def test_rope_discrete_frequencies_match_exact_bessel_solution(l):
    """The discrete rope's lowest 3 frequencies match the exact Bessel solution within 0.5 %, better as N grows."""
    exact = rope.string_frequencies(l, M_CAR, RHO, G, 3)
    errors = {N: np.abs(_discrete_frequencies(N, l) / exact - 1) for N in (50, 100, 200)}
    assert np.all(errors[100] < 5e-3), errors[100]
    assert np.all(errors[50] > errors[100]) and np.all(errors[100] > errors[200]), errors
    # second order in h for every mode
    assert_allclose(errors[50] / errors[100], 4.0, rtol=0.05)
    assert_allclose(errors[100] / errors[200], 4.0, rtol=0.05)


@pytest.mark.parametrize("l", LANDING_LENGTHS)
def test_rope_string_frequencies_match_wkb_estimate(l):
    """string_frequencies agrees with WKB f_k = k / (2 * integral dx / c(x)) for the near-uniform rope."""
    exact = rope.string_frequencies(l, M_CAR, RHO, G, 3)
    travel, _ = integrate.quad(lambda x: 1.0 / math.sqrt((M_CAR + RHO * (l - x)) * G / RHO), 0.0, l, epsabs=0,
                               epsrel=1e-12)
    wkb = np.arange(1, 4) / (2.0 * travel)
    assert_allclose(exact[0], wkb[0], rtol=2e-3)
    assert_allclose(exact, wkb, rtol=2e-3)
    assert np.all(np.diff(exact) > 0)


def test_rope_string_frequencies_uniform_string_limit():
    """For a very heavy car the rope is a uniform string, f_k = k / (2 l) sqrt(m g / rho), deviation ~ 1 / m."""
    l = 167.4
    deviations = []
    for m_car in (1e6, 1e7):
        exact = rope.string_frequencies(l, m_car, RHO, G, 3)
        uniform = np.arange(1, 4) / (2 * l) * math.sqrt(m_car * G / RHO)
        dev = np.abs(exact / uniform - 1)
        # the rope's own weight stiffens the string by about rho l / (4 m)
        assert np.all(dev < RHO * l / (2 * m_car)), (m_car, dev)
        deviations.append(dev)
    assert_allclose(deviations[0] / deviations[1], 10.0, rtol=0.05)


# ---------------------------------------------------------------- 4. rope force on the car
def test_rope_force_on_car_sign_and_magnitude():
    """A rope inclined so that q_N > q_{N-1} pulls the car toward -y with T_link * slope (mid-link tension)."""
    for N, l, a in [(100, 86.4, 0.0), (50, 167.4, 1.1), (200, 5.4, -0.8)]:
        h = 1.0 / N
        q_last, qN = 0.002, 0.012
        force = rope.rope_force_on_car(q_last, qN, N, l, a, RHO, M_CAR, G)
        slope = (qN - q_last) / (l * h)  # du/dx over the last link [-]
        x_mid = l * (1.0 - h / 2)  # mid-point of the last link, measured down from the sheave
        T_link = (M_CAR + RHO * (l - x_mid)) * (G - a)
        assert force < 0
        assert_allclose(force, -T_link * slope, rtol=1e-12)
        # MODEL.md §3's T(1) form differs by the half-link of rope weight, rho l h / (2 m_car) < 0.2 %
        assert_allclose(force, -M_CAR * (G - a) * slope, rtol=RHO * l * h / (2 * M_CAR) * 1.01)
        # reversed inclination: reversed pull
        assert_allclose(rope.rope_force_on_car(qN, q_last, N, l, a, RHO, M_CAR, G), -force, rtol=1e-14)


def test_rope_force_on_car_is_reaction_of_last_link_on_rope():
    """Newton's third law: the hitch pull on the car is minus the last link's pull on node N-1 (rho l h q_tt)."""
    N, l = 100, 86.4
    h = 1.0 / N
    dq = 1e-3
    out = np.empty(N - 1)
    rope.rope_accelerations(np.zeros(N - 1), np.zeros(N - 1), N, 0.0, 0.0, dq, 0.0, l, 0.0, 0.0, RHO, M_CAR, G,
                            0.0, out)
    force_on_last_node = RHO * l * h * out[N - 2]
    force_on_car = rope.rope_force_on_car(0.0, dq, N, l, 0.0, RHO, M_CAR, G)
    assert_allclose(force_on_car, -force_on_last_node, rtol=1e-10)
    assert np.all(out[:N - 2] == 0.0)


# ---------------------------------------------------------------- 5. critical speed and the rope-length guard
@pytest.mark.parametrize("l, a", [(167.4, 0.0), (86.4, 1.2), (5.4, -1.0)])
def test_rope_critical_speed(l, a):
    """critical_speed = sqrt((m + rho l)(g - a) / rho), where T - rho v^2 (1 - xi)^2 vanishes at the sheave."""
    vc = rope.critical_speed(l, a, M_CAR, RHO, G)
    assert_allclose(vc, math.sqrt((M_CAR + RHO * l) * (G - a) / RHO), rtol=1e-14)
    # at v = vc the xi_xi coefficient (T / (rho l^2) - v^2 (1 - xi)^2 / l^2) vanishes at xi = 0 and not before
    c_at = rope.transformed_coefficients(np.array([0.0, 0.5, 1.0]), l, vc, a, M_CAR, RHO, G, 0.0)["C_xixi"]
    scale = M_CAR * G / (RHO * l * l)
    assert abs(c_at[0]) < 1e-12 * scale
    assert np.all(c_at[1:] > 0)
    c_below = rope.transformed_coefficients(0.0, l, 0.99 * vc, a, M_CAR, RHO, G, 0.0)["C_xixi"]
    c_above = rope.transformed_coefficients(0.0, l, 1.01 * vc, a, M_CAR, RHO, G, 0.0)["C_xixi"]
    assert c_below > 0 > c_above


def test_rope_length_bounds_check():
    """rope_length_bounds_check accepts the hoistway [5.4, 167.4] m and names drive.l for anything else or NaN."""
    p = Parameters()
    lo, hi = p.rope_length_min, p.rope_length_max
    assert_allclose([lo, hi], [5.4, 167.4], rtol=1e-12)
    rope.rope_length_bounds_check(lo, p)
    rope.rope_length_bounds_check(hi, p)
    rope.rope_length_bounds_check(np.linspace(lo, hi, 7), p)
    for bad in (lo - 0.01, hi + 0.01, 0.0, -1.0, 1e3, math.nan, math.inf, [50.0, math.nan], [20.0, hi + 1.0]):
        with pytest.raises(ValueError, match=r"drive\.l"):
            rope.rope_length_bounds_check(bad, p)
