"""Controller-design speed: linearise, reduce, find the modes, run a closed loop through python-control.

    python benchmarks/bench_control.py [--repeat 3]

Prints, side by side in one run (minimum of the repeats, wall seconds):
- linearise at one position (the bottom landing), warm;
- reduce the 954-state model to 30 states by modal truncation and by balanced truncation (if slycot is
  installed), with each one's frequency-response error over 0.05-5 Hz;
- ``control.damp`` on the full model against ``elevator_sway.linear.modal_analysis``;
- 120 s of the paper's sway in closed loop (a 42-state LQG-sized linear controller at 5 ms around
  ``elevator_sway.plant``) through ``control.input_output_response``, and the share of that time spent
  inside python-control itself (the rest is the plant's update: the compiled co-simulation step and the
  state's round trip).
"""
from __future__ import annotations

import argparse
import time

import control as ct
import numpy as np

import elevator_sway as es
from elevator_sway import linear, reduction


def best(fn, repeat):
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    P = es.Parameters()
    l0 = P.rope_length_at_landing(1)
    t_first, _ = best(lambda: linear.linear_model(P, l0), 1)  # loads the cached kernels, builds the rail model
    t_lin, lin = best(lambda: linear.linear_model(P, l0), args.repeat)
    t_ss, _ = best(lambda: linear.linearize(P, l0), args.repeat)
    print(f"linearise at the bottom landing ({lin.A.shape[0]} states): first call in a process {t_first:.2f} s, "
          f"then {t_lin:.3f} s (as a control.StateSpace: {t_ss:.3f} s)")

    t_modal, red = best(lambda: reduction.modal_truncation(lin, 30), args.repeat)
    e_red = red.info["reduction"]["error"]["max"]
    print(f"reduce to 30 states, modal truncation:    {t_modal:6.2f} s, error {100 * e_red:.2f} %")
    try:
        import slycot  # noqa: F401
    except ImportError:
        print("reduce to 30 states, balanced truncation: (slycot not installed: pip install 'elevator-sway[control]')")
    else:
        t_bal, bal = best(lambda: reduction.balanced_truncation(lin, 30), args.repeat)
        print(f"reduce to 30 states, balanced truncation: {t_bal:6.2f} s, error "
              f"{100 * bal.info['reduction']['error']['max']:.2f} % (bound {100 * bal.info['reduction']['bound']:.3g} %)")
    for landing in (28, 50):
        other = linear.linear_model(P, P.rope_length_at_landing(landing))
        e_m = reduction.modal_truncation(other, 30).info["reduction"]["error"]["max"]
        line = f"  at landing {landing}: modal {100 * e_m:.2f} %"
        try:
            e_b = reduction.balanced_truncation(other, min(30, _prereduced(other) - 2)).info["reduction"]["error"]["max"]
            line += f", balanced {100 * e_b:.2f} %"
        except ImportError:
            pass
        print(line)
    full_ss = lin.to_statespace()
    t_damp, _ = best(lambda: ct.damp(full_ss, doprint=False), args.repeat)
    t_modes, _ = best(lambda: linear.modal_analysis(lin), args.repeat)
    with linear.single_blas_thread():
        t_damp1, _ = best(lambda: ct.damp(full_ss, doprint=False), args.repeat)
    print(f"control.damp on the full model: {t_damp:.2f} s ({t_damp1:.2f} s on one BLAS thread); "
          f"linear.modal_analysis: {t_modes:.2f} s")

    dt = 0.005
    design = reduction.modal_truncation(lin, tol=0.02)
    n = design.A.shape[0]
    rng = np.random.default_rng(1)  # a stable stand-in controller of the LQG's size: the timing, not the design
    Ak = -np.eye(n) * 5.0 + 0.1 * rng.standard_normal((n, n))
    ctrl = ct.c2d(ct.ss(Ak, 1e-3 * rng.standard_normal((n, 2)), 1e-2 * rng.standard_normal((2, n)), np.zeros((2, 2)),
                        inputs=["car_a_y", "car_theta"], outputs=["actuator_F", "actuator_M"], name="ctrl"), dt)
    ctrl.name = "ctrl"
    pl = es.plant(P, dt=dt)
    inner = {"t": 0.0}
    update = pl.updfcn

    def timed(t, x, u, params):
        t0 = time.perf_counter()
        try:
            return update(t, x, u, params)
        finally:
            inner["t"] += time.perf_counter() - t0

    pl.updfcn = timed
    loop = ct.interconnect([pl, ctrl], inputs=[], outputs=["car_a_y", "actuator_F"], check_unused=False,
                           connections=[["elevator.actuator_F", "ctrl.actuator_F"], ["elevator.actuator_M", "ctrl.actuator_M"],
                                        ["ctrl.car_a_y", "elevator.car_a_y"], ["ctrl.car_theta", "elevator.car_theta"]])
    T = np.arange(0.0, 120.0 + dt / 2, dt)
    t0 = time.perf_counter()
    ct.input_output_response(loop, T, np.zeros((0, T.size)), X0=np.concatenate([pl.x0, np.zeros(ctrl.nstates)]))
    wall = time.perf_counter() - t0
    print(f"120 s closed loop at {dt * 1e3:g} ms ({T.size} samples, {n}-state controller): {wall:.1f} s wall, "
          f"{100 * (wall - inner['t']) / wall:.0f} % of it in python-control, {100 * inner['t'] / wall:.0f} % in the "
          f"plant's update ({1e6 * inner['t'] / T.size:.0f} us a sample)")
    t_mono, _ = best(lambda: es.simulate("stationary-bottom", P), 1)
    print(f"  (the same 120 s open loop in the monolithic solver: {t_mono:.2f} s)")


def _prereduced(lin) -> int:
    lam = np.linalg.eigvals(lin.A)
    return int((np.abs(lam) / (2 * np.pi) <= 2.0 * reduction.DEFAULT_BAND[1]).sum())


if __name__ == "__main__":
    main()
