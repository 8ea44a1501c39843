"""References y_d(t): the minimum-jerk move and spline, on the rotation for orientations.

Derivatives are checked against central differences on seeded random paths, the
orientation path against the geodesic it must be, the roll-pitch-yaw and rotation-vector
versions of one rotation path against each other (through the tasks' output maps), and
the tracking laws of docs/theory.md, "Tracking", against their error dynamics.
"""

from __future__ import annotations

import tracemalloc

import numpy as np
import pinocchio as pin
import pytest
from numba import njit

import opfric
from opfric.exceptions import (
    GainError,
    InvalidInputError,
    NonFiniteError,
    ReferencePathError,
    ShapeError,
    WrongTypeError,
)
from opfric.references import Constant, MinimumJerk, Reference, Waypoints, _kernel
from opfric.tasks.pose import (
    log3_jacobian,
    log3_jacobian_dot,
    rpy_rate_matrix,
    rpy_rate_matrix_dot,
)

H = 1e-6  # [s] central-difference step


def _pose_task(robot, orientation, rng):
    if orientation == "rotvec":
        reference = pin.exp3(0.4 * rng.normal(size=3))
        return opfric.PoseTask(robot, orientation="rotvec", reference=reference)
    return opfric.PoseTask(robot, orientation="rpy")


def _random_pose(rng, rotation_scale=0.6):
    """A pose (p, rpy) with moderate angles: no pitch near +-pi/2, no roll/yaw near +-pi."""
    return np.r_[rng.normal(scale=0.3, size=3), rng.uniform(-rotation_scale, rotation_scale, 3)]


def _task_point(task, pose):
    """A pose (p, rpy) in the task's coordinates."""
    if getattr(task, "orientation", None) == "rotvec":
        R = pin.rpy.rpyToMatrix(pose[3:])
        return np.r_[pose[:3], pin.log3(task.reference.T @ R)]
    return pose


def _random_point(task, rng):
    if isinstance(task, opfric.PoseTask):
        return _task_point(task, _random_pose(rng))
    return rng.normal(scale=0.3, size=task.dim)


def _random_reference(kind, task, rng):
    if kind == "minimum-jerk":
        y0, y1 = _random_point(task, rng), _random_point(task, rng)
        return MinimumJerk(y0, y1, rng.uniform(0.5, 2.0), start_time=rng.uniform(0.0, 0.5))
    n = int(rng.integers(3, 6))
    times = np.cumsum(rng.uniform(0.3, 1.0, n))
    return Waypoints([_random_point(task, rng) for _ in range(n)], times)


TASKS = {
    "pelican-position": ("pelican", lambda r, rng: opfric.PositionTask(r, axes="xz")),
    "ur5-pose-rpy": ("ur5", lambda r, rng: _pose_task(r, "rpy", rng)),
    "ur5-pose-rotvec": ("ur5", lambda r, rng: _pose_task(r, "rotvec", rng)),
}


@pytest.fixture(params=sorted(TASKS))
def task(request, rng):
    robot_name, make = TASKS[request.param]
    return make(request.getfixturevalue(robot_name), rng)


def _wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


# --- derivatives and boundary conditions --------------------------------------------------


@pytest.mark.parametrize("kind", ["minimum-jerk", "waypoints"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_derivatives_match_central_differences(task, kind, seed):
    rng = np.random.default_rng(seed)
    bound = _random_reference(kind, task, rng).bind(task)
    angular = np.zeros(task.dim, dtype=bool)
    angular[list(task.angular)] = True
    for t in rng.uniform(bound.start_time, bound.end_time, 20):
        s, ahead, behind = bound.sample(t), bound.sample(t + H), bound.sample(t - H)
        dy = ahead.y - behind.y
        dy[angular] = _wrap(dy[angular])  # roll and yaw are output in (-pi, pi]
        np.testing.assert_allclose(dy / (2 * H), s.y_dot, atol=2e-7 * (1 + np.abs(s.y_dot).max()))
        np.testing.assert_allclose(
            (ahead.y_dot - behind.y_dot) / (2 * H),
            s.y_ddot,
            atol=2e-7 * (1 + np.abs(s.y_ddot).max()),
        )


def test_boundary_conditions(task, rng):
    ref = _random_reference("waypoints", task, rng)
    bound = ref.bind(task)
    for t in (ref.start_time - 1.0, ref.start_time):
        s = bound.sample(t)
        np.testing.assert_allclose(s.y, ref.points[0], atol=1e-12)
        assert not s.y_dot.any() and not s.y_ddot.any()  # exactly at rest before the start
    for t in (ref.end_time, ref.end_time + 5.0):
        s = bound.sample(t)
        np.testing.assert_allclose(s.y, ref.goal, atol=1e-12)
        assert not s.y_dot.any() and not s.y_ddot.any()
    # continuous into both ends: the acceleration vanishes linearly, the velocity
    # quadratically, in the distance to the end
    for end, side in ((ref.start_time, 1.0), (ref.end_time, -1.0)):
        near, nearer = bound.sample(end + side * 1e-4), bound.sample(end + side * 1e-5)
        assert np.abs(nearer.y_ddot).max() < 0.11 * np.abs(near.y_ddot).max()
        assert np.abs(nearer.y_dot).max() < 0.011 * np.abs(near.y_dot).max()


def test_waypoints_pass_through_their_points(task, rng):
    ref = _random_reference("waypoints", task, rng)
    bound = ref.bind(task)
    for t, point in zip(ref.times, ref.points, strict=True):
        np.testing.assert_allclose(bound.sample(t).y, point, atol=1e-10)


def test_minimum_jerk_is_the_quintic_of_its_closed_form(pelican):
    task = opfric.PositionTask(pelican, axes="xz")
    y0, y1, t0, T = np.array([0.3, -0.2]), np.array([0.1, 0.25]), 0.4, 1.5
    bound = MinimumJerk(y0, y1, T, start_time=t0).bind(task)
    d = y1 - y0
    for t in np.linspace(t0, t0 + T, 11):
        s = (t - t0) / T
        sample = bound.sample(t)
        np.testing.assert_allclose(sample.y, y0 + d * (10 * s**3 - 15 * s**4 + 6 * s**5))
        np.testing.assert_allclose(
            sample.y_dot, d * (30 * s**2 - 60 * s**3 + 30 * s**4) / T, atol=1e-14
        )
        np.testing.assert_allclose(
            sample.y_ddot, d * (60 * s - 180 * s**2 + 120 * s**3) / T**2, atol=1e-13
        )


def test_two_waypoints_are_the_minimum_jerk_move(task, rng):
    y0, y1 = _random_point(task, rng), _random_point(task, rng)
    mj = MinimumJerk(y0, y1, 1.3, start_time=0.2).bind(task)
    wp = Waypoints([y0, y1], [0.2, 1.5]).bind(task)
    for t in rng.uniform(0.0, 2.0, 10):
        a, b = mj.sample(t), wp.sample(t)
        for x, y in zip(a, b, strict=True):
            np.testing.assert_allclose(x, y, atol=1e-12)


def test_waypoints_spline_has_least_jerk(pelican, rng):
    """Optimality: the jerk is continuous with its derivative at the interior knots, and
    any admissible perturbation (zero at the knots, C3) is orthogonal to the jerk, so it
    only adds integrated squared jerk."""
    task = opfric.PositionTask(pelican, axes="xz")
    times = np.array([0.0, 0.6, 1.1, 2.0, 2.4])
    ref = Waypoints(rng.normal(size=(5, 2)), times).bind(task)
    coef = ref.data.coef  # (K, 6, D)
    for i in range(1, len(times) - 1):
        h = times[i] - times[i - 1]
        left, right = coef[i - 1], coef[i]
        jerk_left = 6 * left[3] + 24 * left[4] * h + 60 * left[5] * h * h
        snap_left = 24 * left[4] + 120 * left[5] * h
        np.testing.assert_allclose(jerk_left, 6 * right[3], atol=1e-9 * np.abs(right[3]).max())
        np.testing.assert_allclose(snap_left, 24 * right[4], atol=1e-9 * np.abs(right[4]).max())
    # <y''', b'''> = 0 for b(t) = sin^4(pi (t - t_i) / h_i) on one interval, 0 elsewhere
    i = 2
    t = np.linspace(times[i], times[i + 1], 4001)
    tau = t - times[i]
    jerk = 6 * coef[i, 3, 0] + 24 * coef[i, 4, 0] * tau + 60 * coef[i, 5, 0] * tau**2
    w = np.pi / (times[i + 1] - times[i])
    x = w * tau
    # third derivative of sin^4(x): w^3 (-40 sin^3 cos + 24 sin cos^3) ... computed exactly
    s, c = np.sin(x), np.cos(x)
    b3 = w**3 * (24 * s * c**3 - 40 * s**3 * c)
    inner = np.trapezoid(jerk * b3, t)
    norms = np.sqrt(np.trapezoid(jerk**2, t) * np.trapezoid(b3**2, t))
    assert abs(inner) < 1e-6 * norms


# --- the SO(3) maths of the compiled evaluation -------------------------------------------

ANGLES = [1e-7, 1e-3, 0.05, 0.0999, 0.1001, 0.15, 0.1999, 0.2001, 1.0, 2.5, 3.1]


@pytest.mark.parametrize("angle", ANGLES)
def test_so3_helpers_match_pinocchio_on_both_sides_of_their_series(angle, rng):
    axis = rng.normal(size=3)
    phi = angle * axis / np.linalg.norm(axis)
    rotation = np.zeros((3, 3))
    _kernel.chart_rotation(*phi, np.eye(3), rotation)
    np.testing.assert_allclose(rotation, pin.exp3(phi), atol=1e-15)
    np.testing.assert_allclose(_kernel.log3(rotation), pin.log3(rotation), atol=1e-13)
    phi_dot = rng.normal(size=3)
    omega = np.array(_kernel._body_rates(*phi, *phi_dot, 0.0, 0.0, 0.0)[:3])
    np.testing.assert_allclose(omega, pin.Jexp3(phi) @ phi_dot, atol=1e-14)
    a, _ = _kernel.log_coefficients(angle)
    K = pin.skew(phi)
    # Jlog3 = Jexp3^-1 (Pinocchio's own Jlog3 loses digits near 1e-3 rad)
    np.testing.assert_allclose(
        np.eye(3) + K / 2 + a * K @ K, np.linalg.inv(pin.Jexp3(phi)), atol=1e-14
    )


def _coefficients_extended(x):
    """``(B, C, a)`` and ``(B'/t, C'/t, a'/t)`` in closed form, in extended precision."""
    s, one_minus_cos = np.sin(x), 2 * np.sin(x / 2) ** 2  # 1 - cos x, no cancellation
    values = np.array(
        [one_minus_cos / x**2, (x - s) / x**3, 1 / x**2 - (2 - one_minus_cos) / (2 * x * s)]
    )
    rates = np.array(
        [
            (x * s - 2 * one_minus_cos) / x**4,
            (x * one_minus_cos - 3 * (x - s)) / x**5,
            (-2 / x**3 + (x + s) / (2 * x**2 * one_minus_cos)) / x,
        ]
    )
    return values, rates


@pytest.mark.parametrize("angle", [0.02, 0.0999, 0.1001, 0.1999, 0.2001, 1.0, 2.5])
def test_so3_coefficient_derivatives(angle):
    """``B1 = B'/t``, ``C1 = C'/t`` and ``a1 = a'/t`` (series below the switch, closed forms
    above) against the closed forms in extended precision, which match central
    differences where those are accurate."""
    t = np.longdouble(angle)
    _, rates = _coefficients_extended(t)
    _, _, _, b1, c1 = _kernel.exp_coefficients(angle)
    _, a1 = _kernel.log_coefficients(angle)
    np.testing.assert_allclose([b1, c1, a1], rates.astype(float), rtol=1e-9)
    if angle >= 0.5:
        h = np.longdouble(1e-5)
        fd = (_coefficients_extended(t + h)[0] - _coefficients_extended(t - h)[0]) / (2 * h * t)
        np.testing.assert_allclose(rates.astype(float), fd.astype(float), rtol=1e-8)


# --- the orientation path -----------------------------------------------------------------


def test_orientation_follows_the_geodesic_with_the_minimum_jerk_scaling(ur5, rng):
    task = _pose_task(ur5, "rotvec", rng)
    y0 = _task_point(task, _random_pose(rng, 1.0))
    y1 = _task_point(task, _random_pose(rng, 1.0))
    T = 1.7
    bound = MinimumJerk(y0, y1, T).bind(task)
    R0, R1 = (task.reference @ pin.exp3(y[3:]) for y in (y0, y1))
    w = pin.log3(R0.T @ R1)
    for t in np.linspace(0.05, T - 0.05, 9):
        s = t / T
        scale = 10 * s**3 - 15 * s**4 + 6 * s**5
        scale_dot = (30 * s**2 - 60 * s**3 + 30 * s**4) / T
        sample = bound.sample(t)
        R = task.reference @ pin.exp3(sample.y[3:])
        np.testing.assert_allclose(pin.log3(R0.T @ R), scale * w, atol=1e-12)
        # body angular velocity: dtheta/dt = Jlog3 omega  =>  omega = s'(t) w, fixed axis
        omega = np.linalg.solve(pin.Jlog3(pin.exp3(sample.y[3:])), sample.y_dot[3:])
        np.testing.assert_allclose(omega, scale_dot * w, atol=1e-12)


def _world_rates_rpy(y, y_dot, y_ddot):
    """R, omega, omega' (world frame) from roll-pitch-yaw and their derivatives."""
    rpy, rpy_dot = y[3:], y_dot[3:]
    E = rpy_rate_matrix(rpy)
    return (
        pin.rpy.rpyToMatrix(rpy),
        E @ rpy_dot,
        E @ y_ddot[3:] + rpy_rate_matrix_dot(rpy, rpy_dot) @ rpy_dot,
    )


def _world_rates_rotvec(reference, y, y_dot, y_ddot):
    """R, omega, omega' (world frame) from a rotation vector and its derivatives."""
    theta, theta_dot = y[3:], y_dot[3:]
    R = reference @ pin.exp3(theta)
    J = log3_jacobian(theta)
    omega_b = np.linalg.solve(J, theta_dot)
    alpha_b = np.linalg.solve(J, y_ddot[3:] - log3_jacobian_dot(theta, theta_dot) @ omega_b)
    return R, R @ omega_b, R @ alpha_b


@pytest.mark.parametrize("seed", [3, 4])
def test_rpy_and_rotvec_references_of_one_rotation_path_agree(ur5, seed):
    rng = np.random.default_rng(seed)
    rpy_task = opfric.PoseTask(ur5, orientation="rpy")
    rotvec_task = _pose_task(ur5, "rotvec", rng)
    poses = [_random_pose(rng, 0.8) for _ in range(4)]
    times = [0.0, 0.7, 1.5, 2.0]
    by_rpy = Waypoints(poses, times).bind(rpy_task)
    by_rotvec = Waypoints([_task_point(rotvec_task, p) for p in poses], times).bind(rotvec_task)
    for t in rng.uniform(0.0, 2.0, 12):
        a = _world_rates_rpy(*by_rpy.sample(t))
        b = _world_rates_rotvec(rotvec_task.reference, *by_rotvec.sample(t))
        for x, y in zip(a, b, strict=True):
            np.testing.assert_allclose(x, y, atol=1e-10)
        np.testing.assert_allclose(by_rpy.sample(t).y[:3], by_rotvec.sample(t).y[:3])
    # through the tasks' output maps: a configuration at the rpy reference's pose has the
    # rotation-vector reference's output
    q_guess = ur5.q_from_angles([0.2, -1.2, 1.4, -1.3, -1.4, 0.3])
    for t in (0.5, 1.2):
        y_rpy = by_rpy.sample(t).y
        y_rpy[:3] = rpy_task.output(q_guess)[:3] + 0.02 * y_rpy[:3]  # a reachable position
        q = rpy_task.inverse_kinematics(y_rpy, q_guess)
        np.testing.assert_allclose(rotvec_task.output(q)[3:], by_rotvec.sample(t).y[3:], atol=1e-9)


def test_constant_reference_holds(ur5, rng):
    task = _pose_task(ur5, "rotvec", rng)
    y = _task_point(task, _random_pose(rng))
    bound = Constant(y).bind(task)
    for t in (-1.0, 0.0, 3.0):
        sample = bound.sample(t)
        np.testing.assert_allclose(sample.y, y, atol=1e-12)
        assert not sample.y_dot.any() and not sample.y_ddot.any()


# --- the real-time path -------------------------------------------------------------------


@njit(cache=False)
def _same_call_doing_nothing(t, breaks, coef, points, kind, frames, work, out):  # pragma: no cover
    return None


def test_evaluate_allocates_nothing(ur5, rng):
    """The traced memory of evaluate() is that of a compiled call doing nothing with the
    same arguments (numba's dispatch boxes them): nothing of its own, nothing retained."""
    task = _pose_task(ur5, "rotvec", rng)
    bound = _random_reference("waypoints", task, rng).bind(task)
    out = bound.new_output()
    d, work = bound.data, np.zeros((2, 3, 3))
    times = [float(t) for t in np.linspace(-0.5, bound.end_time + 0.5, 2000)]

    def peak(call):
        for t in times[:10]:
            call(t)  # compiled and warm
        tracemalloc.start()
        try:
            base = tracemalloc.get_traced_memory()[0]
            for t in times:
                call(t)
            current, top = tracemalloc.get_traced_memory()
        finally:
            tracemalloc.stop()
        return current - base, top - base

    kept, top = peak(lambda t: bound.evaluate(t, out))
    _, top_dispatch = peak(
        lambda t: _same_call_doing_nothing(
            t, d.breaks, d.coef, d.points, d.kind, d.frames, work, out
        )
    )
    _, top_allocating = peak(lambda t: bound.evaluate(t, np.empty_like(out)))
    assert kept <= 0
    assert top <= top_dispatch
    assert top_allocating >= top_dispatch + out.nbytes  # the measurement sees one output


# --- bad input ----------------------------------------------------------------------------


def test_construction_is_checked():
    with pytest.raises(GainError, match="duration must be a positive number; got 0"):
        MinimumJerk([0, 0], [1, 1], 0.0)
    with pytest.raises(ShapeError, match=r"goal has shape \(3,\); expected \(2,\)"):
        MinimumJerk([0, 0], [1, 1, 1], 1.0)
    with pytest.raises(NonFiniteError, match="start must be finite"):
        MinimumJerk([0, np.nan], [1, 1], 1.0)
    with pytest.raises(NonFiniteError, match="start_time must be finite"):
        MinimumJerk([0, 0], [1, 1], 1.0, start_time=np.inf)
    with pytest.raises(InvalidInputError, match=r"times\[1\] = 1 and times\[2\] = 1"):
        Waypoints([[0], [1], [2]], [0.0, 1.0, 1.0])
    with pytest.raises(ShapeError, match=r"times has shape \(2,\); expected \(3,\)"):
        Waypoints([[0], [1], [2]], [0.0, 1.0])
    with pytest.raises(InvalidInputError, match=r"at least 2 points; got 1 \(use Constant"):
        Waypoints([[0.0, 1.0]], [0.0])
    with pytest.raises(NonFiniteError, match="points must be finite"):
        Waypoints([[0.0], [np.inf]], [0.0, 1.0])
    with pytest.raises(ShapeError, match="points has shape"):
        Waypoints(np.zeros((2, 2, 2)), [0.0, 1.0])
    with pytest.raises(InvalidInputError, match=r"times\[0\] = 1 and times\[1\] = 0"):
        Reference([[0.0], [1.0]], [1.0, 0.0])  # the base class checks as well


def test_binding_is_checked(ur5, pelican):
    task = opfric.PoseTask(ur5, orientation="rotvec")
    with pytest.raises(ShapeError, match=r"\(N, 6\) for PoseTask"):
        MinimumJerk([0, 0], [1, 1], 1.0).bind(task)
    with pytest.raises(WrongTypeError, match="task must be a Task"):
        MinimumJerk([0, 0], [1, 1], 1.0).bind(pelican)
    with pytest.raises(ReferencePathError, match=r"point 1 has a rotation vector of angle 3\.2"):
        MinimumJerk(np.zeros(6), [0, 0, 0, 3.2, 0, 0], 1.0).bind(task)
    rpy_task = opfric.PoseTask(ur5, orientation="rpy")
    with pytest.raises(ReferencePathError, match=r"pitch 2\.0+ rad, outside.*\[3\.14159"):
        MinimumJerk(np.zeros(6), [0, 0, 0, 0, 2.0, 0], 1.0).bind(rpy_task)
    with pytest.raises(InvalidInputError, match="t must be a finite number of seconds"):
        MinimumJerk([0] * 6, [0] * 6, 1.0).bind(task).sample("soon")  # type: ignore[arg-type]


def test_a_path_through_the_rotation_vector_singularity_is_refused(ur5):
    task = opfric.PoseTask(ur5, orientation="rotvec")  # reference: the world frame
    start = [0, 0, 0, 0, 0, 2.9]  # 2.9 rad about z
    goal = [0, 0, 0, 0, 0, 3.4 - 2 * np.pi]  # 3.4 rad about z, as a vector below pi
    with pytest.raises(
        ReferencePathError, match=r"rotation-vector singularity .* near t = 0\.4\d* s"
    ):
        MinimumJerk(start, goal, 1.0).bind(task)
    MinimumJerk(start, [0, 0, 0, 0, 0, 3.1], 1.0).bind(task)  # short of pi: accepted


def test_a_path_through_gimbal_lock_is_refused(ur5):
    task = opfric.PoseTask(ur5, orientation="rpy")
    start = [0, 0, 0, 0, 1.3, 0]
    # Ry(1.9), which roll-pitch-yaw write as (pi, pi - 1.9, pi): the geodesic from Ry(1.3)
    # passes pitch = pi/2
    goal = [0, 0, 0, *pin.rpy.matrixToRpy(pin.rpy.rpyToMatrix(0.0, 1.9, 0.0))]
    with pytest.raises(ReferencePathError, match=r"roll-pitch-yaw singularity .*t = 0\.4"):
        MinimumJerk(start, goal, 1.0).bind(task)
    with pytest.raises(ReferencePathError, match=r"orientation='rotvec'"):
        Waypoints([start, [0, 0, 0, 0, 1.0, 0], goal], [0, 1, 2]).bind(task)


# --- the tracking laws (docs/theory.md, "Tracking") -------------------------------------


def test_resolved_acceleration_tracking_error_dynamics(ur5, rng):
    """With the feed-forward, qdd = u gives e'' + Kv e' + Kp e = 0 for e = y_d - y."""
    q0 = ur5.q_from_angles([0.2, -1.2, 1.4, -1.3, -1.4, 0.3])
    task = opfric.PoseTask(ur5, orientation="rotvec", reference=ur5.frame_terms(q0).rotation)
    y0 = task.output(q0)
    bound = MinimumJerk(y0, y0 + np.r_[0.05, -0.04, 0.03, 0.1, 0.2, -0.1], 1.0).bind(task)
    kp, kv = np.diag([40.0, 50, 60, 70, 80, 90]), np.diag([12.0, 13, 14, 15, 16, 17])
    for t in rng.uniform(0.0, 1.0, 5):
        q = ur5.integrate(q0, 0.05 * rng.normal(size=6))
        v = rng.normal(size=6)
        state = task.state(q, v)
        J, jdot_v = state.jacobian, state.jacobian_dot @ v
        s = bound.sample(t)
        e, e_dot = s.y - state.y, s.y_dot - J @ v
        u = np.linalg.solve(J, s.y_ddot + kv @ e_dot + kp @ e - jdot_v)
        e_ddot = s.y_ddot - (J @ u + jdot_v)
        np.testing.assert_allclose(e_ddot + kv @ e_dot + kp @ e, 0.0, atol=1e-9)


def test_transpose_jacobian_pd_plus_lyapunov_derivative(ur5, rng):
    """The PD+ counterpart of the transpose-Jacobian law: with ``s = qd - qd_r``,
    ``qd_r = J^-1 y_d'``, the derivative of ``V = s'M s / 2 + e'Kp e / 2`` along the
    closed loop (no friction) is ``-s'Kv s``: checked pointwise, with ``dM/dt = C + C'``."""
    task = opfric.PoseTask(ur5, orientation="rpy")
    q0 = ur5.q_from_angles([0.2, -1.2, 1.4, -1.3, -1.4, 0.3])
    y0 = task.output(q0)
    bound = MinimumJerk(y0, y0 + np.r_[0.05, -0.04, 0.03, 0.1, 0.2, -0.1], 1.0).bind(task)
    kp, kv = np.diag([300.0, 300, 300, 30, 30, 30]), 5.0 * np.eye(6)
    for t in rng.uniform(0.0, 1.0, 5):
        q = ur5.integrate(q0, 0.05 * rng.normal(size=6))
        v = rng.normal(size=6)
        state = task.state(q, v)
        J, Jdot = state.jacobian, state.jacobian_dot
        sample = bound.sample(t)
        e = task.error(sample.y, state.y)
        qd_r = np.linalg.solve(J, sample.y_dot)
        qdd_r = np.linalg.solve(J, sample.y_ddot - Jdot @ qd_r)
        M, C, g = ur5.mass_matrix(q), ur5.coriolis_matrix(q, v), ur5.gravity(q)
        tau = M @ qdd_r + C @ qd_r + g + J.T @ (kp @ e) + kv @ (qd_r - v)
        qdd = np.linalg.solve(M, tau - C @ v - g)  # the plant (1) without friction
        s = v - qd_r
        s_dot = qdd - qdd_r
        e_dot = sample.y_dot - J @ v
        V_dot = s @ M @ s_dot + 0.5 * s @ (C + C.T) @ s + e @ kp @ e_dot
        assert V_dot == pytest.approx(-s @ kv @ s, rel=1e-9, abs=1e-9)
        assert V_dot < 0
