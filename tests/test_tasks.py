"""Task outputs: analytical Jacobians and their time derivative against finite differences."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import opfric
from opfric.exceptions import (
    ChoiceError,
    GainError,
    InvalidInputError,
    InverseKinematicsError,
    KinematicSingularityError,
    RedundantRobotError,
    RepresentationSingularityError,
    ShapeError,
    WrongTypeError,
)
from opfric.robot import FrameTerms
from opfric.tasks.pose import rpy_rate_matrix, rpy_rate_matrix_inverse

from .ur5_setup import GOAL_ANGLES, ur5_case

EPS = 1e-6
#: the largest finite-difference errors seen, reported at the end of the session
LARGEST_ERROR: dict[str, float] = {}

CASES = {
    "pelican-position-xz": ("pelican", lambda r: opfric.PositionTask(r, axes="xz")),
    "ur5-pose-rpy": ("ur5", lambda r: opfric.PoseTask(r, orientation="rpy")),
    "kinova-pose-rpy": ("kinova", lambda r: opfric.PoseTask(r)),
    "ur5-pose-rotvec": (
        "ur5",
        lambda r: opfric.PoseTask(
            r, orientation="rotvec", reference=pin.rpy.rpyToMatrix(0.3, -0.2, 1.0)
        ),
    ),
    "kinova-pose-rotvec": ("kinova", lambda r: opfric.PoseTask(r, orientation="rotvec")),
    "z1-position-xyz": ("z1_3dof", lambda r: opfric.PositionTask(r, axes="xyz")),
}


@pytest.fixture(params=sorted(CASES))
def case(request):
    robot_fixture, make = CASES[request.param]
    robot = request.getfixturevalue(robot_fixture)
    return request.param, robot, make(robot)


def _regular_configurations(task, rng, n):
    """Seeded random configurations away from kinematic and representation singularities."""
    out = []
    while len(out) < n:
        q = task.robot.random_configuration(rng, margin=0.05)
        try:
            state = task.state(q)
        except RepresentationSingularityError:
            continue
        if task.condition_number(state) > 200:
            continue
        if getattr(task, "orientation", None) == "rotvec" and np.linalg.norm(state.y[3:]) > 2.8:
            continue  # far from the representation singularity at pi
        if len(task.angular) and abs(np.cos(state.y[4])) < 0.2:
            continue
        # stay away from the +-pi wrap of roll and yaw so differences are smooth
        if len(task.angular) and np.any(np.abs(state.y[[3, 5]]) > np.pi - 0.05):
            continue
        out.append(q)
    return out


def _record(key, err):
    LARGEST_ERROR[key] = max(LARGEST_ERROR.get(key, 0.0), err)


def test_jacobian_matches_finite_differences(case, rng):
    name, robot, task = case
    for q in _regular_configurations(task, rng, 20):
        J = task.jacobian(q)
        fd = np.empty_like(J)
        for k in range(robot.nv):
            dq = np.zeros(robot.nv)
            dq[k] = EPS
            y_plus = task.output(pin.integrate(robot.model, q, dq))
            y_minus = task.output(pin.integrate(robot.model, q, -dq))
            fd[:, k] = task.error(y_plus, y_minus) / (2 * EPS)
        err = float(np.abs(J - fd).max())
        _record(f"J {name}", err)
        assert err < 1e-7, (name, q)


def test_jacobian_dot_matches_finite_differences_of_jacobian(case, rng):
    name, robot, task = case
    for q in _regular_configurations(task, rng, 20):
        v = rng.uniform(-1.5, 1.5, robot.nv)
        jdot = task.jacobian_dot(q, v)
        j_plus = task.jacobian(pin.integrate(robot.model, q, EPS * v))
        j_minus = task.jacobian(pin.integrate(robot.model, q, -EPS * v))
        fd = (j_plus - j_minus) / (2 * EPS)
        err = float(np.abs(jdot - fd).max())
        _record(f"Jdot {name}", err)
        assert err < 1e-6 * max(1.0, float(np.abs(fd).max())), (name, q, v)
        assert np.abs(fd).max() > 1e-3  # not a vacuous comparison


def test_inverse_kinematics_round_trip(case, rng):
    _name, robot, task = case
    configurations = _regular_configurations(task, rng, 6)
    for q_true, q_guess in zip(configurations[:3], configurations[3:], strict=True):
        y = task.output(q_true)
        # start near the answer so the same branch is found, then check the output only
        start = robot.integrate(q_true, 0.1 * robot.angles_from_q(q_guess) / np.pi)
        q = task.inverse_kinematics(y, start)
        np.testing.assert_allclose(task.error(y, task.output(q)), 0.0, atol=1e-9)


def test_pelican_ik_finds_the_papers_start(pelican):
    task = opfric.PositionTask(pelican, axes="xz")
    q = task.inverse_kinematics([0.345, 0.0], [0.5, 1.5])
    np.testing.assert_allclose(
        q, [np.arcsin(0.345 / 0.52), np.pi - 2 * np.arcsin(0.345 / 0.52)], atol=1e-9
    )
    assert abs(q[0] - 0.7254) < 1e-4
    assert abs(q[1] - 1.6908) < 1e-4


def test_rpy_rate_matrix_maps_rpy_rates_to_world_angular_velocity(rng):
    for _ in range(20):
        rpy, rpy_dot = rng.uniform(-1.2, 1.2, 3), rng.normal(size=3)
        eps = 1e-6
        r_plus = pin.rpy.rpyToMatrix(rpy + eps * rpy_dot)
        r_minus = pin.rpy.rpyToMatrix(rpy - eps * rpy_dot)
        rdot = (r_plus - r_minus) / (2 * eps)
        omega_hat = rdot @ pin.rpy.rpyToMatrix(rpy).T
        omega = np.array([omega_hat[2, 1], omega_hat[0, 2], omega_hat[1, 0]])
        np.testing.assert_allclose(rpy_rate_matrix(rpy) @ rpy_dot, omega, atol=1e-8)
        np.testing.assert_allclose(
            rpy_rate_matrix_inverse(rpy) @ rpy_rate_matrix(rpy), np.eye(3), atol=1e-12
        )


# --- bad input and singularities -------------------------------------------------------


def test_a_redundant_controller_needs_a_posture(ur5):
    """A task of fewer outputs than joints is a task; the controllers refuse it without a
    posture, naming posture= and --lock."""
    xarm7 = opfric.load_robot("xarm7")
    tasks = [opfric.PoseTask(xarm7), opfric.PositionTask(ur5, axes="xyz")]
    for task in tasks:
        assert task.dim < task.robot.nv
        for law in (opfric.ResolvedAccelerationController, opfric.TransposeJacobianController):
            with pytest.raises(
                RedundantRobotError, match=r"nv = [67].*posture=opfric\.Posture.*--lock"
            ):
                law(task, kp=10.0, kv=5.0)
    square = opfric.PoseTask(ur5)
    with pytest.raises(InvalidInputError, match=r"posture= is for a redundant arm"):
        opfric.ResolvedAccelerationController(
            square, kp=10.0, kv=5.0, posture=opfric.Posture(ur5.neutral(), kp=1.0, kv=1.0)
        )
    with pytest.raises(WrongTypeError, match=r"posture must be a Posture"):
        opfric.ResolvedAccelerationController(tasks[1], kp=10.0, kv=5.0, posture="rest")


def test_bad_task_options(pelican, ur5):
    with pytest.raises(ChoiceError, match=r"axes 'xw'.*'xz'"):
        opfric.PositionTask(pelican, axes="xw")
    with pytest.raises(ChoiceError, match=r"orientation 'euler'.*'rpy'"):
        opfric.PoseTask(ur5, orientation="euler")
    task = opfric.PositionTask(pelican, axes="xz")
    with pytest.raises(ShapeError, match="q has shape"):
        task.output([0.1])
    with pytest.raises(ShapeError, match=r"y has shape \(3,\)"):
        task.inverse_kinematics([0.1, 0.2, 0.3])


def test_kinematic_singularity_carries_q_and_condition(pelican):
    task = opfric.PositionTask(pelican, axes="xz", max_condition=1e3)
    task.check([0.3, 1.0])  # regular
    with pytest.raises(KinematicSingularityError) as info:
        task.check([0.3, 1e-5])  # elbow stretched: det J = l1 l2 sin q2 ~ 0
    assert info.value.condition_number > 1e3
    assert info.value.q == [0.3, 1e-5]
    assert "kinematic singularity at q = [0.3, 1e-05]" in str(info.value)


def test_unreachable_target(pelican):
    task = opfric.PositionTask(pelican, axes="xz")
    with pytest.raises(InverseKinematicsError, match=r"did not reach y = \[0.9, 0.0\]"):
        task.inverse_kinematics([0.9, 0.0], [0.5, 1.0])


def test_representation_singularity(ur5):
    task = opfric.PoseTask(ur5, max_condition=1e4)
    rotation = pin.rpy.rpyToMatrix(0.2, np.pi / 2, 0.1)
    terms = FrameTerms(np.zeros(3), rotation, np.eye(6), None, None)
    with pytest.raises(RepresentationSingularityError, match=r"representation \(pitch = 1.5708"):
        task.evaluate(terms)


@pytest.mark.parametrize("scale", [1e-5, 1e-2, 0.5, 2.0, 3.0])
def test_log3_jacobian_and_its_derivative(scale, rng):
    from opfric.tasks.pose import log3_jacobian, log3_jacobian_dot

    for _ in range(10):
        axis = rng.normal(size=3)
        theta = scale * axis / np.linalg.norm(axis)
        np.testing.assert_allclose(log3_jacobian(theta), pin.Jlog3(pin.exp3(theta)), atol=1e-9)
        theta_dot = rng.normal(size=3)
        h = 1e-6
        fd = (log3_jacobian(theta + h * theta_dot) - log3_jacobian(theta - h * theta_dot)) / (2 * h)
        np.testing.assert_allclose(log3_jacobian_dot(theta, theta_dot), fd, atol=1e-7)


def test_rotvec_output_is_relative_to_the_reference(ur5, rng):
    q = ur5.random_configuration(rng)
    R = ur5.frame_terms(q).rotation
    task = opfric.PoseTask(ur5, orientation="rotvec", reference=R)
    np.testing.assert_allclose(task.output(q)[3:], 0.0, atol=1e-9)  # at its reference
    assert task.kernel_spec() is None  # the NumPy path
    with pytest.raises(RepresentationSingularityError, match=r"rotation angle 3\.14"):
        opfric.PoseTask(
            ur5, orientation="rotvec", reference=R @ pin.exp3(np.array([np.pi, 0.0, 0.0]))
        ).output(q)


def test_rotvec_options_are_checked(ur5):
    with pytest.raises(GainError, match=r"reference must be a 3 x 3 rotation matrix \(R' R = I\)"):
        opfric.PoseTask(ur5, orientation="rotvec", reference=np.ones((3, 3)))
    with pytest.raises(opfric.exceptions.InvalidInputError, match="reference= is for"):
        opfric.PoseTask(ur5, orientation="rpy", reference=np.eye(3))
    with pytest.raises(ShapeError, match=r"reference has shape \(2, 2\); expected \(3, 3\)"):
        opfric.PoseTask(ur5, orientation="rotvec", reference=np.eye(2))
    with pytest.raises(GainError, match=r"reference must be a 3 x 3 rotation matrix \(R' R"):
        opfric.PoseTask(ur5, orientation="rotvec", reference=np.full((3, 3), np.nan))
    with pytest.raises(WrongTypeError, match="reference must be a 3 x 3 rotation matrix"):
        opfric.PoseTask(ur5, orientation="rotvec", reference="eye")


@pytest.mark.parametrize("reflection", [np.diag([1.0, 1.0, -1.0]), -np.eye(3)])
def test_rotvec_reference_with_determinant_minus_one_is_refused(ur5, reflection):
    # orthonormal, so R' R = I holds: only the determinant tells a reflection
    np.testing.assert_allclose(reflection.T @ reflection, np.eye(3))
    with pytest.raises(GainError, match=r"proper rotation \(determinant \+1\), not a reflection"):
        opfric.PoseTask(ur5, orientation="rotvec", reference=reflection)


def test_task_of_a_wrong_robot_type_is_refused(pelican):
    for bad in (None, "pelican", 3, pelican.model):
        with pytest.raises(
            WrongTypeError, match=r"robot must be a Robot \(from opfric.load_robot\)"
        ):
            opfric.PositionTask(bad, axes="xz")
        with pytest.raises(WrongTypeError, match="robot must be a Robot"):
            opfric.PoseTask(bad)
    with pytest.raises(WrongTypeError, match="frame must be a frame name"):
        opfric.PositionTask(pelican, axes="xz", frame=3)
    with pytest.raises(GainError, match="max_condition must be a number >= 1"):
        opfric.PositionTask(pelican, axes="xz", max_condition=0.5)


def test_too_few_joints_suggests_a_task_of_the_arms_size(pelican, z1_3dof):
    with pytest.raises(RedundantRobotError) as info:
        opfric.PositionTask(pelican, axes="xyz")
    message = str(info.value)
    assert "the arm has too few joints" in message
    assert "lock" not in message  # locking joints cannot add any
    assert "PositionTask(robot, axes='xz')" in message  # the Pelican moves in the x-z plane
    with pytest.raises(RedundantRobotError, match=r"too few joints.*axes='xz'"):
        opfric.PoseTask(pelican)
    with pytest.raises(RedundantRobotError, match=r"too few joints.*axes='xyz'"):
        opfric.PoseTask(z1_3dof)


def test_too_many_joints_says_how_many_to_lock(ur5):
    """A position task on a 6-joint arm is a task; its controller without a posture names
    the posture, how many joints to lock, and the task of the arm's size."""
    task = opfric.PositionTask(ur5, axes="xyz")
    with pytest.raises(
        RedundantRobotError, match=r"posture=opfric\.Posture.*lock 3 joints.*PoseTask\(robot\)"
    ):
        opfric.ResolvedAccelerationController(task, kp=10.0, kv=5.0)


def test_inverse_kinematics_options_are_checked(pelican):
    task = opfric.PositionTask(pelican, axes="xz")
    with pytest.raises(GainError, match="tol must be a positive number; got 'a'"):
        task.inverse_kinematics([0.1, 0.3], tol="a")
    with pytest.raises(GainError, match="tol must be a positive number; got"):
        task.inverse_kinematics([0.1, 0.3], tol=1 + 2j)
    for bad in (0, 10**400, 2.5):
        with pytest.raises(GainError, match=r"max_iterations must be an integer in \[1, 1000000\]"):
            task.inverse_kinematics([0.1, 0.3], max_iterations=bad)
    with pytest.raises(WrongTypeError, match=r"v must be a vector of \d numbers"):
        task.jacobian_dot([0.3, 1.0], None)
    with pytest.raises(WrongTypeError, match="q_guess must be a configuration"):
        task.inverse_kinematics([0.1, 0.3], "ab")


def test_inverse_kinematics_near_pitch_half_pi_names_the_rpy_singularity(ur5):
    task = opfric.PoseTask(ur5, orientation="rpy")
    q = ur5.q_from_angles(GOAL_ANGLES)
    target = task.output(q)
    target[4] = np.pi / 2 - 1e-5  # inside the band where cond(E) exceeds max_condition
    with pytest.raises(InverseKinematicsError) as info:
        task.inverse_kinematics(target, q)
    message = str(info.value)
    assert "pitch 1.5708 rad is near +-pi/2" in message
    assert "representation singularity" in message
    assert "orientation='rotvec'" in message
    # the same target, as a rotation vector relative to its own orientation, is reachable
    R = pin.rpy.rpyToMatrix(*target[3:])
    rotvec = opfric.PoseTask(ur5, orientation="rotvec", reference=R)
    q_found = rotvec.inverse_kinematics(np.concatenate([target[:3], np.zeros(3)]), q)
    np.testing.assert_allclose(ur5.frame_terms(q_found).rotation, R, atol=1e-8)


def test_inverse_kinematics_far_from_the_singularity_gives_the_usual_advice(pelican):
    task = opfric.PositionTask(pelican, axes="xz")
    with pytest.raises(InverseKinematicsError, match=r"target unreachable, or start from"):
        task.inverse_kinematics([0.9, 0.0], [0.5, 1.0])


def _log3_coefficient_exact(t: float) -> tuple[float, float]:
    """a(t) = 1/t^2 - (1 + cos t) / (2 t sin t) and da/dt, to 40 digits (closed form in
    decimal arithmetic, the derivative by a central difference of step 1e-15)."""
    from decimal import Decimal, getcontext

    getcontext().prec = 60

    def cos_sin(x: Decimal) -> tuple[Decimal, Decimal]:
        c, s, term, k = Decimal(1), x, Decimal(1), 1
        while abs(term) > Decimal(10) ** -58:
            term *= -x * x / ((2 * k - 1) * (2 * k))
            c += term
            k += 1
        term, k = x, 1
        while abs(term) > Decimal(10) ** -58:
            term *= -x * x / ((2 * k) * (2 * k + 1))
            s += term
            k += 1
        return c, s

    def a(x: Decimal) -> Decimal:
        c, s = cos_sin(x)
        return 1 / (x * x) - (1 + c) / (2 * x * s)

    x, h = Decimal(t), Decimal("1e-15")
    return float(a(x)), float((a(x + h) - a(x - h)) / (2 * h))


@pytest.mark.parametrize("t", [1e-7, 1e-5, 3e-4, 9.99e-4, 1e-3, 0.05, 0.0999, 0.1, 0.3, 2.0])
def test_log3_coefficient_matches_its_closed_form_on_both_sides_of_the_series(t):
    from opfric.tasks.pose import _LOG3_SERIES_BELOW, _log3_coefficient

    a, da = _log3_coefficient(t)
    a_exact, da_exact = _log3_coefficient_exact(t)
    series = t < _LOG3_SERIES_BELOW
    # the series is exact to float64 there; the closed form in float64 loses about
    # 12 eps / t^2 (a) and 720 eps / t^4 (da/dt) to cancellation
    np.testing.assert_allclose(a, a_exact, rtol=1e-14 if series else 1e-12)
    np.testing.assert_allclose(da, da_exact, rtol=1e-12 if series else 1e-8)


@pytest.mark.parametrize("scale", [1e-4, 5e-4, 9e-4])
def test_log3_jacobian_dot_below_the_series_switch(scale, rng):
    """Finite differences of Jlog3 at |theta| < 1e-3, where the series is used; the
    difference is taken with the closed form's own points kept in the series range."""
    from opfric.tasks.pose import log3_jacobian, log3_jacobian_dot

    for _ in range(10):
        axis = rng.normal(size=3)
        theta = scale * axis / np.linalg.norm(axis)
        theta_dot = rng.normal(size=3)
        h = 1e-6  # theta +- h theta_dot stays below 1e-3: the series on both sides
        fd = (log3_jacobian(theta + h * theta_dot) - log3_jacobian(theta - h * theta_dot)) / (2 * h)
        np.testing.assert_allclose(log3_jacobian_dot(theta, theta_dot), fd, atol=1e-8)


def test_ur5_regulates_with_the_rotation_vector(ur5):
    goal = ur5.q_from_angles(GOAL_ANGLES)
    task = opfric.PoseTask(
        ur5, orientation="rotvec", reference=ur5.frame_terms(goal).rotation
    )  # the target's orientation: y_d = (p_d, 0), far from the singularity at pi
    ctrl, plant, q0, _ = ur5_case(ur5, task)
    assert ctrl.backend == "numpy"
    traj = opfric.simulate(ur5, ctrl, friction=plant, q0=q0, duration=4.0)
    e = traj.error[-1]
    assert np.abs(e[:3]).max() < 1e-4
    assert np.abs(e[3:]).max() < 1e-3
