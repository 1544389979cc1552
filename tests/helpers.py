"""Helpers shared by several test files (the tests folder is on sys.path: ``from helpers import ...``)."""
from __future__ import annotations

import contextlib
import io
import math

import numpy as np

from elevator_sway import cli


def run_main(args: list[str]) -> tuple[int, str, str]:
    """Call ``cli.main(args)`` in-process; returns (exit code, stdout, stderr); argparse exits count too."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = cli.main(args)
        except SystemExit as e:
            rc = e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
    return rc, out.getvalue(), err.getvalue()


def test_sway(t: float) -> list[float]:
    """The roof sway the FMU tests drive with: (y_roof [m], v_roof [m/s]) = 0.1 sin(1.5 t) and its rate."""
    return [0.1 * math.sin(1.5 * t), 0.15 * math.cos(1.5 * t)]


test_sway.__test__ = False  # not a test itself


def drive_swayed(fmu, k0: int, k1: int, read, write, h: float = 0.01) -> np.ndarray:
    """Step an elevator FMU instance from step k0 to k1 (step h [s]) under :func:`test_sway`; the rows read."""
    out = []
    for k in range(k0, k1):
        t = k * h
        write(test_sway(t))
        fmu.do_step(t, h)
        out.append(read())
    return np.array(out)
