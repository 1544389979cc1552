"""Convergence of the default numerics: how much halving dt, doubling N and doubling the mode count change
the peak rope midpoint and the steady contact-force amplitudes (MODEL.md §9). Prints a table.

    python benchmarks/convergence.py [EXPERIMENT ...]      (default: stationary-bottom up-5)
"""
from __future__ import annotations

import sys

import numpy as np

import elevator_sway as es
from elevator_sway import measures


def summary(result) -> dict[str, float]:
    """Peak |rope midpoint| [m] and steady force amplitude per shoe [N] (sqrt 2 x RMS in the steady window)."""
    out = {"rope.y_mid peak": float(np.abs(result["rope.y_mid"]).max())}
    for s in measures.SHOES:
        out[f"F_{s} steady amp"] = measures.steady_force_amplitude(result, s)
    imp = measures.impact_measures(result)
    out["plate impulse (sum)"] = sum(imp[f"plate.impulse_total_{s}"] for s in measures.SHOES)
    out["plate P raw peak (max)"] = max(float(result[f"plate.P_{s}"].max()) for s in measures.SHOES)
    return out


def main(names: list[str]) -> None:
    base_params = es.Parameters()
    for name in names:
        base = es.simulate(name, base_params)
        variants = {"dt/2": {"dt": base.dt / 2}, "2N": {"n_rope_segments": 2 * base_params.n_rope_segments},
                    "2 modes": {"n_rail_modes": 2 * base_params.n_rail_modes}}
        ref = summary(base)
        print(f"\n{name}: defaults dt = {base.dt:.4g} s (auto), N = {base_params.n_rope_segments}, "
              f"modes = {base_params.n_rail_modes}")
        print(f"  {'quantity':<24}{'default':>12}" + "".join(f"{v:>16}" for v in variants))
        results = {v: summary(es.simulate(name, es.Parameters(**ch))) for v, ch in variants.items()}
        for key, value in ref.items():
            cells = "".join(f"{100 * (results[v][key] / value - 1):>+15.2f}%" if value else f"{'-':>16}"
                            for v in variants)
            print(f"  {key:<24}{value:>12.4g}{cells}")


if __name__ == "__main__":
    main(sys.argv[1:] or ["stationary-bottom", "up-5"])
