"""Task behaviour that mutation testing (docs/mutation.md) found unchecked: the advice a
task of the wrong size gives, and the roll-pitch-yaw hint of a failed inverse kinematics."""

from __future__ import annotations

import warnings

import numpy as np
import pinocchio as pin
import pytest

import opfric
from opfric.exceptions import (
    ChoiceError,
    GainError,
    InverseKinematicsError,
    RedundantRobotError,
    RepresentationSingularityError,
)
from opfric.tasks import task_from_settings
from opfric.tasks.joint import JointTask
from opfric.tasks.position import motion_axes

ROTVEC_ADVICE = (
    "a representation singularity, not the arm's; use PoseTask(robot, "
    "orientation='rotvec', reference=<the target's rotation>)"
)


def test_a_pose_task_on_three_joints_suggests_a_position_task():
    z1 = opfric.load_robot(
        "z1", tip="link06", locked_joints=["joint4", "joint5", "joint6", "jointGripper"]
    )
    assert z1.nv == 3
    with pytest.raises(RedundantRobotError) as info:
        opfric.PoseTask(z1)
    assert str(info.value).endswith("take a position task, e.g. PositionTask(robot, axes='xyz')")


@pytest.mark.parametrize("locked", [["joint5", "joint6"], ["joint6"]])
def test_a_pose_task_on_four_or_five_joints_says_lock_down_to_three(locked):
    z1 = opfric.load_robot("z1", tip="link06", locked_joints=[*locked, "jointGripper"])
    assert z1.nv == 6 - len(locked)
    with pytest.raises(RedundantRobotError) as info:
        opfric.PoseTask(z1)
    assert str(info.value).endswith("lock joints down to 3 for a PositionTask(robot, axes='xyz')")


def test_a_six_joint_arm_asked_for_a_position_is_told_to_take_a_pose(ur5):
    """A position task leaves a 6-joint arm redundant: a controller without a posture says
    so, and names the square task as the other way out."""
    task = opfric.PositionTask(ur5, axes="xyz")
    with pytest.raises(RedundantRobotError) as info:
        opfric.ResolvedAccelerationController(task, kp=100.0, kv=20.0)
    assert str(info.value).endswith("; or take PoseTask(robot) for a 6-joint arm")


@pytest.mark.parametrize("make", [opfric.PoseTask, lambda r, **kw: opfric.PositionTask(r, **kw)])
def test_the_advice_names_the_axes_of_the_tasks_own_frame(pelican, make):
    """The advice is about the frame the task was given: the Pelican's ``link1`` frame sits
    on the shoulder axis and does not move in the tip's x-z plane."""
    frame_axes = motion_axes(pelican, 2, frame_id=pelican.frame_id("link1"))
    assert frame_axes != motion_axes(pelican, 2) == "xz"  # the test tells the frames apart
    with pytest.raises(RedundantRobotError) as info:
        make(pelican, frame="link1")
    assert f"PositionTask(robot, axes={frame_axes!r})" in str(info.value)


def _pitch(robot: opfric.Robot, q: np.ndarray, frame: str | None = None) -> float:
    fid = robot.frame_id(frame) if frame is not None else None
    return float(pin.rpy.matrixToRpy(robot.frame_terms(q, None, fid).rotation)[1])


def _configuration_with_pitch_near_half_pi(
    robot: opfric.Robot, frame: str | None = None, *, below: float = 0.05
) -> np.ndarray:
    """A seeded configuration whose frame (default: the tip) has |cos(pitch)| < below."""
    rng = np.random.default_rng(7)
    for _ in range(50_000):
        q = robot.random_configuration(rng)
        if abs(np.cos(_pitch(robot, q, frame))) < below:
            return q
    raise AssertionError("no configuration near pitch +-pi/2 found")


def test_the_rpy_hint_names_the_pitch_nearer_to_half_pi(ur5):
    """The hint of :meth:`PoseTask.inverse_kinematics_hint` looks at the target's pitch and
    the last iterate's, and names the one nearer to +-pi/2 (where E(rpy) is singular)."""
    task = opfric.PoseTask(ur5, orientation="rpy")
    q_near = _configuration_with_pitch_near_half_pi(ur5)
    pitch_near = _pitch(ur5, q_near)
    q_far = ur5.q_from_angles([0.3, -1.2, 1.1, 0.2, 0.4, 0.1])
    far = task.output(q_far)
    assert abs(np.cos(far[4])) > 0.5

    # target far from the singularity, last iterate near it: the iterate's pitch is named
    hint = task.inverse_kinematics_hint(far, q_near)
    assert hint == (
        f"pitch {pitch_near:.4f} rad is near +-pi/2, where roll-pitch-yaw angles are "
        "singular: " + ROTVEC_ADVICE
    )
    # target near it, last iterate far: the target's pitch is named
    near = far.copy()
    near[4] = np.pi / 2 - 0.03
    hint = task.inverse_kinematics_hint(near, q_far)
    assert hint is not None
    assert hint.startswith(f"pitch {near[4]:.4f} rad is near +-pi/2")
    # both far: no hint (the usual advice of InverseKinematicsError stands)
    assert task.inverse_kinematics_hint(far, q_far) is None
    # rotation vectors have no such singularity
    rotvec = opfric.PoseTask(ur5, orientation="rotvec")
    assert rotvec.inverse_kinematics_hint(near, q_near) is None


def test_the_log3_series_is_exact_to_float64_up_to_its_limit():
    """Below 0.1 rad ``a(t)`` comes from its series, which is exact to float64 there: a
    wrong sign or coefficient in its last term shows at t = 0.0999 (5e-15 relative)."""
    from opfric.tasks.pose import _log3_coefficient

    from .test_tasks import _log3_coefficient_exact

    for t in (0.0999, 0.09):
        a, _ = _log3_coefficient(t)
        np.testing.assert_allclose(a, _log3_coefficient_exact(t)[0], rtol=1e-15)


def test_log3_jacobian_dot_at_the_identity_is_half_the_rate_cross():
    """At theta = 0, Jlog3 = I + [theta]x / 2 + a [theta]x^2 has the derivative
    [theta_dot]x / 2 (a(0) = 1/12 multiplies terms that vanish there), a finite difference
    agrees."""
    from opfric.tasks.pose import _skew, log3_jacobian, log3_jacobian_dot

    theta_dot = np.array([0.3, -0.7, 0.2])
    expected = 0.5 * _skew(theta_dot)
    np.testing.assert_allclose(log3_jacobian_dot(np.zeros(3), theta_dot), expected, atol=1e-15)
    h = 1e-7
    fd = (log3_jacobian(h * theta_dot) - log3_jacobian(-h * theta_dot)) / (2 * h)
    np.testing.assert_allclose(expected, fd, atol=1e-8)


def test_a_scaled_identity_is_not_a_rotation(ur5):
    with pytest.raises(GainError, match="rotation matrix"):
        opfric.PoseTask(ur5, orientation="rotvec", reference=0.9 * np.eye(3))


def test_pose_task_defaults_and_its_own_frame(ur5, rng):
    task = opfric.PoseTask(ur5)
    assert task.settings()["max_condition"] == 1e4
    assert task.frame == ur5.tip
    wrist = opfric.PoseTask(ur5, frame="wrist_3_link")
    assert wrist.frame == "wrist_3_link"
    q = ur5.random_configuration(rng)
    np.testing.assert_allclose(
        wrist.output(q)[:3], ur5.frame_terms(q, None, ur5.frame_id("wrist_3_link")).position
    )
    assert not np.allclose(wrist.output(q)[:3], task.output(q)[:3])


@pytest.mark.parametrize("orientation", ["rpy", "rotvec"])
def test_a_state_without_velocity_has_no_jacobian_dot(ur5, rng, orientation):
    task = opfric.PoseTask(ur5, orientation=orientation)
    q = ur5.random_configuration(rng)
    assert task.state(q).jacobian_dot is None
    assert task.state(q, np.zeros(6)).jacobian_dot is not None


def test_the_rotation_vector_is_singular_within_2_pi_over_max_condition_of_pi(ur5, rng):
    """log3 is singular at |theta| = pi; the task refuses angles closer to pi than
    ``2 pi / max_condition`` (where cond(Jlog3) passes max_condition)."""
    q = ur5.random_configuration(rng)
    R = ur5.frame_terms(q).rotation
    axis = np.array([1.0, 2.0, -2.0]) / 3.0
    margin = 2 * np.pi / 1e4  # [rad]
    for gap, singular in ((0.75 * margin, True), (1.25 * margin, False)):
        reference = R @ pin.exp3(axis * (np.pi - gap)).T  # R_ref' R = exp3((pi - gap) axis)
        task = opfric.PoseTask(ur5, orientation="rotvec", reference=reference)
        if singular:
            with pytest.raises(RepresentationSingularityError):
                task.output(q)
        else:
            assert np.linalg.norm(task.output(q)[3:]) == pytest.approx(np.pi - gap, abs=1e-9)


@pytest.mark.parametrize("method", ["evaluate", "error"])
def test_a_pose_task_with_its_own_maths_is_not_compiled(ur5, method):
    def replaced(self, *args):
        return getattr(opfric.PoseTask, method)(self, *args)

    sub = type(f"Own{method.title()}", (opfric.PoseTask,), {method: replaced})
    assert opfric.PoseTask(ur5).kernel_spec() is not None
    assert sub(ur5).kernel_spec() is None


def test_a_position_task_rebuilt_without_axes_takes_all_three(z1_3dof):
    task = task_from_settings(z1_3dof, {"kind": "position"})
    assert task.axes == "xyz"


def _solve(task, target, q0, k):
    """``(q, None)`` when inverse kinematics converges in ``k`` iterations, else
    ``(None, the InverseKinematicsError)``."""
    try:
        return task.inverse_kinematics(target, q0, max_iterations=k), None
    except InverseKinematicsError as exc:
        return None, exc


def test_inverse_kinematics_takes_one_newton_step_per_iteration(pelican):
    """From the same start, ``max_iterations = k`` allows k damped Newton steps: the
    residual falls step by step, the error reports the iterations spent, and the smallest
    k that converges returns a configuration on the target."""
    task = opfric.PositionTask(pelican, axes="xz")
    q0 = np.array([0.3, 1.2])
    target = task.output(np.array([-0.6, 0.9]))
    residuals = [float(np.linalg.norm(target - task.output(q0)))]
    for k in range(1, 40):
        q, failure = _solve(task, target, q0, k)
        if failure is None:
            break
        assert failure.iterations == k
        assert failure.residual < residuals[-1]  # every iteration took a step that helped
        residuals.append(failure.residual)
    assert len(residuals) > 3  # the test needs several steps to mean anything
    np.testing.assert_allclose(task.output(q), target, atol=1e-10)


def test_inverse_kinematics_gives_up_once_no_step_helps(pelican):
    """An unreachable target: the damping grows tenfold after each failed step and the
    search stops past 1e8, long before the default 200 iterations."""
    task = opfric.PositionTask(pelican, axes="xz")
    with pytest.raises(InverseKinematicsError) as info:
        task.inverse_kinematics([0.9, 0.0], [0.5, 1.0])
    assert info.value.iterations < 200


def test_inverse_kinematics_starts_from_neutral_without_a_guess(pelican):
    task = opfric.PositionTask(pelican, axes="xz")
    target = task.output(np.array([0.4, 1.0]))
    q = task.inverse_kinematics(target)
    np.testing.assert_allclose(q, task.inverse_kinematics(target, pelican.neutral()))
    np.testing.assert_allclose(task.output(q), target, atol=1e-10)


def test_inverse_kinematics_of_a_frame_other_than_the_tip(ur5):
    wrist = opfric.PoseTask(ur5, frame="wrist_3_link")
    goal = ur5.q_from_angles([0.3, -1.2, 1.1, 0.2, 0.4, 0.1])
    start = ur5.q_from_angles([0.2, -1.0, 1.0, 0.3, 0.5, 0.2])
    q = wrist.inverse_kinematics(wrist.output(goal), start)
    np.testing.assert_allclose(wrist.output(q), wrist.output(goal), atol=1e-9)


def test_a_zero_row_makes_the_condition_number_infinite_without_a_warning(pelican):
    """The Pelican moves in the x-z plane: its y row is exactly zero."""
    task = opfric.PositionTask(pelican, axes="xy")
    state = task.state([0.3, 0.8])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert task.condition_number(state) == np.inf


def test_max_condition_one_is_the_smallest_allowed(pelican):
    assert opfric.PositionTask(pelican, axes="xz", max_condition=1).max_condition == 1.0
    assert opfric.PositionTask(pelican, axes="xz").settings()["max_condition"] == 1e4
    with pytest.raises(GainError, match="max_condition must be a number >= 1"):
        opfric.PositionTask(pelican, axes="xz", max_condition=0.99)


def test_empty_axes_are_refused(pelican):
    with pytest.raises(ChoiceError, match="axes"):
        opfric.PositionTask(pelican, axes="")


def test_a_position_task_with_its_own_error_is_not_compiled(pelican):
    def error(self, y_desired, y):
        return opfric.PositionTask.error(self, y_desired, y)

    sub = type("OwnError", (opfric.PositionTask,), {"error": error})
    assert opfric.PositionTask(pelican, axes="xz").kernel_spec() is not None
    assert sub(pelican, axes="xz").kernel_spec() is None


def test_the_rpy_hint_names_the_nearer_of_two_pitches_both_near_half_pi(ur5):
    task = opfric.PoseTask(ur5, orientation="rpy")
    q_last = _configuration_with_pitch_near_half_pi(ur5, below=0.02)
    target = task.output(ur5.q_from_angles([0.3, -1.2, 1.1, 0.2, 0.4, 0.1]))
    target[4] = np.arccos(0.08)  # near too, but less so than the last iterate
    hint = task.inverse_kinematics_hint(target, q_last)
    assert hint is not None
    assert hint.startswith(f"pitch {_pitch(ur5, q_last):.4f} rad is near +-pi/2")


def test_the_rpy_hint_reads_the_pitch_of_the_tasks_own_frame(ur5):
    """The wrist_2_link frame turns with joints 1-5 only: near its singular pitch the
    tip's pitch is not (joint 6 turns tool0), and the hint is about the wrist's."""
    wrist = opfric.PoseTask(ur5, orientation="rpy", frame="wrist_2_link")
    q = _configuration_with_pitch_near_half_pi(ur5, "wrist_2_link")
    assert abs(np.cos(_pitch(ur5, q))) > 0.1  # the tip's pitch tells the frames apart
    far = wrist.output(ur5.q_from_angles([0.3, -1.2, 1.1, 0.2, 0.4, 0.1]))
    assert abs(np.cos(far[4])) > 0.5
    hint = wrist.inverse_kinematics_hint(far, q)
    assert hint is not None
    assert hint.startswith(f"pitch {_pitch(ur5, q, 'wrist_2_link'):.4f} rad")


def test_the_joint_task_wraps_exactly_the_continuous_joints(kinova):
    """kinova's joints 1, 4 and 6 are continuous (cos, sin): their velocity indices."""
    task = JointTask(kinova)
    assert task.angular == (0, 3, 5)
    q = kinova.neutral()
    at_rest = task.state(q)
    assert at_rest.jacobian_dot is None  # no velocity given, no dJ/dt
    moving = task.state(q, np.ones(kinova.nv))
    np.testing.assert_array_equal(moving.jacobian_dot, np.zeros((6, 6)))
    np.testing.assert_array_equal(moving.geometric, np.eye(6))
