"""Joint-space behaviour that mutation testing (docs/mutation.md) found unchecked: the
errors of a joint reference, its one- and two-sample forms and its ends, and the law's
torque against the closed form u = thetadd_d + Kv (thetad_d - qd) + Kp (theta_d - theta),
tau = RNEA(q, qd, u), on every sample of a reference and after it."""

from __future__ import annotations

import csv

import numpy as np
import pinocchio as pin
import pytest

import opfric
from opfric.control.joint_space import JointReference, JointSpaceController
from opfric.exceptions import InvalidInputError, NonFiniteError, OutputPathError, ShapeError

from .pelican_setup import observer, plant

KP = np.diag([100.0, 64.0])  # [1/s^2]
KV = np.diag([20.0, 16.0])  # [1/s]


def test_reference_errors_name_the_array_at_fault():
    two = np.zeros((2, 1))
    with pytest.raises(NonFiniteError, match=r"^t must be finite"):
        JointReference([0.0, np.nan], two, two)
    with pytest.raises(ShapeError, match=r"^rates has shape \(2, 2\); expected \(2, 1\)"):
        JointReference([0.0, 1.0], two, np.zeros((2, 2)))
    with pytest.raises(ShapeError, match=r"^rates has shape \(3, 1\)"):
        JointReference([0.0, 1.0], two, np.zeros((3, 1)))
    with pytest.raises(ShapeError, match=r"^accelerations has shape \(2, 2\); expected \(2, 1\)"):
        JointReference([0.0, 1.0], two, two, np.zeros((2, 2)))
    with pytest.raises(NonFiniteError, match=r"^accelerations\[1, 0\] must be finite"):
        JointReference([0.0, 1.0], two, two, [[0.0], [np.inf]])
    with pytest.raises(ShapeError, match=r"^angles has shape \(2,\); expected \(2, nv\)"):
        JointReference([0.0, 1.0], [0.0, 1.0], [0.0, 1.0])
    with pytest.raises(InvalidInputError, match=r"must increase: t\[1\] = 0.0 after t\[0\] = 1.0"):
        JointReference([1.0, 0.0], two, two)


def test_default_accelerations_are_the_rates_slope_and_zero_for_one_sample():
    ref = JointReference([0.0, 2.0], [[0.0], [1.0]], [[0.0], [1.0]])
    np.testing.assert_allclose(ref.accelerations, [[0.5], [0.5]])  # (1 - 0) / 2 s
    one = JointReference([0.0], [[0.3, -0.2]], [[0.5, 1.0]])
    np.testing.assert_array_equal(one.accelerations, np.zeros((1, 2)))


def test_a_one_sample_reference_holds_its_angles_at_rest():
    one = JointReference([0.5], [[0.3, -0.2]], [[0.5, 1.0]])
    theta, rate, acc = one.sample([0.0, 0.5, 3.0])
    np.testing.assert_array_equal(theta, [[0.3, -0.2]] * 3)
    np.testing.assert_array_equal(rate, np.zeros((3, 2)))
    np.testing.assert_array_equal(acc, np.zeros((3, 2)))


def test_a_two_sample_reference_is_the_hermite_cubic_with_its_derivative():
    """theta(s) = (2s^3 - 3s^2 + 1) p0 + (s^3 - 2s^2 + s) h m0 + (3s^2 - 2s^3) p1
    + (s^3 - s^2) h m1, s = (t - t0) / h."""
    t0, h = 1.0, 2.0
    p0, p1, m0, m1 = 0.2, -0.4, 0.5, 1.5
    ref = JointReference([t0, t0 + h], [[p0], [p1]], [[m0], [m1]], [[1.0], [3.0]])
    s = np.array([0.25, 0.5, 0.9])
    theta, rate, acc = ref.sample(t0 + h * s)
    closed = (2 * s**3 - 3 * s**2 + 1) * p0 + (s**3 - 2 * s**2 + s) * h * m0
    closed += (3 * s**2 - 2 * s**3) * p1 + (s**3 - s**2) * h * m1
    slope = ((6 * s**2 - 6 * s) * (p0 - p1) + (3 * s**2 - 4 * s + 1) * h * m0) / h
    slope += (3 * s**2 - 2 * s) * m1
    np.testing.assert_allclose(theta[:, 0], closed, atol=1e-14)
    np.testing.assert_allclose(rate[:, 0], slope, atol=1e-14)
    np.testing.assert_allclose(acc[:, 0], 1.0 + 2.0 * s, atol=1e-14)  # linear 1 -> 3


def test_accelerations_are_interpolated_between_their_own_samples():
    t = [0.0, 1.0, 2.0, 3.0]
    ref = JointReference(t, np.zeros((4, 1)), np.zeros((4, 1)), [[5.0], [1.0], [2.0], [7.0]])
    _, _, acc = ref.sample([1.5, 2.25])
    np.testing.assert_allclose(acc[:, 0], [1.5, 2.0 + 0.25 * 5.0], atol=1e-14)


def test_the_end_samples_keep_their_rates_and_outside_is_at_rest():
    ref = JointReference(
        [0.0, 1.0, 2.0], [[0.1], [0.2], [0.4]], [[0.3], [0.1], [-0.5]], [[1.0], [0.0], [2.0]]
    )
    theta, rate, acc = ref.sample([0.0, 2.0])
    np.testing.assert_allclose(theta[:, 0], [0.1, 0.4], atol=1e-15)
    np.testing.assert_allclose(rate[:, 0], [0.3, -0.5], atol=1e-15)
    np.testing.assert_allclose(acc[:, 0], [1.0, 2.0], atol=1e-15)
    theta, rate, acc = ref.sample([-0.5, 2.5])
    np.testing.assert_array_equal(theta[:, 0], [0.1, 0.4])
    assert not rate.any() and not acc.any()


def test_reference_csv_names_the_joints_one_based_by_default(tmp_path):
    ref = JointReference([0.0, 1.0], np.zeros((2, 2)), np.zeros((2, 2)))
    rows = list(csv.reader(ref.save_csv(tmp_path / "ref.csv").open()))
    assert rows[0] == ["t", "q_joint1", "q_joint2", "v_joint1", "v_joint2"]
    with pytest.raises(OutputPathError, match="the reference path is a folder"):
        ref.save_csv(tmp_path)


def expected_torque(robot, q, v, theta_d, rate_d, acc_d):
    """The module docstring's law, from Pinocchio's RNEA."""
    u = acc_d + KV @ (rate_d - v) + KP @ (theta_d - robot.angles_from_q(q))
    return pin.rnea(robot.model, robot.data, q, v, u)


def run_and_compare(robot, ctrl, samples):
    """Step ``ctrl`` off its reference; every torque, recorded error and ``last_state``
    against the closed form, ``samples(k)`` giving the reference of sample ``k``."""
    rng = np.random.default_rng(3)
    out = np.zeros(robot.nv)
    for k in range(len(samples)):
        theta_d, rate_d, acc_d = samples[k]
        theta = theta_d + rng.normal(0.0, 0.05, robot.nv)
        q, v = robot.q_from_angles(theta), rng.normal(0.0, 0.3, robot.nv)
        tau = ctrl.step(q, v, out=out)
        assert tau is out
        np.testing.assert_allclose(
            out, expected_torque(robot, q, v, theta_d, rate_d, acc_d), rtol=1e-12, atol=1e-12
        )
        np.testing.assert_allclose(ctrl.last_error, theta_d - theta, atol=1e-12)
        np.testing.assert_array_equal(ctrl.last_state.jacobian, np.eye(robot.nv))
        np.testing.assert_array_equal(ctrl.last_state.geometric, np.eye(robot.nv))


def test_a_minimum_jerk_reference_is_sampled_on_the_clock_then_held(pelican):
    """dt = 10 ms over 0.5 s: 51 samples (0 and 0.5 s included), then the goal at rest."""
    start, goal, dt = np.array([0.1, 0.4]), np.array([0.6, -0.2]), 0.01
    reference = opfric.MinimumJerk(start, goal, 0.5)
    ctrl = JointSpaceController(pelican, kp=KP, kv=KV, dt=dt)
    ctrl.set_reference(reference)
    np.testing.assert_array_equal(ctrl.y_desired, goal)
    settings = ctrl.settings()
    assert settings["reference"]["kind"] == "MinimumJerk"
    ctrl.reset(pelican.q_from_angles(start))
    bound = reference.bind(ctrl.task)
    samples = [tuple(bound.sample(k * dt)) for k in range(51)]
    samples += [(goal, np.zeros(2), np.zeros(2))] * 3
    run_and_compare(pelican, ctrl, samples)


def test_a_joint_reference_is_tracked_to_its_end_then_held_at_rest(pelican):
    """The last sample, at 0.3 s on the clock, still moves; after it the law holds the last
    angles at rest."""
    t = np.array([0.0, 0.1, 0.3])
    angles = np.array([[0.0, 0.1], [0.2, 0.0], [0.5, -0.3]])
    rates = np.array([[0.0, 0.0], [1.0, -1.0], [2.0, -0.5]])
    ref = JointReference(t, angles, rates)
    dt = 0.01
    ctrl = JointSpaceController(pelican, kp=KP, kv=KV, dt=dt, reference=ref)
    np.testing.assert_array_equal(ctrl.y_desired, angles[-1])
    np.testing.assert_allclose(ctrl.q_desired, pelican.q_from_angles(angles[-1]))
    assert ctrl.settings()["reference"] == repr(ref)
    ctrl.reset(pelican.q_from_angles(angles[0]))
    samples = [tuple(row[0] for row in ref.sample([k * dt])) for k in range(31)]
    samples += [(angles[-1], np.zeros(2), np.zeros(2))] * 3
    run_and_compare(pelican, ctrl, samples)


def test_set_target_holds_the_angles_and_drops_the_reference(pelican):
    ref = JointReference([0.0, 0.1], np.zeros((2, 2)), np.ones((2, 2)))
    ctrl = JointSpaceController(pelican, kp=KP, kv=KV)
    assert "reference" not in ctrl.settings()
    ctrl.set_reference(ref)
    target = np.array([0.3, -0.7])
    ctrl.set_target(target)
    assert ctrl.joint_reference is None and "reference" not in ctrl.settings()
    np.testing.assert_allclose(ctrl.q_desired, pelican.q_from_angles(target))
    ctrl.reset(pelican.q_from_angles([0.0, 0.0]))
    run_and_compare(pelican, ctrl, [(target, np.zeros(2), np.zeros(2))] * 3)
    with pytest.raises(ShapeError, match=r"^y_desired has shape \(3,\)"):
        ctrl.set_target([0.1, 0.2, 0.3])


def test_set_reference_names_what_it_got(pelican):
    ctrl = JointSpaceController(pelican, kp=KP, kv=KV)
    three = JointReference([0.0, 1.0], np.zeros((2, 3)), np.zeros((2, 3)))
    with pytest.raises(ShapeError, match=r"^reference has shape \(3,\); expected a JointRef"):
        ctrl.set_reference(three)
    with pytest.raises(ShapeError, match=r"^reference has shape \(\); expected a JointRef"):
        ctrl.set_reference(np.zeros((2, 2)))  # type: ignore[arg-type]


def test_its_default_checks_the_observer_margins_at_reset(pelican):
    stiff = plant(1e-4)  # the elbow's observer correction per sample passes its limit
    ctrl = JointSpaceController(pelican, kp=KP, kv=KV, compensation=observer(stiff))
    ctrl.set_target([0.2, 0.3])
    with pytest.warns(opfric.control.MarginWarning, match="joint 'elbow'"):
        ctrl.reset(pelican.q_from_angles([0.2, 0.3]))
