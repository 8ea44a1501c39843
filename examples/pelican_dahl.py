"""The paper's experiment: the Pelican arm, Dahl friction in the plant, the Dahl observer.

.venv/bin/python examples/pelican_dahl.py
"""

import opfric

robot = opfric.load_robot("pelican")
exp, fr = robot.info["experiment"], robot.info["friction"]  # robots/pelican/pelican.toml
task = opfric.PositionTask(robot, axes="xz")
q0 = task.inverse_kinematics(exp["start"], [0.5, 1.5])  # y(0) = (0.345, 0) m, q2 > 0

plant = opfric.DahlFriction(sigma0=fr["sigma0"], fc=fr["fc"], fv=fr["fv"])
observer = opfric.DahlObserver(plant, k0=exp["k0"])
ctrl = opfric.ResolvedAccelerationController(
    task, kp=exp["kp"], kv=exp["kv"], compensation=observer, dt=1e-3
)
ctrl.set_target(exp["target"], q_guess=q0)

traj = opfric.simulate(robot, ctrl, friction=plant, q0=q0, duration=exp["duration"])
m = traj.metrics()
print(f"final pose error {m.final_error:.2e} m; steady state y = {m.y_ss.round(5)} m")
print(f"observer: |z_hat - z| at the end = {abs(traj.z_hat[-1] - traj.z[-1]).max():.1e} rad")
