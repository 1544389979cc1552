"""Files of ``elevator-sway resonance-map``: figures with a CSV beside each (see :mod:`elevator_sway.resonance`)."""
from __future__ import annotations

import csv
import time
from pathlib import Path

import numpy as np

from . import resonance
from .parameters import Parameters

__all__ = ["write_resonance_map"]


def _write_csv(path: Path, header: list[str], rows) -> None:
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for row in rows:
            w.writerow([f"{x:.6g}" if isinstance(x, float) else x for x in row])


def write_resonance_map(params: Parameters, out: Path, n_positions: int = 200, f_max: float = 3.0,
                        n_freq: int = 400, n_modes: int = 8) -> dict:
    """Compute and write the maps into ``out``; print the crossings and the safe-parking table.

    Files: ``frequencies.csv/.png`` (lowest modes against car position, building band, crossings),
    ``crossings.csv``, ``response_rope_y_mid.csv``, ``response_car_a_y.csv`` and ``response.png``
    (|output / y_roof| over position x frequency), ``safe_parking.csv``.

    Parameters
    ----------
    params : Parameters
        The model's parameters (T1 sets the building band).
    out : Path
        Folder for the files (created if missing).
    n_positions : int
        Car positions along the hoistway.
    f_max : float
        Highest frequency of the response map [Hz].
    n_freq : int
        Frequencies of the response map.
    n_modes : int
        Lowest modes followed along the hoistway.

    Returns
    -------
    dict
        Wall-clock timings [s]: ``modes`` (the frequency map) and ``responses`` (the response maps).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    lengths = np.linspace(params.rope_length_min, params.rope_length_max, n_positions)
    freqs, per = resonance.frequency_map(params, lengths, n_modes)
    t_modes = time.perf_counter() - t0
    landing = resonance.landing_of_rope_length(params, lengths)
    f_b = 1.0 / params.T1
    cross = resonance.crossings(params, lengths, freqs)
    _write_csv(out / "frequencies.csv", ["rope_length_m", "landing"] + [f"f{k + 1}_Hz" for k in range(n_modes)],
               ([float(l), float(k)] + [float(f) for f in fr] for l, k, fr in zip(lengths, landing, freqs)))
    _write_csv(out / "crossings.csv", ["mode", "from_landing", "to_landing", "closest_landing", "closest_rope_length_m",
                                       "detuning", "exact_landing"],
               ([c["mode"] + 1, c["from_landing"], c["to_landing"], c["closest_landing"], c["closest_rope_length"],
                 c["detuning"], "" if c["exact_landing"] is None else c["exact_landing"]] for c in cross))

    fig, ax = plt.subplots(figsize=(9, 5.5), constrained_layout=True)
    for k in range(n_modes):
        ax.plot(landing, freqs[:, k], lw=1.2, label=f"mode {k + 1}")
    ax.axhline(f_b, color="k", lw=1.0)
    ax.axhspan(0.9 * f_b, 1.1 * f_b, color="0.8", alpha=0.6, label=f"building {f_b:.3f} Hz +-10 %")
    for c in cross:
        x = c["exact_landing"] if c["exact_landing"] is not None else c["closest_landing"]
        ax.axvspan(c["from_landing"], c["to_landing"], color="r", alpha=0.12)
        ax.plot(x, f_b * (1 + (0 if c["exact_landing"] is not None else c["detuning"])), "ro")
        ax.annotate(f"mode {c['mode'] + 1}: landings {c['from_landing']:.0f}-{c['to_landing']:.0f}", (x, f_b),
                    fontsize=7, textcoords="offset points", xytext=(5, 8))
    ax.set_yscale("log")
    ax.set_xlabel("car position [landing]")
    ax.set_ylabel("natural frequency [Hz]")
    ax.set_title(f"rope and car modes along the hoistway (T1 = {params.T1:g} s)", fontsize=10)
    sec = ax.secondary_xaxis("top", functions=(lambda k: resonance.rope_length_of_landing(params, k),
                                               lambda l: resonance.landing_of_rope_length(params, l)))
    sec.set_xlabel("rope length [m]")
    ax.legend(loc="upper left", fontsize=7, ncol=2)
    ax.grid(alpha=0.3, which="both")
    fig.savefig(out / "frequencies.png", dpi=110)
    plt.close(fig)

    t1 = time.perf_counter()
    fgrid = np.linspace(f_max / n_freq, f_max, n_freq)
    maps = {name: resonance.response_map(per, fgrid, name) for name in ("rope.y_mid", "car.a_y")}
    t_frf = time.perf_counter() - t1
    for name, data in maps.items():
        fname = f"response_{name.replace('.', '_')}.csv"
        _write_csv(out / fname, ["rope_length_m", "landing"] + [f"{f:.5g}Hz" for f in fgrid],
                   ([float(l), float(k)] + [float(v) for v in row] for l, k, row in zip(lengths, landing, data)))
    fig, axes = plt.subplots(1, 2, figsize=(12, 5), constrained_layout=True, sharey=True)
    for ax, (name, data), unit in zip(axes, maps.items(), ("m/m", "(m/s2)/m")):
        mesh = ax.pcolormesh(fgrid, landing, np.log10(np.maximum(data, 1e-12)), shading="auto", cmap="viridis")
        ax.axvline(f_b, color="w", lw=0.8, ls="--", label=f"building {f_b:.3f} Hz")
        ax.legend(loc="upper right", fontsize=8)
        ax.set_xlabel("frequency [Hz]")
        ax.set_title(f"log10 |{name} / building.y_roof| [{unit}]", fontsize=10)
        fig.colorbar(mesh, ax=ax)
    axes[0].set_ylabel("car position [landing]")
    fig.savefig(out / "response.png", dpi=110)
    plt.close(fig)

    parking = resonance.safe_parking(params)
    _write_csv(out / "safe_parking.csv", ["rank", "landing", "rope_length_m", "rope_y_mid_m", "car_a_y_m_s2",
                                          "rank_rope", "rank_car"],
               ([r["rank"], r["landing"], r["rope_length"], r["rope_y_mid"], r["car_a_y"], r["rank_rope"],
                 r["rank_car"]] for r in parking))
    print(f"building {f_b:.4f} Hz (T1 = {params.T1:g} s); {n_positions} positions, {n_freq} frequencies up to "
          f"{f_max:g} Hz: modes {t_modes:.2f} s, responses {t_frf:.2f} s")
    for c in cross:
        where = (f"crosses it at landing {c['exact_landing']:.1f}" if c["exact_landing"] is not None else
                 f"comes within {100 * c['detuning']:+.1f} % at landing {c['closest_landing']:.1f} "
                 f"(rope {c['closest_rope_length']:.1f} m)")
        print(f"  resonance: mode {c['mode'] + 1} {where}; within +-10 % from landing {c['from_landing']:.1f} "
              f"to {c['to_landing']:.1f}")
    if not cross:
        print("  no mode comes within +-10 % of the building frequency in the hoistway")
    print(f"  calmest landings for a {params.A_roof:g} m, {params.T1:g} s sway (worse of rope and car, "
          "relative to their maxima):")
    for r in parking[:5]:
        print(f"    {r['rank']}. landing {r['landing']:>2}: car a_y {r['car_a_y']:.4f} m/s2, "
              f"rope midpoint {r['rope_y_mid']:.4f} m")
    r = parking[-1]
    print(f"  worst: landing {r['landing']} (car a_y {r['car_a_y']:.4f} m/s2, rope midpoint {r['rope_y_mid']:.4f} m)")
    print(f"  wrote {', '.join(sorted(p.name for p in out.iterdir()))} in {out}")
    return {"modes": t_modes, "responses": t_frf}
