"""Long-period ground motion over a normal trip, with and without the sway-control operation (issue 17).

    nice -n 10 python benchmarks/quake_operation.py [--duration 180] [--seed 17] [--pga 0.2]

Runs quake-down-5 and quake-down-5-operated (the same synthetic KT-CP ground motion, T_g = T1 = 4 s, on the
modal building; the Table 2 case 5 run down to landing 1) and prints, side by side, the rope's peak along its
length, the clearance exceedances, the plate impulses, the car's ride measures and the operation's trip: when
it tripped (simulated time, and time into the run), where the car was then (rope length, fractional landing),
when and at which landing the car came to rest, and how long it stood parked to the end.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

import elevator_sway as es
from elevator_sway import measures, sweep
from elevator_sway.resonance import landing_of_rope_length


def motion_measures(res, trip_time: float | None) -> dict[str, float]:
    """When the car moved and where it stopped, from the recorded drive.l and drive.v (times [s] to the output
    interval): ``run_start`` (the last sample at rest before it moved), ``stop_time`` (the first sample at rest
    after it last moved), ``stop_landing``, ``parked`` (duration - stop_time), and with a trip ``trip_in_run``
    (trip_time - run_start), ``l_at_trip`` [m] and ``landing_at_trip`` (fractional)."""
    t, l, v = res.time, res["drive.l"], res["drive.v"]
    moving = np.flatnonzero(v != 0.0)
    first, last = int(moving[0]), int(moving[-1])
    out = {"run_start": float(t[max(first - 1, 0)]), "stop_time": float(t[min(last + 1, t.size - 1)])}
    out["stop_landing"] = float(landing_of_rope_length(res.params, l[min(last + 1, t.size - 1)]))
    out["parked"] = float(t[-1] - out["stop_time"])
    if trip_time is not None:
        out["trip_in_run"] = trip_time - out["run_start"]
        out["l_at_trip"] = float(np.interp(trip_time, t, l))
        out["landing_at_trip"] = float(landing_of_rope_length(res.params, out["l_at_trip"]))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=180.0)
    parser.add_argument("--seed", type=int, default=17)
    parser.add_argument("--pga", type=float, default=0.2)
    args = parser.parse_args()
    rows = {}
    for name in ("quake-down-5", "quake-down-5-operated"):
        start = time.perf_counter()
        res = es.simulate(name, duration=args.duration, seed=args.seed, pga=args.pga, progress=False)
        m = sweep.case_measures(res)
        m["plate_impulse_total"] = sum(m[f"P_{s}_impulse"] for s in measures.SHOES)
        m["l_end"] = float(res["drive.l"][-1])
        m.update(motion_measures(res, m.get("trip_time")))
        m["wall"] = time.perf_counter() - start
        rows[name] = m
        print(f"{name}: {res.scenario.description} ({m['wall']:.0f} s wall)")
    show = [("rope_y_max_peak", "rope peak |y - hoistway| [m]"), ("rope_x_at_max", "  at [m from the sheave]"),
            ("rope_y_mid_peak", "rope midpoint peak [m]"), ("clearance", "clearance [m]"),
            ("clearance_exceedances", "clearance exceedances"), ("clearance_exceed_time", "  time above [s]"),
            ("plate_impulse_total", "plate impulse, 4 shoes [N.s]"), ("car_a_y_peak", "car |a_y| peak [m/s2]"),
            ("a_y_a95_pp_Wd_mg", "car A95 (Wd) [milli-g]"), ("a_y_max_pp_Wd_mg", "car max peak-to-peak (Wd) [milli-g]"),
            ("l_end", "rope length at the end [m]"), ("run_start", "run starts at [s]"),
            ("stop_time", "car at rest from [s]"), ("stop_landing", "  at landing"),
            ("parked", "  parked to the end [s]"), ("trips", "operation trips"),
            ("trip_time", "  first trip [s]"), ("trip_in_run", "  into the run [s]"),
            ("l_at_trip", "  rope length at the trip [m]"), ("landing_at_trip", "  (fractional landing)"),
            ("trip_landing", "  landing commanded")]
    print(f"\n{'measure':<38}{'no operation':>16}{'operation':>16}")
    for key, label in show:
        vals = [rows[n].get(key) for n in rows]  # (a trip's figures only where there was one)
        print(f"{label:<38}" + "".join(f"{'-':>16}" if v is None else f"{v:>16.4g}" for v in vals))


if __name__ == "__main__":
    main()
