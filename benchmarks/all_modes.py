"""The all-modes rail reference for moving cars: every FE mode of the rail kept against the defaults, window by window.

    nice -n 10 python benchmarks/all_modes.py [--cases up-5 down-5] [--save runs.npz] [--load runs.npz]
                                              [--truncation] [--variants]

For each case it runs the defaults (n_rail_modes = 138 plus the residual
flexibility of the rest) and the reference with every mode of the discrete
rail kept (n_rail_modes = 2 x the mesh's nodes = 550: no truncation, the
residual is zero to round-off) at the step that needs (the automatic step,
limited by the highest rail mode, 4.6 kHz: 30 us). It prints per window
(start, acceleration, cruise, deceleration, arrival: validation/fe_moving.py)
the steady force amplitude (sqrt 2 x RMS of the interval-mean force) and the
20 Hz low-passed peak of each shoe, the plate impulse, and the peak rope
midpoint, with the change of the defaults against the reference; then both
wall times. ``--save`` keeps the runs' columns, ``--load`` reprints from them. ``--truncation`` adds
up-5's cruise force RMS against the mode count with the residual flexibility off (what a plain modal
truncation gives) and on. ``--variants`` prints each case's window measures under dt/2, 2N, 2 x modes, all
modes, all modes at dt/2 and all modes of an 8-elements-per-span mesh (the spread where the car rattles).
"""
from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

import elevator_sway as es
from elevator_sway.rail import rail_mesh
from elevator_sway.validation import fe_moving

SHOES = ("UL", "UR", "LL", "LR")
KEEP = ["time", "rope.y_mid", "car.y", "car.theta", "drive.l", "drive.v", "building.y_roof"] + \
    [f"{k}_{s}" for k in ("shoe.F", "shoe.J", "plate.J") for s in SHOES]


def all_modes(params: es.Parameters) -> int:
    """Every mode of the rail mesh of ``params``: 2 DOFs (w, dw/dz) per node."""
    return 2 * rail_mesh(params.H, params.l_span, params.rail_elements_per_span).size


def run(case: str, params: es.Parameters) -> dict[str, np.ndarray]:
    """The kept columns of one run plus its wall time [s] and smallest step [s]."""
    start = time.perf_counter()
    r = es.simulate(case, params)
    out = {k: np.asarray(r[k]) for k in KEEP}
    out["wall"] = np.array(time.perf_counter() - start)
    out["dt"] = np.array(r.dt)
    return out


def measures(cols: dict[str, np.ndarray]) -> dict[str, dict[str, dict[str, float]]]:
    """shoe -> window -> fe_moving.window_measures of a run's kept columns."""
    windows = fe_moving.travel_windows(cols["time"], cols["drive.v"])
    return {s: fe_moving.window_measures(cols["time"], cols[f"shoe.J_{s}"], cols[f"plate.J_{s}"],
                                         cols["rope.y_mid"], windows) for s in SHOES}


def _pct(a: float, b: float) -> str:
    return f"{100 * (a / b - 1):+7.2f}%" if b else f"{'-':>8s}"


def table(case: str, base: dict, ref: dict, label: str = "all modes") -> None:
    """Print the window table of ``base`` (the defaults) against ``ref``."""
    mb, mr = measures(base), measures(ref)
    windows = fe_moving.travel_windows(base["time"], base["drive.v"])
    print(f"\n{case}: defaults (138 modes + residual, dt {float(base['dt']) * 1e3:.3g} ms) against {label} "
          f"(dt {float(ref['dt']) * 1e6:.3g} us)")
    print(f"  {'window':13s} {'measure':22s}" + "".join(f"{s:>22s}" for s in SHOES))
    for w in fe_moving.WINDOWS:
        a, b = windows[w]
        for key, unit in (("amplitude", "N"), ("lowpass_peak", "N"), ("plate_impulse", "N s")):
            cells = "".join(f"{mb[s][w][key]:9.4g} {mr[s][w][key]:9.4g}{_pct(mb[s][w][key], mr[s][w][key]):>4s}"
                            if abs(mr[s][w][key]) > 1e-9 or abs(mb[s][w][key]) > 1e-9 else f"{'0':>22s}"
                            for s in SHOES)
            print(f"  {w if key == 'amplitude' else '':13s} {key + ' [' + unit + ']':22s}{cells}")
        rb, rr = mb["UL"][w]["rope_peak"], mr["UL"][w]["rope_peak"]
        print(f"  {f'[{a:.2f}, {b:.2f}] s':13s} {'rope peak [m]':22s}{rb:9.4f} {rr:9.4f}{_pct(rb, rr)}")
    print("  (each cell: defaults, reference, change of the defaults)")
    print(f"  wall: defaults {float(base['wall']):.1f} s, {label} {float(ref['wall']):.1f} s "
          f"(ratio {float(ref['wall']) / float(base['wall']):.0f})")


TRUNCATION = ((138, True), (145, False), (243, False), (343, False), (400, False), (550, False))
"""(n_rail_modes, residual flexibility) of the truncation table: the issue's measurement without the residual."""


def truncation_table(case: str = "up-5", window: tuple[float, float] = (20.0, 30.0)) -> None:
    """RMS of the upper-left force in ``window`` [s] against the mode count, with and without the residual."""
    print(f"\n{case}: RMS of shoe.F_UL over {window[0]:g}-{window[1]:g} s (cruise) against the rail's representation")
    print(f"  {'modes':>6s} {'residual':>9s} {'RMS F_UL [N]':>13s} {'dt [s]':>9s} {'wall [s]':>9s}")
    for n, residual in TRUNCATION:
        start = time.perf_counter()
        r = es.simulate(case, es.Parameters(n_rail_modes=n, rail_residual_flexibility=residual))
        t, F = r["time"], r["shoe.F_UL"]
        m = (t >= window[0]) & (t <= window[1])
        print(f"  {n:6d} {'on' if residual else 'off':>9s} {np.sqrt(np.mean(F[m] ** 2)):13.1f} {r.dt:9.3g} "
              f"{time.perf_counter() - start:9.1f}")


HALF_STEP = {"dt/2": "defaults", "all, dt/2": "all"}
"""variant -> the run whose smallest step [s] (the library's automatic choice) it halves, as a fixed dt."""


def variants_table(case: str) -> None:
    """Mean over the four shoes of each window measure, for the defaults and for one change at a time, the
    all-modes reference and its own refinements: what converges and what only spreads. The dt/2 variants
    run at half the smallest step the library chose for the run they refine."""
    defaults = es.Parameters()
    fine = es.Parameters(rail_elements_per_span=8)
    runs = {"defaults": defaults, "dt/2": None,
            "2N": es.Parameters(n_rope_segments=2 * defaults.n_rope_segments),
            "2 modes": es.Parameters(n_rail_modes=2 * defaults.n_rail_modes),
            "all": es.Parameters(n_rail_modes=all_modes(defaults)),
            "all, dt/2": None,
            "all, 8/span": es.Parameters(n_rail_modes=all_modes(fine), rail_elements_per_span=8)}
    out, walls, steps = {}, {}, {}
    for name, params in runs.items():
        if name in HALF_STEP:
            refined = HALF_STEP[name]
            params = runs[name] = runs[refined].replace(dt=steps[refined] / 2)
        cols = run(case, params)
        out[name], walls[name], steps[name] = measures(cols), float(cols["wall"]), float(cols["dt"])
    print(f"\n{case}: mean of the four shoes per window (rope: peak) under one change at a time")
    print(f"  {'window':13s} {'measure':14s}" + "".join(f"{n:>12s}" for n in runs))
    for w in fe_moving.WINDOWS:
        for key in ("amplitude", "lowpass_peak", "plate_impulse", "rope_peak"):
            values = [out[n]["UL"][w][key] if key == "rope_peak" else np.mean([out[n][s][w][key] for s in SHOES])
                      for n in runs]
            cells = "".join(f"{v:12.4g}" for v in values)
            print(f"  {w if key == 'amplitude' else '':13s} {key:14s}{cells}")
    print("  smallest dt [us]" + " " * 12 + "".join(f"{steps[n] * 1e6:12.4g}" for n in runs))
    print("  wall [s]" + " " * 20 + "".join(f"{walls[n]:12.1f}" for n in runs))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="+", default=["up-5", "down-5"])
    ap.add_argument("--save", default=None, help="write the runs' columns to this .npz")
    ap.add_argument("--load", default=None, help="reprint from a file written by --save (no runs)")
    ap.add_argument("--variants", action="store_true",
                    help="also print each case's window measures under dt/2, 2N, 2 x modes and the all-modes refinements")
    ap.add_argument("--truncation", action="store_true",
                    help="also print up-5's cruise force RMS against the mode count without the residual flexibility")
    args = ap.parse_args(argv)
    stored = dict(np.load(args.load)) if args.load else {}
    saved = {}
    defaults = es.Parameters()
    reference = es.Parameters(n_rail_modes=all_modes(defaults))
    for case in args.cases:
        runs = {}
        for tag, params in (("defaults", defaults), ("all", reference)):
            if stored:
                runs[tag] = {k.split("/", 2)[2]: v for k, v in stored.items() if k.startswith(f"{case}/{tag}/")}
            else:
                runs[tag] = run(case, params)
            saved.update({f"{case}/{tag}/{k}": v for k, v in runs[tag].items()})
        table(case, runs["defaults"], runs["all"], f"all {reference.n_rail_modes} modes")
    if args.variants:
        for case in args.cases:
            variants_table(case)
    if args.truncation:
        truncation_table()
    print(f"\n(machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f})")
    if args.save:
        np.savez_compressed(args.save, **saved)
    return 0


if __name__ == "__main__":
    sys.exit(main())
