"""Admissible inputs (MODEL.md §3, §8): one compiled rule, and the one function that puts a broken rule into words.

The model takes an input vector (``INPUTS``, SI units ``INPUT_UNITS``) when

1. every input is finite;
2. the rope length lies in the hoistway [l_lo, l_hi] (top landing to bottom landing, 1e-9 m slack);
3. |a| < g (at a >= g the rope goes slack; beyond -g no elevator drive goes);
4. the rope is subcritical at the sheave, |v| < sqrt(T(0) / rho) with T(0) = (m_car + rho l)(g - a).

:func:`input_rule_broken` (one row) and :func:`first_broken_input` (a block of rows) are compiled, so the
solver, the FMU's compiled step and the linearisation judge by the same code; :func:`input_error` turns
their answer into an :class:`InputError` naming the input, its value and the allowed range.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["INPUTS", "N_INPUTS", "INPUT_UNITS", "InputError", "INPUT_OK", "INPUT_NOT_FINITE", "INPUT_OUTSIDE_HOISTWAY",
           "INPUT_ACCELERATION", "INPUT_CRITICAL_SPEED", "input_limits", "input_rule_broken", "first_broken_input",
           "input_error"]

INPUTS = ("building.y_roof", "building.v_roof", "drive.l", "drive.v", "drive.a", "actuator.F", "actuator.M")
N_INPUTS = len(INPUTS)
"""Length of an input vector (the inputs of every kernel, in the order of INPUTS)."""
INPUT_UNITS = ("m", "m/s", "m", "m/s", "m/s2", "N", "N.m")
_L, _V, _A = (INPUTS.index(name) for name in ("drive.l", "drive.v", "drive.a"))

INPUT_OK, INPUT_NOT_FINITE, INPUT_OUTSIDE_HOISTWAY, INPUT_ACCELERATION, INPUT_CRITICAL_SPEED = range(5)
"""Rule codes, in the order in which the rules are checked (0: all rules hold)."""
_N_RULES = 5


class InputError(ValueError):
    """An input signal (sway, drive, actuator) that the model cannot accept; names the input."""


def input_limits(params) -> tuple[float, float, float, float, float]:
    """The numbers the rule needs: l_lo [m], l_hi [m], g [m/s2], rho (the equivalent rope) [kg/m], m_car [kg]."""
    return params.rope_length_min, params.rope_length_max, params.g, params.rho, params.m_car


@njit(cache=True)
def _column_breaking(u, rule, l_lo, l_hi, g, rho, m_car):
    """The column of the inputs ``u`` (7,) that breaks ``rule``, or -1 if it holds."""
    if rule == INPUT_NOT_FINITE:
        for j in range(u.size):
            if not math.isfinite(u[j]):
                return j
        return -1
    if rule == INPUT_OUTSIDE_HOISTWAY:
        return -1 if l_lo - 1e-9 <= u[_L] <= l_hi + 1e-9 else _L
    if rule == INPUT_ACCELERATION:
        return -1 if abs(u[_A]) < g else _A
    # subcritical at the sheave (rope.critical_speed)
    return -1 if abs(u[_V]) < math.sqrt((m_car + rho * u[_L]) * (g - u[_A]) / rho) else _V


@njit(cache=True)
def input_rule_broken(u, l_lo, l_hi, g, rho, m_car):
    """(rule, column): the first rule the inputs ``u`` (7,) break and the input that breaks it, or
    (INPUT_OK, -1). Limits as :func:`input_limits` returns them."""
    for rule in range(1, _N_RULES):
        j = _column_breaking(u, rule, l_lo, l_hi, g, rho, m_car)
        if j >= 0:
            return rule, j
    return INPUT_OK, -1


@njit(cache=True)
def first_broken_input(inputs, l_lo, l_hi, g, rho, m_car):
    """(row, rule, column) for a block of inputs (n, 7): each rule is checked on every row before the next
    rule, so a non-finite value anywhere is named first. (-1, INPUT_OK, -1) if every row is admissible."""
    for rule in range(1, _N_RULES):
        for i in range(inputs.shape[0]):
            j = _column_breaking(inputs[i], rule, l_lo, l_hi, g, rho, m_car)
            if j >= 0:
                return i, rule, j
    return -1, INPUT_OK, -1


def input_error(rule: int, column: int, u, params, t: float | None = None) -> InputError:
    """The :class:`InputError` for the inputs ``u`` (7,) that break ``rule`` at ``column`` (the answer of
    :func:`input_rule_broken`), at time ``t`` [s] if given: names the input, its value in full and the range."""
    u = np.asarray(u, dtype=float).reshape(len(INPUTS))
    value = float(u[column])
    at = "" if t is None else f" at t = {t:.6g} s"
    said = f"{INPUTS[column]} = {value!r} {INPUT_UNITS[column]}{at}"
    l_lo, l_hi, g, rho, m_car = input_limits(params)
    if rule == INPUT_NOT_FINITE:
        return InputError(f"{said} is not finite")
    if rule == INPUT_OUTSIDE_HOISTWAY:
        return InputError(f"{said} is outside the hoistway: the rope length must lie in [{l_lo:g}, {l_hi:g}] m "
                          "(top landing to bottom landing)")
    if rule == INPUT_ACCELERATION:
        return InputError(f"{said} is outside (-g, g) = (-{g}, {g}) m/s2 "
                          "(at a >= g the rope goes slack; beyond -g no elevator drive goes)")
    if rule == INPUT_CRITICAL_SPEED:
        v_crit = math.sqrt((m_car + rho * float(u[_L])) * (g - float(u[_A])) / rho)
        return InputError(f"{said} reaches the rope's critical speed {v_crit:.4g} m/s "
                          "(MODEL.md §3 needs T - rho v^2 > 0)")
    raise ValueError(f"input rule {rule} is no rule (the inputs {u.tolist()} break none)")
