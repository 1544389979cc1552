"""Resonance-map speed: 200 car positions (linearise + reduce + eigen-decompose) and the frequency response at
400 frequencies, the work of ``elevator-sway resonance-map``. Prints the times (target: under 10 s in all).

    python benchmarks/bench_resonance.py
"""
from __future__ import annotations

import time

import numpy as np

import elevator_sway as es
from elevator_sway import resonance


def main() -> None:
    params = es.Parameters()
    resonance.frequency_map(params, [100.0])  # load the compiled kernels and the rail modes
    lengths = np.linspace(params.rope_length_min, params.rope_length_max, 200)
    freqs = np.linspace(3.0 / 400, 3.0, 400)
    t0 = time.perf_counter()
    _, per = resonance.frequency_map(params, lengths)
    t1 = time.perf_counter()
    for name in ("rope.y_mid", "car.a_y"):
        resonance.response_map(per, freqs, name)
    t2 = time.perf_counter()
    n_dof = per[0].modal_input.shape[0]
    print(f"200 positions, reduced rope+car model of {n_dof} DOFs (from the full {params.n_rope_segments + 1} + "
          f"2 x {params.n_rail_modes} DOF linearisation each)")
    print(f"  linearise + reduce + eigen-decompose: {t1 - t0:.2f} s ({1e3 * (t1 - t0) / 200:.1f} ms per position)")
    print(f"  frequency response, 2 outputs x 400 frequencies: {t2 - t1:.2f} s")
    print(f"  total {t2 - t0:.2f} s (target < 10 s)")


if __name__ == "__main__":
    main()
