"""The optional packages and the pip extra that installs each: one table for every command.

A command that needs an optional package which is not installed exits with :data:`EXIT_MISSING` (5) and a
message that names the package and the extra (``pip install 'elevator-sway[fmu]'``), whether the command is a
subcommand of ``elevator-sway`` or ``python build_fmu.py``.
"""
from __future__ import annotations

import importlib.util

__all__ = ["EXTRA_OF", "EXIT_MISSING", "MissingExtra", "missing_message", "require"]

EXIT_MISSING = 5
"""Exit status of a command whose optional package is not installed."""

EXTRA_OF = {"fmpy": "fmu", "pythonfmu": "fmu", "ecospy": "ecos", "pyfunnel": "validate", "openseespy": "validate",
            "pandas": "pandas", "slycot": "control"}
"""Importable top-level name -> the pip extra of elevator-sway that installs it (see pyproject.toml)."""


class MissingExtra(ModuleNotFoundError):
    """An optional package a command needs is not installed (the message names the pip extra)."""


def missing_message(package: str, command: str = "this command") -> str:
    """The one-line message for a missing optional ``package`` (top-level import name)."""
    top = (package or "").split(".")[0]
    extra = EXTRA_OF.get(top)
    hint = f": pip install 'elevator-sway[{extra}]'" if extra else ""
    return f"{command} needs the package {top}{hint}"


def require(*packages: str, command: str = "this command") -> None:
    """Raise :class:`MissingExtra` naming the extra if one of ``packages`` (import names) is not installed."""
    for package in packages:
        if importlib.util.find_spec(package) is None:
            raise MissingExtra(missing_message(package, command), name=package)
