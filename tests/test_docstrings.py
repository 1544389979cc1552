"""The public API documents every argument and what it returns, numpydoc style, with units.

As python-control's ``control/tests/docstrings_test.py`` does: go through the public objects, take each
function's signature, and look for every argument as a numpydoc entry (``name : type``) in its docstring.
Beyond that, a function that returns something has a ``Returns`` section, and an argument or a return
value of a physical (float or array) type states its unit in square brackets (``[m]``, ``[s]``, ``[-]``
for a pure number) or says that it is in SI units.

The public API is what ``elevator_sway.__all__`` exports (functions, and classes with their constructor
and public methods) and the library functions that the command line's subcommands call.
"""
from __future__ import annotations

import importlib
import inspect
import re

import pytest

import elevator_sway as es

CLI_ENTRY_POINTS = [
    "elevator_sway.simulate:simulate_to_csv",
    "elevator_sway.linear:linear_model",
    "elevator_sway.reduction:reduce",
    "elevator_sway.reduction:modal_truncation",
    "elevator_sway.resonance_report:write_resonance_map",
    "elevator_sway.sweep:run_sweep",
    "elevator_sway.sweep:write_table",
    "elevator_sway.sweep:table2_figures",
    "elevator_sway.fmu.master:cosimulate",
    "elevator_sway.fmu.master:cosimulate_to_csv",
]
"""``module:function`` of the library functions behind ``run --stream``, ``modes``, ``resonance-map``,
``sweep`` and ``cosim`` (the names of ``elevator_sway.__all__`` cover ``run`` itself)."""

SKIP_ARGUMENTS = {"self", "cls"}

UNIT = re.compile(r"\[[^\]]+\]|\bSI\b")
"""A unit: anything in square brackets, or the words "SI units"."""

PHYSICAL_TYPE = re.compile(r"^(float|array|ndarray|np\.ndarray)\b")


def _public_callables():
    """(qualified name, callable) of everything the test checks."""
    out = []
    for name in es.__all__:
        obj = getattr(es, name)
        if inspect.isfunction(obj):
            out.append((f"elevator_sway.{name}", obj))
        elif inspect.isclass(obj) and not issubclass(obj, BaseException):
            if not getattr(obj, "_is_protocol", False):  # a Protocol is not constructed: its methods are checked
                out.append((f"elevator_sway.{name}", obj))
            for member, value in vars(obj).items():
                if inspect.isfunction(value) and not member.startswith("_"):
                    out.append((f"elevator_sway.{name}.{member}", value))
    for spec in CLI_ENTRY_POINTS:
        module, name = spec.split(":")
        out.append((f"{module}.{name}", getattr(importlib.import_module(module), name)))
    return out


def _section(doc: str, title: str) -> list[str] | None:
    """The lines of the numpydoc section ``title`` (None if absent)."""
    lines = doc.splitlines()
    for i in range(len(lines) - 1):
        if lines[i].strip() == title and set(lines[i + 1].strip()) == {"-"}:
            body = []
            for line in lines[i + 2:]:
                if line.strip() and set(line.strip()) == {"-"} and body and not body[-1].startswith(" "):
                    body.pop()  # the next section's title
                    break
                body.append(line)
            return body
    return None


def _entries(section: list[str]) -> dict[str, str]:
    """{name: type and description} of a Parameters or Returns section (an entry starts unindented)."""
    entries: dict[str, str] = {}
    current = None
    for line in section:
        if line and not line[0].isspace():
            names, _, kind = line.partition(" : ")
            current = names.strip()
            entries[current] = kind.strip() + "\n"
            for alias in (n.strip() for n in names.split(",")):
                entries.setdefault(alias, "")
        elif current is not None:
            entries[current] += line.strip() + " "
    return entries


def _checked_signature(obj):
    target = obj.__init__ if inspect.isclass(obj) else obj
    try:
        return target, inspect.signature(target)
    except (TypeError, ValueError):  # pragma: no cover - builtins
        return target, None


PUBLIC = _public_callables()


def test_the_checked_api_is_not_empty():
    """The list covers the exported functions and classes (a broken collection cannot pass unnoticed)."""
    names = {n for n, _ in PUBLIC}
    assert {"elevator_sway.simulate", "elevator_sway.Parameters", "elevator_sway.Scenario",
            "elevator_sway.fmu.master.cosimulate"} <= names
    assert len(PUBLIC) > 30


@pytest.mark.parametrize("name, obj", PUBLIC, ids=[n for n, _ in PUBLIC])
def test_every_argument_is_documented_with_its_unit(name, obj):
    target, sig = _checked_signature(obj)
    if sig is None:
        pytest.skip("no signature")
    doc = inspect.getdoc(obj) or ""
    if inspect.isclass(obj) and target.__doc__ and "Parameters\n" in (inspect.getdoc(target) or ""):
        doc = inspect.getdoc(target)
    arguments = [a for a, p in sig.parameters.items() if a not in SKIP_ARGUMENTS]
    if not arguments:
        return
    section = _section(doc, "Parameters")
    assert section is not None, f"{name}: no numpydoc 'Parameters' section"
    entries = _entries(section)
    for argument, par in sig.parameters.items():
        if argument in SKIP_ARGUMENTS:
            continue
        key = {inspect.Parameter.VAR_KEYWORD: f"**{argument}",
               inspect.Parameter.VAR_POSITIONAL: f"*{argument}"}.get(par.kind, argument)
        assert key in entries, f"{name}: argument {key!r} is not documented as '{key} : type'"
        text = entries[key] or next((v for k, v in entries.items() if argument in k.split(", ")), "")
        if PHYSICAL_TYPE.match(text):
            assert UNIT.search(text), f"{name}: argument {argument!r} ({text.splitlines()[0]}) states no unit"


@pytest.mark.parametrize("name, obj", [(n, o) for n, o in PUBLIC if not inspect.isclass(o)],
                         ids=[n for n, o in PUBLIC if not inspect.isclass(o)])
def test_every_return_value_is_documented(name, obj):
    sig = inspect.signature(obj)
    annotation = sig.return_annotation
    if annotation in ("None", None):
        return
    doc = inspect.getdoc(obj) or ""
    section = _section(doc, "Returns") or _section(doc, "Yields")
    assert section is not None, f"{name}: no numpydoc 'Returns' section"
    entries = _entries(section)
    assert entries, f"{name}: an empty 'Returns' section"
    for key, text in entries.items():
        if PHYSICAL_TYPE.match(text):
            assert UNIT.search(text), f"{name}: return value {key!r} ({text.splitlines()[0]}) states no unit"


def test_the_parser_finds_what_is_missing():
    """The checks fail on a docstring that lacks an argument, a unit or a Returns section."""
    def documented(x: float, n: int) -> float:
        """Something.

        Parameters
        ----------
        x : float
            A length [m].
        n : int
            A count.

        Returns
        -------
        float
            The result [m].
        """
        return x * n

    def undocumented(x: float, n: int) -> float:
        """Something.

        Parameters
        ----------
        x : float
            A length [m].
        """
        return x * n

    test_every_argument_is_documented_with_its_unit("documented", documented)
    test_every_return_value_is_documented("documented", documented)
    with pytest.raises(AssertionError, match="'n' is not documented"):
        test_every_argument_is_documented_with_its_unit("undocumented", undocumented)
    with pytest.raises(AssertionError, match="no numpydoc 'Returns'"):
        test_every_return_value_is_documented("undocumented", undocumented)
    undocumented.__doc__ = documented.__doc__.replace("A length [m].", "A length.")  # (x : float, no unit)
    with pytest.raises(AssertionError, match="states no unit"):
        test_every_argument_is_documented_with_its_unit("unitless", undocumented)
