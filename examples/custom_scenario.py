"""Worked example: your own roof sway and car trip, run through the coupled model.

    python examples/custom_scenario.py [OUTPUT_FOLDER]        (default: ./out)

Writes OUTPUT_FOLDER/custom_scenario.png and prints the peaks and the impact
measures that converge with the step size (MODEL.md §9).
"""
import sys
from pathlib import Path

import numpy as np

import elevator_sway as es
from elevator_sway import measures

out = Path(sys.argv[1] if len(sys.argv) > 1 else "out")
out.mkdir(parents=True, exist_ok=True)

# Table 1 values, with a heavier car (every value is checked: a bad one raises ParameterError naming it)
params = es.Parameters(m_car=3200.0)

# A recorded-style roof sway, sampled every 10 ms: an earthquake-like burst at the building period
t = np.arange(0.0, 16.0, 0.01)                              # [s]
envelope = (t / 4.0) ** 2 * np.exp(2.0 - t / 2.0)           # grows to 1 at t = 4 s, then decays
y_roof = 0.08 * envelope * np.sin(2 * np.pi * t / params.T1)  # [m]

# A short trip up from the bottom landing: 15 m in 10 s (2.5 m/s, 1 m/s2), leaving at t = 2 s
drive = es.Profile(l_start=params.rope_length_at_landing(1), l_total=15.0, t_total=10.0,
                   v_max=2.5, a_max=1.0, direction="up", t_start=2.0)

scenario = es.Scenario(sway=es.TabulatedSway(t, y_roof), drive=drive, duration=14.0,
                       name="custom_scenario", description="burst sway, 15 m trip up from the bottom")
result = es.simulate(scenario, params)
print(f"{result.time[-1]:.1f} s simulated with dt = {result.dt:.3g} s (bound {result.dt_max:.3g} s)")

peaks = result.peaks()
print(f"peak rope midpoint {1e3 * peaks['rope.y_mid']:.1f} mm, car {1e3 * peaks['car.y']:.2f} mm, "
      f"car acceleration {peaks['car.a_y']:.3f} m/s2")

# raw impact peaks do not converge; impulse per impact, low-passed force and steady amplitude do
impacts = measures.impact_measures(result)
print("shoe   F_max [N]  F_lowpass [N]  steady amplitude [N]  plate impacts  plate impulse [N.s]")
for shoe in measures.SHOES:
    steady = measures.steady_force_amplitude(result, shoe)   # over the constant-speed stage
    print(f"{shoe:<4} {peaks['shoe.F_' + shoe]:10.1f} {impacts['shoe.F_lp_' + shoe]:14.1f} {steady:21.1f} "
          f"{impacts['plate.impacts_' + shoe]:14.0f} {impacts['plate.impulse_total_' + shoe]:20.4f}")

png = out / "custom_scenario.png"
result.plot(png)
print(f"wrote {png}")
