"""Energy input and dissipation close the energy balance (issue 7), with lift-off and plate impacts.

E(t) - E(0) = W_in - W_diss, with E the mechanical energy of :func:`elevator_sway.system.energy`, W_diss the
work of the three dampers (rope c_r, rail modal damping, roller dashpots while a roller touches) and W_in
the work of the building on the system: the bracket forcing of the rail modes, the explicit dependence of
E on the roof displacement Y (sheave end of the rope, residual bracket shape at the shoes) times dY/dt, and
the dashpots' share driven by the sway. The powers are computed here from the state, independently of the
kernel's force assembly, and integrated by the trapezoidal rule at every Zhai step.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from elevator_sway import system
from elevator_sway.parameters import Parameters
from elevator_sway.solver import K_SPLITS, Solver


def _powers(s: Solver, inp: np.ndarray) -> tuple[float, dict[str, float]]:
    """(input power [W], dissipated power per damper [W]) of the solver's current state."""
    m, lay = s.model, s.layout
    Y, Yd, l = inp[0], inp[1], inp[2]
    z_up = m.H - l
    z_low = z_up - m.h_T - m.h_B
    ph_u, ph_l = np.empty(m.n_modes), np.empty(m.n_modes)
    _, r_up = system.rail_point(m, z_up, ph_u)
    _, r_low = system.rail_point(m, z_low, ph_l)
    VL, VR = s.V[lay.rail_left], s.V[lay.rail_right]
    y_up = s.V[lay.car_y] + m.h_T * s.V[lay.car_theta]
    y_low = s.V[lay.car_y] - m.h_B * s.V[lay.car_theta]
    # approach rates of UL, UR, LL, LR: kept rail modes against the car, plus the sway's residual shape
    kept = (ph_u @ VL - y_up, y_up - ph_u @ VR, ph_l @ VL - y_low, y_low - ph_l @ VR)
    sway = (r_up * Yd, -r_up * Yd, r_low * Yd, -r_low * Yd)
    touching = s.shoes[:, system.S_DELTA] > -m.delta0
    h = 1.0 / m.n_seg
    diss = {"rope": m.c_rope * l * h * float(np.sum(s.V[lay.rope] ** 2)),
            "rail": float(np.sum(m.damping * (VL**2 + VR**2))), "shoe": 0.0}
    p_in = 0.0
    for k_rate, s_rate, on in zip(kept, sway, touching):
        if on:
            diss["shoe"] += m.c_sr * (k_rate + s_rate) ** 2
            p_in += m.c_sr * (k_rate + s_rate) * s_rate
    p_in += Y * float(np.sum(m.bracket_forcing * (VL + VR)))
    if Yd != 0.0:
        eps = 1e-7
        up, down = inp.copy(), inp.copy()
        up[0] += eps
        down[0] -= eps
        dE_dY = (system.energy(s.X, s.V, up, m)["total"] - system.energy(s.X, s.V, down, m)["total"]) / (2 * eps)
        p_in += dE_dY * Yd
    return p_in, diss


def _balance(params: Parameters, landing: int, amplitude: float, duration: float, kick: float = 0.0):
    l0 = params.rope_length_at_landing(landing)
    w = 2 * math.pi / params.T1

    def inputs(t: float) -> np.ndarray:
        return np.array([amplitude * math.sin(w * t), amplitude * w * math.cos(w * t), l0, 0.0, 0.0, 0.0, 0.0])

    s = Solver(params, l0)
    s.V[s.layout.car_y] = kick
    s.V[s.layout.car_theta] = 0.5 * kick
    e0 = system.energy(s.X, s.V, inputs(0.0), s.model)["total"]
    p_in, p_d = _powers(s, inputs(0.0))
    w_in, w_d = 0.0, dict.fromkeys(p_d, 0.0)
    dt = params.dt
    for _ in range(int(round(duration / dt))):
        s.run(s.time + dt, lambda t: np.array([inputs(x) for x in t]))
        q_in, q_d = _powers(s, inputs(s.time))
        w_in += 0.5 * (p_in + q_in) * dt
        for k in w_d:
            w_d[k] += 0.5 * (p_d[k] + q_d[k]) * dt
        p_in, p_d = q_in, q_d
    e1 = system.energy(s.X, s.V, inputs(s.time), s.model)["total"]
    return e0, e1 - e0, w_in, w_d, s


def test_free_vibration_with_impacts_dissipates_what_it_loses():
    """Car kicked at the top landing, no sway: it hits its plates; the energy lost is the dampers' work."""
    p = Parameters(A_roof=0.0, n_rope_segments=50, dt=2.5e-4)
    e0, d_e, w_in, w_d, s = _balance(p, 55, 0.0, 5.0, kick=0.05)
    assert s.carry[K_SPLITS] > 50  # lift-off and plate crossings split steps
    assert w_in == 0.0
    total = sum(w_d.values())
    assert -d_e > 0.5 * e0  # most of the kick's energy goes in 5 s
    print(f"\nfree vibration: E0 {e0:.4g} J, lost {-d_e:.6g} J, W_diss {w_d} J, closure {(d_e + total) / total:.2e}")
    assert abs(d_e + total) / total < 0.01  # measured 0.22 % (0.07 % at dt / 2)
    assert w_d["rail"] > 0.1 * total and w_d["shoe"] > 0.1 * total  # leaving either out would break the balance


@pytest.mark.parametrize("landing, amplitude", [(28, 0.1), (55, 0.5)])
def test_sway_input_minus_dissipation_is_the_energy_change(landing, amplitude):
    """Parked car under sine sway (the paper's, and a strong 0.5 m one at the top landing with impacts)."""
    p = Parameters(n_rope_segments=50, dt=2.5e-4, A_roof=amplitude)
    _, d_e, w_in, w_d, s = _balance(p, landing, amplitude, 4.0)
    assert s.carry[K_SPLITS] > 10
    total = sum(w_d.values())
    closure = (d_e - w_in + total) / total
    print(f"\nlanding {landing}, A_roof {amplitude} m: dE {d_e:.6g} J, W_in {w_in:.6g} J, W_diss {w_d} J, "
          f"closure {closure:.2e} of W_diss, {s.carry[K_SPLITS]:.0f} splits")
    assert abs(closure) < 0.01, (d_e, w_in, w_d)  # of the dissipated energy
    assert w_in > total > 0
