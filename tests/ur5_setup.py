"""A ur5 pose move with Dahl friction, shared by the closed-loop, simulator, task and viz tests."""

from __future__ import annotations

import numpy as np

import opfric

START_ANGLES = [0.2, -1.2, 1.4, -1.3, -1.4, 0.3]  # [rad], away from singularities
GOAL_ANGLES = [0.5, -1.0, 1.1, -1.5, -1.2, 0.6]  # [rad]
FC = np.array([3.0, 3.0, 2.0, 0.5, 0.5, 0.5])  # [N m], assumed


def ur5_case(ur5, task=None):
    """``(ctrl, friction, q0, goal)``: Dahl observer at rate 60/s, Kp 60, Kv 25, target set.

    ``task`` defaults to ``PoseTask(ur5, "rpy")``; ``goal`` is the target configuration.
    """
    task = task if task is not None else opfric.PoseTask(ur5, orientation="rpy")
    friction = opfric.DahlFriction(sigma0=FC / 2e-3, fc=FC, fv=0.2 * FC)  # 2 mrad presliding
    q0, goal = ur5.q_from_angles(START_ANGLES), ur5.q_from_angles(GOAL_ANGLES)
    k0 = opfric.control.observer_gains_for_rate(ur5, q0, friction.sigma0, rate=60.0)
    ctrl = opfric.ResolvedAccelerationController(
        task, kp=60, kv=25, compensation=opfric.DahlObserver(friction, k0=k0), dt=1e-3
    )
    ctrl.set_target(task.output(goal), q_guess=goal)
    return ctrl, friction, q0, goal
