"""The joint-space law and its joint-angle task, against closed forms and theory."""

from __future__ import annotations

import csv

import numpy as np
import pytest

import opfric
from opfric.control.certificate import observer_rate
from opfric.control.joint_space import JointReference, JointSpaceController
from opfric.exceptions import InvalidInputError, NonFiniteError, ShapeError
from opfric.tasks.joint import JointTask

from .pelican_setup import EXP, observer, plant


def test_joint_task_is_the_angles_with_an_identity_jacobian(kinova, rng):
    task = JointTask(kinova)
    q = kinova.random_configuration(rng)
    state = task.state(q, np.ones(kinova.nv))
    np.testing.assert_allclose(state.y, kinova.angles_from_q(q), atol=1e-12)
    np.testing.assert_array_equal(state.jacobian, np.eye(kinova.nv))
    np.testing.assert_array_equal(state.jacobian_dot, np.zeros((kinova.nv, kinova.nv)))
    np.testing.assert_allclose(task.inverse_kinematics(state.y), q, atol=1e-12)
    # continuous joints: the error is wrapped, a turn of 2 pi is no error
    turned = state.y.copy()
    turned[list(task.angular)] += 2 * np.pi
    np.testing.assert_allclose(task.error(turned, state.y), 0.0, atol=1e-12)
    assert task.angular  # kinova has continuous joints


def test_reference_interpolates_a_cubic_exactly_and_holds_at_rest_outside():
    t = np.linspace(0.0, 1.0, 11)
    coeffs = np.array([[0.3, -0.2], [0.1, 0.4], [-0.5, 0.2], [0.05, -0.1]])  # a t^3 + ...

    def poly(tt: np.ndarray, d: int) -> np.ndarray:
        powers = [np.polyder(np.poly1d(coeffs[:, j]), d)(tt) for j in range(2)]
        return np.column_stack(powers)

    ref = JointReference(t, poly(t, 0), poly(t, 1), poly(t, 2))
    between = np.array([0.037, 0.51, 0.999])
    theta, rate, _ = ref.sample(between)
    np.testing.assert_allclose(theta, poly(between, 0), atol=1e-13)
    np.testing.assert_allclose(rate, poly(between, 1), atol=1e-12)
    theta, rate, acc = ref.sample(np.array([-1.0, 2.0]))
    np.testing.assert_allclose(theta, [ref.angles[0], ref.angles[-1]])
    assert not rate.any() and not acc.any()


def test_reference_csv_has_time_angles_and_rates(tmp_path):
    ref = JointReference(
        [0.0, 0.5, 1.0], [[0, 0], [0.1, 0.2], [0.3, 0.1]], [[0, 0], [1, 1], [0, 0]],
        joint_names=["shoulder", "elbow"],
    )  # fmt: skip
    path = ref.save_csv(tmp_path / "ref.csv")
    rows = list(csv.reader(path.open()))
    assert rows[0] == ["t", "q_shoulder", "q_elbow", "v_shoulder", "v_elbow"]
    np.testing.assert_allclose(np.array(rows[1:], dtype=float)[:, 1:3], ref.angles)


def test_reference_refuses_bad_input():
    with pytest.raises(InvalidInputError, match=r"reference times must increase: t\[2\]"):
        JointReference([0.0, 1.0, 1.0], np.zeros((3, 1)), np.zeros((3, 1)))
    with pytest.raises(NonFiniteError, match=r"angles\[1, 0\]"):
        JointReference([0.0, 1.0], [[0.0], [np.nan]], [[0.0], [0.0]])
    with pytest.raises(ShapeError, match="rates"):
        JointReference([0.0, 1.0], [[0.0], [1.0]], [[0.0, 1.0]])


def test_regulation_error_follows_the_critically_damped_closed_form(pelican):
    """Computed torque without friction: e'' + Kv e' + Kp e = 0, so with Kp = w^2,
    Kv = 2 w, e(t) = e0 (1 + w t) exp(-w t)."""
    w = 20.0
    ctrl = JointSpaceController(pelican, kp=w * w, kv=2 * w)
    target = np.array([0.4, -0.3])
    ctrl.set_target(target)
    e0 = np.array([0.01, -0.02])
    q0 = pelican.q_from_angles(target - e0)
    traj = opfric.simulate(
        pelican, ctrl, friction=opfric.ViscousFriction([0.0, 0.0]), q0=q0, duration=0.3
    )
    closed = (1 + w * traj.t)[:, None] * np.exp(-w * traj.t)[:, None] * e0
    error = target - traj.q
    # the 1 ms zero-order hold is the only difference (a first-order effect in w dt)
    assert np.abs(error - closed).max() < 0.01 * np.abs(e0).max()


def test_it_tracks_a_reference_with_the_observer_on_its_own_clock(pelican):
    friction = plant()
    t = np.arange(0.0, 2.0 + 1e-9, 0.01)
    angles = np.column_stack((0.2 * np.sin(np.pi * t), 0.1 * np.sin(2 * np.pi * t)))
    rates = np.column_stack((0.2 * np.pi * np.cos(np.pi * t), 0.2 * np.pi * np.cos(2 * np.pi * t)))
    ref = JointReference(t, angles, rates)
    errors = {}
    for name, comp in (("dahl", observer(friction)), ("none", None)):
        ctrl = JointSpaceController(pelican, kp=900, kv=60, compensation=comp, reference=ref)
        traj = opfric.simulate(
            pelican, ctrl, friction=friction, q0=pelican.q_from_angles(angles[0]),
            v0=rates[0], duration=2.0,
        )  # fmt: skip
        wanted = ref.sample(traj.t)[0]
        errors[name] = np.abs(traj.q - wanted).max()
    assert errors["dahl"] < 1e-3
    assert errors["none"] > 5 * errors["dahl"]  # friction, uncompensated, is felt


def test_observer_error_keeps_its_exponential_decay(pelican):
    """Fed the acceleration the law commands, the observer keeps (11): rate >= c2."""
    friction = plant()
    comp = observer(friction)
    ctrl = JointSpaceController(pelican, kp=400, kv=40, compensation=comp)
    q0 = pelican.q_from_angles([0.7, 1.6])
    ctrl.set_target([0.7, 1.6])
    z0 = 0.8 * friction.presliding_length * np.array([-1.0, 1.0])
    traj = opfric.simulate(pelican, ctrl, friction=friction, q0=q0, duration=0.3, z0=z0)
    err = np.linalg.norm(traj.z_hat - traj.z, axis=1)
    c2 = observer_rate(pelican.mass_matrix(q0), friction.sigma0, np.asarray(EXP["k0"]))
    floor = err[len(err) // 2 :].max()
    decaying = np.arange(np.flatnonzero(err < 10 * floor)[0])
    slope = np.polyfit(traj.t[decaying], np.log(err[decaying]), 1)[0]
    assert -slope >= c2


def test_set_reference_checks_the_joint_count(pelican):
    ctrl = JointSpaceController(pelican, kp=100, kv=20)
    with pytest.raises(ShapeError, match="a JointReference for the robot's 2 joints"):
        ctrl.set_reference(JointReference([0.0, 1.0], np.zeros((2, 3)), np.zeros((2, 3))))
    with pytest.raises(InvalidInputError, match="set_reference"):
        ctrl.step(np.zeros(2), np.zeros(2))
