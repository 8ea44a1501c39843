"""Pose regulation (position + roll-pitch-yaw) of a ur5 with Dahl friction at its joints.

.venv/bin/python examples/ur5_pose.py
"""

import numpy as np

import opfric

robot = opfric.load_robot("ur5")  # from example-robot-data, on disk
task = opfric.PoseTask(robot, orientation="rpy")
fc = np.array([3.0, 3.0, 2.0, 0.5, 0.5, 0.5])  # [N m], assumed
plant = opfric.DahlFriction(sigma0=fc / 2e-3, fc=fc, fv=0.2 * fc)  # 2 mrad presliding

q0 = robot.q_from_angles([0.2, -1.2, 1.4, -1.3, -1.4, 0.3])
goal = robot.q_from_angles([0.5, -1.0, 1.1, -1.5, -1.2, 0.6])
k0 = opfric.control.observer_gains_for_rate(robot, q0, plant.sigma0, rate=60.0)
ctrl = opfric.ResolvedAccelerationController(
    task, kp=60.0, kv=25.0, compensation=opfric.DahlObserver(plant, k0=k0)
)
ctrl.set_target(task.output(goal), q_guess=goal)

traj = opfric.simulate(robot, ctrl, friction=plant, q0=q0, duration=4.0)
e = traj.error[-1]
print(
    f"final position error {np.abs(e[:3]).max():.1e} m, orientation {np.abs(e[3:]).max():.1e} rad"
)
