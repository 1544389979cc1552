"""Active roller guides by LQR: design on the linear model, check on the nonlinear one (car at the bottom landing).

1. Linearise the coupled system at the bottom landing and condense the rails (elevator_sway.linear).
2. Design a state-feedback LQR for the guide force and moment that weighs the car's lateral
   acceleration against the actuator effort (control.lqr, with the output's input feedthrough).
3. Run the nonlinear model (shoe lift-off, plates, rails) through the same 120 s of sway with
   and without the feedback and compare the car's lateral acceleration.

    python examples/lqr_active_guides.py [OUTDIR]
"""
import sys
from pathlib import Path

import control
import numpy as np
from threadpoolctl import threadpool_limits

import elevator_sway as es
from elevator_sway import linear

out = Path(sys.argv[1] if len(sys.argv) > 1 else "out")
out.mkdir(parents=True, exist_ok=True)
params = es.Parameters()
l0 = params.rope_length_at_landing(1)

# 1. linear design model: rope + car, rails static (their lowest mode is 26 Hz)
full = linear.second_order_model(params, l0)
design = linear.reduced_model(full).first_order()
A, B, C, D = design.A, design.B[:, 1:], design.C, design.D[:, 1:]  # inputs: actuator.F, actuator.M
rows = [linear.OUTPUT_NAMES.index(n) for n in ("car_a_y", "car_theta")]
Qy = np.diag([1 / 0.02**2, 1 / 1e-4**2])   # 0.02 m/s2 of car acceleration, 0.1 mrad of tilt
R = np.diag([1 / 300.0**2, 1 / 300.0**2])   # 300 N of guide force, 300 N.m of moment
Cy, Dy = C[rows], D[rows]
Q = Cy.T @ Qy @ Cy
with threadpool_limits(1, "blas"):
    K, _, poles = control.lqr(A, B, 0.5 * (Q + Q.T), R + Dy.T @ Qy @ Dy, Cy.T @ Qy @ Dy)
print(f"LQR on {A.shape[0]} states: slowest closed-loop pole {poles.real.max():.4f} 1/s")

# 2. the gain acts on the full state of the time-domain model: [X - X_eq; V] (rails get no feedback)
n = full.K.shape[0]
dofs = linear.reduced_model(full).dofs  # the rope and car DOFs the design model keeps
gain = np.zeros((2, 2 * n))
gain[:, dofs] = K[:, :dofs.size]
gain[:, n + dofs] = K[:, dofs.size:]
reference = full.info["equilibrium"]

# 3. nonlinear runs with and without the active guides
passive = es.simulate("stationary-bottom", params)
scenario = es.experiment("stationary-bottom", params)
scenario.feedback = (gain, reference)
scenario.name = "stationary-bottom, LQR active guides"
active = es.simulate(scenario, params)

print(f"{'':<22}{'passive':>12}{'LQR':>12}{'change':>10}")
for label, f in (("peak |car.a_y| m/s2", lambda r: np.abs(r["car.a_y"]).max()),
                 ("RMS car.a_y m/s2", lambda r: np.sqrt(np.mean(r["car.a_y"] ** 2))),
                 ("peak |rope.y_mid| m", lambda r: np.abs(r["rope.y_mid"]).max()),
                 ("peak plate P_UL N", lambda r: r["plate.P_UL"].max())):
    a, b = f(passive), f(active)
    print(f"{label:<22}{a:>12.4f}{b:>12.4f}{100 * (b / a - 1):>+9.1f}%")

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

fig, ax = plt.subplots(figsize=(9, 4), constrained_layout=True)
ax.plot(passive.time, passive["car.a_y"], lw=0.6, label="passive guides")
ax.plot(active.time, active["car.a_y"], lw=0.6, label="LQR active guides")
ax.set_xlabel("time [s]")
ax.set_ylabel("car lateral acceleration [m/s2]")
ax.set_title("car at the bottom landing, 0.1 m / 4 s building sway", fontsize=10)
ax.legend()
fig.savefig(out / "lqr_active_guides.png", dpi=110)
print(f"wrote {out / 'lqr_active_guides.png'}")
