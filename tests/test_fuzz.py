"""Fuzzing the library (issue 7, library part): every public parameter and every input, with NaN, +-inf, zero,
negative, huge, tiny values and jumps. The library must raise a clear, typed error or run to a finite result.

Each check is a plain function that returns the error path it reached (or None for a finite run): the
hypothesis tests call it on drawn values, and ``test_fuzz_tally`` on a fixed grid of its own (every
parameter, input and profile number with every listed nasty value), so the tally holds whatever else ran,
alone, under ``-k`` or under xdist.
"""
from __future__ import annotations

import collections
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import elevator_sway as es
from elevator_sway import ParameterError, ProfileError
from elevator_sway.parameters import parameter_table
from elevator_sway.solver import DivergenceError, InputError, Solver

pytestmark = pytest.mark.fuzz
TYPED_ERRORS = (ParameterError, ProfileError, InputError, DivergenceError)

# rail parameters rebuild the rail's eigenproblem (about a second): fuzz them with fewer examples
RAIL_FIELDS = {"E_rail", "I_rail", "rho_rail", "l_span", "k_b", "H", "n_rail_modes", "rail_elements_per_span"}
FIELDS = [row for row in parameter_table() if row["min"] is not None]

NASTY_VALUES = (math.nan, math.inf, -math.inf, 0.0, -0.0, -1.0, 1e-300, -1e-300, 1e300, -1e300, 1e12)
nasty = st.one_of(st.sampled_from(NASTY_VALUES), st.floats(allow_nan=True, allow_infinity=True, width=64))


def _path(e: Exception) -> str:
    """An error path: its type and the parameter or input it names."""
    text = str(e)
    name = text.split(" ", 1)[0].rstrip(":")
    return f"{type(e).__name__}:{name}"


def _short_run(params: es.Parameters, landing: int = 28, duration: float = 0.05) -> None:
    """A few steps of a parked car: a finite result or a typed error."""
    res = es.simulate("stationary-middle" if landing == 28 else "stationary-top", params, duration=duration)
    assert np.all(np.isfinite(res.data)), "a run that returns must return finite numbers"


def _parameters_or_error(row, value) -> es.Parameters | str:
    """Parameters with ``row``'s field set to ``value``, or the error path after checking the error names the field."""
    name = row["name"]
    integer = type(row["default"]) is int and math.isfinite(value) and float(value).is_integer()
    try:
        return es.Parameters(**{name: int(value) if integer else value})
    except ParameterError as e:
        assert name in str(e)
        return _path(e)


def _in_range(row, value: float) -> bool:
    lo, hi = row["min"], row["max"]
    return math.isfinite(value) and lo <= value <= hi


def check_parameter(row, value) -> str | None:
    """Any value of any parameter: the error path reached (ParameterError naming it, or another typed error,
    or for the rail's mode count a ValueError naming it), or None after a finite run."""
    params = _parameters_or_error(row, value)
    if isinstance(params, str):
        return params
    name = row["name"]
    assert name in RAIL_FIELDS or _in_range(row, float(value)) or type(row["default"]) is bool
    try:
        _short_run(params)
        return None
    except (*TYPED_ERRORS, ValueError) as e:  # n_rail_modes beyond the mesh's DOFs is a ValueError naming it
        assert isinstance(e, TYPED_ERRORS) or (name in RAIL_FIELDS and (name in str(e) or "n_rail_modes" in str(e))), e
        return _path(e)


@pytest.mark.parametrize("row", [r for r in FIELDS if r["name"] not in RAIL_FIELDS], ids=lambda r: r["name"])
@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(value=nasty)
def test_every_parameter_gives_a_typed_error_or_a_finite_run(row, value):
    """Any value of any (non-rail) parameter: ParameterError naming it, another typed error, or a finite run."""
    check_parameter(row, value)


@pytest.mark.parametrize("name", sorted(RAIL_FIELDS))
@settings(max_examples=3, deadline=None)
@given(value=nasty)
def test_rail_parameters_give_a_typed_error_or_a_finite_run(name, value):
    """The rail's parameters too (fewer examples: each new value solves the rail's eigenproblem)."""
    check_parameter(next(r for r in FIELDS if r["name"] == name), value)


INPUT_NAMES = ("building.y_roof", "building.v_roof", "drive.l", "drive.v", "drive.a", "actuator.F", "actuator.M")


def check_input(column: int, value: float, at: int, jump: bool) -> str | None:
    """Any value of any input from step ``at`` on (or at that step only): the error path reached (a typed
    error naming the input, or a detected divergence), or None after a finite run."""
    p = es.Parameters()
    l0 = p.rope_length_at_landing(28)
    solver = Solver(p, l0, (p.rope_length_min, p.rope_length_max))

    def inputs(t):
        out = np.zeros((t.size, 7))
        out[:, 2] = l0
        k = np.arange(t.size)
        mask = (k == at) if jump else (k >= at)
        out[mask, column] = value
        return out

    try:
        rec = solver.run(0.05, inputs)
    except (InputError, ValueError) as e:
        assert INPUT_NAMES[column] in str(e) or "drive.l" in str(e)
        return _path(e)
    except DivergenceError as e:  # e.g. a 1e300 N actuator force: detected, not returned as garbage
        return _path(e)
    assert np.all(np.isfinite(rec))
    return None


@settings(max_examples=60, deadline=None)
@given(column=st.integers(0, 6), value=nasty, at=st.integers(0, 40), jump=st.booleans())
def test_every_input_gives_a_typed_error_or_a_finite_run(column, value, at, jump):
    """Any value of any input at any step, held or as a one-sample jump: a typed error naming it, or a finite run."""
    check_input(column, value, at, jump)


def check_profile(l_total: float, t_total: float, v_max: float, a_max: float) -> str | None:
    """Any four profile numbers: the error path (ProfileError naming one), or None for a profile with
    non-negative stage times and finite motion."""
    try:
        prof = es.Profile(167.4, l_total, t_total, v_max, a_max)
    except ProfileError as e:
        return _path(e)
    assert min(prof.times.t_j, prof.times.t_a, prof.times.t_v) >= 0
    l, v, a, _ = prof.evaluate(np.linspace(0, prof.t_end, 50))
    assert np.all(np.isfinite(l)) and np.all(np.isfinite(v))
    return None


@settings(max_examples=40, deadline=None)
@given(l_total=nasty, t_total=nasty, v_max=nasty, a_max=nasty)
def test_profiles_give_a_typed_error_or_a_valid_profile(l_total, t_total, v_max, a_max):
    """Any four profile numbers: ProfileError naming one, or a profile with non-negative stage times."""
    check_profile(l_total, t_total, v_max, a_max)


def test_fuzz_tally():
    """On a fixed grid (every non-rail parameter, every input held from step 3 and as a jump at step 3, every
    profile number, each with every listed nasty value, the rest at their defaults), each case ends in a typed,
    named error or a finite run, some run to the end, and many distinct named error paths are reached."""
    tally: collections.Counter = collections.Counter()
    paths: set[str | None] = set()
    for row in FIELDS:
        if row["name"] not in RAIL_FIELDS:
            for value in NASTY_VALUES:
                tally["parameter cases"] += 1
                paths.add(check_parameter(row, value))
    for column in range(len(INPUT_NAMES)):
        for value in NASTY_VALUES:
            for jump in (False, True):
                tally["input cases"] += 1
                paths.add(check_input(column, value, 3, jump))
    profile_default = (167.4 - 5.2, 43.0, 5.0, 0.9)
    for k in range(4):
        for value in NASTY_VALUES:
            tally["profile cases"] += 1
            numbers = list(profile_default)
            numbers[k] = value
            paths.add(check_profile(*numbers))
    finite = None in paths
    paths.discard(None)
    print(f"\nfuzz grid: {dict(tally)}; {len(paths)} distinct error paths: {sorted(paths)}")
    assert finite, "no case of the grid ran to the end"
    assert len(paths) >= 30
