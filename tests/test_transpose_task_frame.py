"""The transpose-Jacobian law regulates the task's own frame, not the robot's tip."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

import opfric

from . import urdf_files


def _arm_with_two_tools(tmp_path):
    """A 3-joint chain whose last link carries tool0 (the tip) and tool1 beside it."""
    text = urdf_files.chain(3).replace(
        "</robot>",
        '<link name="tool1"/><joint name="tool1_joint" type="fixed"><parent link="l3"/>'
        '<child link="tool1"/><origin xyz="0.07 0 0.04"/></joint></robot>',
    )
    return opfric.load_robot(urdf_files.write(tmp_path, text), tip="tool0")


def test_transpose_law_uses_the_task_frame_jacobian(tmp_path):
    """tau = J_f' Kp (y_d - y_f) - Kv qd + g(q) with y_f, J_f those of the task's frame f."""
    robot = _arm_with_two_tools(tmp_path)
    task = opfric.PositionTask(robot, "xyz", frame="tool1")
    assert robot.model.frames[task.frame_id].name == "tool1"
    kp, kv = np.diag([200.0, 150.0, 100.0]), np.diag([4.0, 3.0, 2.0])
    ctrl = opfric.TransposeJacobianController(task, kp=kp, kv=kv, dt=1e-3)
    q_target = np.array([0.4, 0.6, -0.8])
    ctrl.set_target(task.state(q_target).y, q_guess=q_target)
    ctrl.reset(q_target)
    y_d = task.state(q_target).y
    model, data, fid = robot.model, robot.data, task.frame_id
    tip_id = model.getFrameId("tool0")
    rng = np.random.default_rng(3)
    gap = 0.0
    for _ in range(10):
        q = q_target + rng.normal(0.0, 0.2, 3)
        v = rng.normal(0.0, 0.5, 3)
        tau = ctrl.step(q, v)
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        jacobians = {
            f: pin.computeFrameJacobian(model, data, q, f, pin.LOCAL_WORLD_ALIGNED)[:3]
            for f in (fid, tip_id)
        }
        positions = {f: data.oMf[f].translation.copy() for f in (fid, tip_id)}
        g = pin.computeGeneralizedGravity(model, data, q)

        def law(f: int) -> np.ndarray:
            return jacobians[f].T @ kp @ (y_d - positions[f]) - kv @ v + g  # noqa: B023

        np.testing.assert_allclose(tau, law(fid), rtol=1e-9, atol=1e-9)
        gap = max(gap, float(np.abs(law(tip_id) - law(fid)).max()))
    assert gap > 1.0  # [N m]: the tip's law would be another torque
