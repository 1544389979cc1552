"""``elevator-sway report``: one self-contained HTML page with the paper's Figures 8-19, findings and cross-checks.

Module-level imports stay cheap: the command line imports this module to build
its parser; numpy, matplotlib and the simulations load inside :func:`run`.
"""
from __future__ import annotations

import argparse

__all__ = ["DESCRIPTION", "add_arguments", "run"]

DESCRIPTION = ("Write one self-contained HTML page (figures embedded as PNG) that reproduces the paper's Figures "
               "8-19 from this model, states each of the paper's findings with a PASS/FAIL computed from the runs, "
               "and renders the cross-checks (OpenSees FE, stiff solver), the analytic checks, the validation "
               "funnels and the run times.")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``elevator-sway report``."""
    parser.add_argument("--out", default="out/report", help="output folder (default out/report); writes report.html")
    parser.add_argument("--quick", action="store_true",
                        help="short durations and the fewest cases (for tests, under a minute)")
    parser.add_argument("--skip-crosschecks", action="store_true",
                        help="leave out the OpenSees and stiff-solver cross-checks and the validation funnels")


def run(args: argparse.Namespace) -> int:
    """Build the report; returns the exit status."""
    raise NotImplementedError("report: under construction")
