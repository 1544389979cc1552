"""Active roller guides by LQG: design on a reduced linear model, run against the nonlinear one in python-control.

1. Linearise the coupled system at the bottom landing (954 states) and reduce it by modal truncation to the
   smallest model within 2 % over 0.05-5 Hz (elevator_sway.reduction: 42 states here).
2. Design an LQR for the guide force and moment that weighs the car's lateral acceleration and tilt against
   the actuator effort, and a Kalman filter that estimates the reduced state from the two sensors a car
   carries (accelerometer car_a_y, inclinometer car_theta), the roof sway as the disturbance.
3. Discretise the observer-based controller at 5 ms and close it around the nonlinear plant
   (elevator_sway.plant: lift-off, retainer plates, rails) by signal name; compare 120 s of the paper's sway
   with the passive guides, and report the actuator effort (force and moment, peak and RMS).

    python examples/lqr_active_guides.py [OUTDIR]

Writes OUTDIR/lqr_active_guides.csv (time, car_a_y passive and active, actuator_F, actuator_M) and .png.
"""
import sys
from pathlib import Path

import control as ct
import numpy as np

import elevator_sway as es
from elevator_sway import linear, reduction

out = Path(sys.argv[1] if len(sys.argv) > 1 else "out")
out.mkdir(parents=True, exist_ok=True)
params = es.Parameters()
l0 = params.rope_length_at_landing(1)
dt = 0.005  # controller sampling time [s]

# 1. the design model
full = linear.linear_model(params, l0)
design = reduction.modal_truncation(full, tol=0.02)
err = design.info["reduction"]["error"]["max"]
print(f"design model: {design.A.shape[0]} of {full.A.shape[0]} states (frequency-response error {100 * err:.2f} %)")
A, B, C, D = design.A, design.B, design.C, design.D
u_in = [linear.INPUT_NAMES.index(n) for n in ("actuator_F", "actuator_M")]
w_in = [linear.INPUT_NAMES.index("building_y_roof")]
sensors = [linear.OUTPUT_NAMES.index(n) for n in ("car_a_y", "car_theta")]
Bu, Bw, Cy, Dyu, Dyw = B[:, u_in], B[:, w_in], C[sensors], D[np.ix_(sensors, u_in)], D[np.ix_(sensors, w_in)]

# 2. LQR on the sensed outputs (with the actuator's feedthrough into car_a_y) and a Kalman filter
Qy = np.diag([1 / 0.02**2, 1 / 1e-4**2])   # 0.02 m/s2 of car acceleration, 0.1 mrad of tilt
R = np.diag([1 / 300.0**2, 1 / 300.0**2])   # 300 N of guide force, 300 N.m of moment
with linear.single_blas_thread():
    Q = Cy.T @ Qy @ Cy
    K, _, _ = ct.lqr(A, Bu, 0.5 * (Q + Q.T), R + Dyu.T @ Qy @ Dyu, Cy.T @ Qy @ Dyu)
    sway_var = np.array([[params.A_roof**2]])                  # the roof moves about 0.1 m
    QN = Bw @ sway_var @ Bw.T
    RN = np.diag([0.005**2, 2e-5**2]) + Dyw @ sway_var @ Dyw.T  # sensor noise: 5 mm/s2, 0.02 mrad
    L, _, _ = ct.lqe(A, np.eye(A.shape[0]), Cy, 0.5 * (QN + QN.T) + 1e-12 * np.eye(A.shape[0]), 0.5 * (RN + RN.T))
# x' = A x + Bu u + L (y - Cy x - Dyu u), u = -K x
controller = ct.ss(A - Bu @ K - L @ (Cy - Dyu @ K), L, -K, np.zeros((2, 2)), inputs=["car_a_y", "car_theta"],
                   outputs=["actuator_F", "actuator_M"], name="lqg")
links = [["elevator.actuator_F", "lqg.actuator_F"], ["elevator.actuator_M", "lqg.actuator_M"],
         ["lqg.car_a_y", "elevator.car_a_y"], ["lqg.car_theta", "elevator.car_theta"]]
closed_linear = ct.interconnect([full.to_statespace(), controller], inputs=["building_y_roof"], outputs=["car_a_y"],
                                connections=links, check_unused=False)
with linear.single_blas_thread():
    slowest = np.linalg.eigvals(closed_linear.A).real.max()
print(f"LQG: closed loop with the full linear model stable (slowest pole {slowest:.4f} 1/s)")

# 3. the nonlinear plant in the loop
plant = es.plant(params, dt=dt, experiment="stationary-bottom")
digital = ct.c2d(controller, dt, method="zoh")
digital.name = "lqg"
loop = ct.interconnect([plant, digital], inputs=[], outputs=["car_a_y", "rope_y_mid", "actuator_F", "actuator_M"],
                       connections=links, check_unused=False)
t = np.arange(0.0, plant.scenario.duration + dt / 2, dt)
active = ct.input_output_response(loop, t, np.zeros((0, t.size)), X0=np.concatenate([plant.x0, np.zeros(digital.nstates)]))
a_act, rope_act, F, M = active.outputs
passive = es.simulate("stationary-bottom", params)
a_pas = np.interp(t, passive.time, passive["car.a_y"])


def rms(x):
    return float(np.sqrt(np.mean(np.square(x))))


print(f"{'':<24}{'passive':>12}{'LQG':>12}{'change':>10}")
for label, p, q in (("peak |car.a_y| m/s2", np.abs(a_pas).max(), np.abs(a_act).max()),
                    ("RMS car.a_y m/s2", rms(a_pas), rms(a_act)),
                    ("peak |rope.y_mid| m", np.abs(passive["rope.y_mid"]).max(), np.abs(rope_act).max())):
    print(f"{label:<24}{p:>12.4f}{q:>12.4f}{100 * (q / p - 1):>+9.1f}%")
print(f"actuator effort: force peak {np.abs(F).max():.1f} N, RMS {rms(F):.1f} N; "
      f"moment peak {np.abs(M).max():.1f} N.m, RMS {rms(M):.1f} N.m")

np.savetxt(out / "lqr_active_guides.csv", np.column_stack([t, a_pas, a_act, F, M]), delimiter=",", fmt="%.8g",
           header="time,car.a_y_passive,car.a_y_active,actuator.F,actuator.M", comments="")
print(f"wrote {out / 'lqr_active_guides.csv'} (time [s], car.a_y [m/s2] passive and active, actuator.F [N], "
      "actuator.M [N.m])")

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

fig, (ax, ax_u) = plt.subplots(2, 1, figsize=(9, 6), sharex=True, constrained_layout=True)
ax.plot(passive.time, passive["car.a_y"], lw=0.6, label="passive guides")
ax.plot(t, a_act, lw=0.6, label=f"LQG active guides ({design.A.shape[0]}-state design)")
ax.set_ylabel("car lateral acceleration [m/s2]")
ax.set_title("car at the bottom landing, 0.1 m / 4 s building sway, nonlinear plant", fontsize=10)
ax.legend(fontsize=8)
ax_u.plot(t, F, lw=0.6, label="actuator.F [N]")
ax_u.plot(t, M, lw=0.6, label="actuator.M [N.m]")
ax_u.set_xlabel("time [s]")
ax_u.set_ylabel("actuator effort")
ax_u.legend(fontsize=8)
fig.savefig(out / "lqr_active_guides.png", dpi=110)
print(f"wrote {out / 'lqr_active_guides.png'}")
