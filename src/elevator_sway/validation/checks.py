"""The report's analytic checks: the Bessel string, the rigid car on its shoe springs, the static rail deflection.

Each returns a :class:`CheckTable` (title, note, columns, rows with a computed verdict).
"""
from __future__ import annotations

from dataclasses import dataclass

from .findings import _verdict

__all__ = ["CheckTable", "check_rope", "check_car", "check_rail"]


def _exact_beam_flexibility(p, z_load: float, z_eval):
    """Static deflection [m/N] at ``z_eval`` of the rail under a unit load at ``z_load``: exact Euler-Bernoulli.

    Written apart from rail.py: the static solution of a beam loaded only at points is a cubic between them, so
    one slope-deflection element between consecutive points (brackets, ends, load, evaluation heights) is exact.
    """
    import numpy as np

    from elevator_sway.rail import bracket_heights

    z_eval = np.atleast_1d(np.asarray(z_eval, dtype=float))
    brackets = bracket_heights(p.H, p.l_span)
    nodes = np.unique(np.round(np.concatenate([brackets, [0.0, p.H, z_load], z_eval]), 9))
    EI = p.E_rail * p.I_rail
    n = 2 * nodes.size
    K = np.zeros((n, n))
    for e, L in enumerate(np.diff(nodes)):
        k = EI / L**3 * np.array([[12, 6 * L, -12, 6 * L], [6 * L, 4 * L * L, -6 * L, 2 * L * L],
                                  [-12, -6 * L, 12, -6 * L], [6 * L, 2 * L * L, -6 * L, 4 * L * L]])
        K[2 * e:2 * e + 4, 2 * e:2 * e + 4] += k
    for zb in brackets:
        i = int(np.argmin(np.abs(nodes - zb)))
        K[2 * i, 2 * i] += p.k_b
    f = np.zeros(n)
    f[2 * int(np.argmin(np.abs(nodes - z_load)))] = 1.0
    w = np.linalg.solve(K, f)
    return np.array([w[2 * int(np.argmin(np.abs(nodes - z)))] for z in z_eval])


@dataclass
class CheckTable:
    """An analytic check: a title, what is compared, column names, rows (lists of cells) and a verdict per row."""

    title: str
    note: str
    columns: list
    rows: list


def _linear_at(p, l: float, cache: dict):
    """(second-order model, its modes) at rope length ``l``, computed once per report."""
    from elevator_sway.linear import modal_analysis, second_order_model

    if l not in cache:
        som = second_order_model(p, l)
        cache[l] = (som, modal_analysis(som.first_order()))
    return cache[l]


def check_rope(p, quick: bool, cache: dict) -> CheckTable:
    import numpy as np

    from elevator_sway import rope, system

    landings = (1, 55) if quick else (1, 14, 28, 41, 51, 55)
    rows = []
    for landing in landings:
        l = p.rope_length_at_landing(landing)
        bessel = rope.string_frequencies(l, p.m_car, p.rho, p.g, 3)
        som, modes = _linear_at(p, l, cache)
        lay = system.layout(p.n_rope_segments, p.n_rail_modes)
        k_rope = som.K[lay.rope, lay.rope]
        discrete = np.sort(np.sqrt(np.clip(-np.linalg.eigvals(k_rope).real, 0, None)))[:3] / (2 * np.pi)
        coupled = [m.frequency for m in modes if m.rope > 0.5][:3]
        for k in range(3):
            d = 100 * (discrete[k] / bessel[k] - 1)
            c = coupled[k] if k < len(coupled) else float("nan")
            rows.append([landing, f"{l:.1f}", k + 1, f"{bessel[k]:.4f}", f"{discrete[k]:.4f}", f"{d:+.3f}",
                         f"{c:.4f}", f"{100 * (c / bessel[k] - 1):+.2f}", _verdict(abs(d) < 1.0)])
    return CheckTable(
        "Rope: natural frequencies against the Bessel string",
        "Exact frequencies of the fixed-fixed string with tension (m_c + rho (l - x)) g (rope.string_frequencies, "
        "Bessel J0/Y0) against the model's discretised rope with both ends held (eigenvalues of the rope block of the "
        f"linearised system, N = {p.n_rope_segments}): PASS within 1 %. The coupled column is the full linear model "
        "(car on its shoes, rails), modes whose kinetic energy is more than half in the rope: for information, the "
        "moving car end and the car modes (1.1 and 1.8 Hz) shift them.",
        ["landing", "l [m]", "mode", "Bessel [Hz]", "discrete rope [Hz]", "diff [%]", "coupled model [Hz]",
         "diff [%]", "verdict"], rows)


def check_car(p, cache: dict) -> CheckTable:
    import numpy as np
    import scipy.linalg

    landing = p.n_landings
    l = p.rope_length_at_landing(landing)
    zc = p.car_centre_height(landing)
    z_up, z_low = zc + p.h_T, zc - p.h_B
    F = np.array([[_exact_beam_flexibility(p, za, [zb])[0] for zb in (z_up, z_low)] for za in (z_up, z_low)])
    F = 0.5 * (F + F.T)
    shoe_k = np.linalg.inv(F + np.eye(2) / p.k_e)  # roller in series with the rail, per rail (upper, lower)
    B = np.array([[1.0, p.h_T], [1.0, -p.h_B]])
    K = 2 * B.T @ shoe_k @ B
    # the rope as a static string from the sheave to the hitch: stiffness 1 / integral(dx / T(x))
    k_string = p.rho * p.g / np.log((p.m_car + p.rho * l) / p.m_car)
    b = np.array([1.0, p.h_T])
    K_rope = K + k_string * np.outer(b, b) + np.diag([0.0, p.m_car * p.g * p.h_T])
    M = np.diag([p.m_car, p.J_car])
    textbook = np.sqrt([4 * p.k_e / p.m_car, 2 * p.k_e * (p.h_T**2 + p.h_B**2) / p.J_car]) / (2 * np.pi)

    def eig(Kx):
        w2, vec = scipy.linalg.eigh(Kx, M)
        f = np.sqrt(w2) / (2 * np.pi)
        # label each mode by what dominates its kinetic energy (translation or rotation)
        share = (vec[0] ** 2 * p.m_car) / (vec[0] ** 2 * p.m_car + vec[1] ** 2 * p.J_car)
        return {("translation" if s > 0.5 else "rotation"): fk for fk, s in zip(f, share)}

    rails_only, full = eig(K), eig(K_rope)
    modes = _linear_at(p, l, cache)[1]
    model = {}
    for m in modes:
        key = "translation" if m.dominant == "car translation" else "rotation" if m.dominant == "car rotation" else None
        if key and key not in model:
            model[key] = m.frequency
    rows = []
    for i, key in enumerate(("translation", "rotation")):
        fm = model.get(key, float("nan"))
        d = 100 * (fm / full.get(key, float("nan")) - 1)
        rows.append([key, f"{textbook[i]:.4f}", f"{rails_only.get(key, float('nan')):.4f}",
                     f"{full.get(key, float('nan')):.4f}", f"{fm:.4f}", f"{d:+.2f}", _verdict(abs(d) < 2.0)])
    return CheckTable(
        f"Rigid car on its shoe springs (top landing, rope {l:.1f} m)",
        "Two-degree-of-freedom rigid car (y, theta; m_c, J_c): four rollers k_e on rigid supports (textbook "
        "sqrt(4 k_e / m_c), sqrt(2 k_e (h_T^2 + h_B^2) / J_c)); then each rail's exact static flexibility between the "
        "two shoe heights in series with the rollers; then the rope as a static string (stiffness "
        "rho g / ln((m_c + rho l) / m_c) at the hitch) and its restoring moment m_c g h_T. Compared with the linear "
        "model's modes dominated by car translation and rotation; PASS within 2 %. At the top landing the rope's "
        "fundamental (about 8 Hz) is far above the car modes, so a static rope is a fair model.",
        ["car mode", "rigid supports [Hz]", "+ rail flexibility [Hz]", "+ rope [Hz]", "linear model [Hz]", "diff [%]",
         "verdict"], rows)


def check_rail(p) -> CheckTable:
    import numpy as np

    from elevator_sway.rail import rail_model, static_deflection_fe

    rm = rail_model(p)
    zb = p.H - p.l_span * np.arange(int(np.floor(p.H / p.l_span + 1e-9)) + 1)
    mid = float(zb[34] - 0.5 * p.l_span)
    cases = [("bottom free end (lower shoes, bottom landing)", 0.0), ("lowest bracket", float(zb[-1])),
             ("first span, mid-span", float(zb[-1] + 0.5 * p.l_span)), ("mid-shaft bracket", float(zb[34])),
             ("mid-shaft mid-span", mid), ("top free end at the roof bracket", p.H)]
    rows = []
    for label, z in cases:
        exact = float(_exact_beam_flexibility(p, z, [z])[0])
        fe = float(static_deflection_fe(p, z, 1.0)(np.array([z]))[0])
        modal = float(rm.static_flexibility(np.array([z]))[0])
        kept = float((rm.mode_shapes(np.array([z]))[0] ** 2 / rm.omega**2).sum())
        d_fe, d_modal = 100 * (fe / exact - 1), 100 * (modal / exact - 1)
        rows.append([label, f"{z:.2f}", f"{1e3 * p.f0 * exact:.4f}", f"{1 / exact:.4g}", f"{d_fe:+.2e}",
                     f"{d_modal:+.2e}", f"{100 * (kept / exact - 1):+.1f}",
                     _verdict(abs(d_fe) < 0.5 and abs(d_modal) < 0.5)])
    exact0 = float(_exact_beam_flexibility(p, 0.0, [0.0])[0])
    ok = abs(1 / exact0 / 2e5 - 1) < 0.3 and abs(p.f0 * exact0 / 0.6e-3 - 1) < 0.3
    rows.append(["MODEL.md §6: bottom overhang 'about 2e5 N/m', preload deflects it 'about 0.6 mm'", "0.00",
                 f"{1e3 * p.f0 * exact0:.4f}", f"{1 / exact0:.4g}", "", "", "", _verdict(ok)])
    return CheckTable(
        "Guide rail: static deflection under a point load",
        "Exact static deflection of the Euler-Bernoulli rail on its 69 bracket springs (an independent slope-deflection "
        "solve, exact for point loads) against rail.static_deflection_fe (Hermite FE, "
        f"{p.rail_elements_per_span} elements per span) and the run-time modal model ({p.n_rail_modes} kept modes "
        "+ residual flexibility); PASS when both are within 0.5 %. The 'kept modes only' column shows what dropping "
        "the residual flexibility would cost.",
        ["load point", "z [m]", "deflection under f0 [mm]", "point stiffness [N/m]", "FE diff [%]",
         "modal + residual diff [%]", "kept modes only diff [%]", "verdict"], rows)
