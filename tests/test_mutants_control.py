"""Controller behaviour that mutation testing (docs/mutation.md) found unchecked: the
transpose-Jacobian law's feed-forward on a square arm against its closed form, the
certificate's alpha against its strict bounds, the default posture's limit margin, the
posture's text, the LuGre observer's reset, and the singularity check after a step."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import opfric
from opfric.control.certificate import _alpha_and_reasons
from opfric.control.lugre_observer import LuGreObserver
from opfric.control.redundancy import POSTURE_LIMIT_GAIN, POSTURE_LIMIT_MARGIN, default_posture
from opfric.exceptions import GainError, KinematicSingularityError, ShapeError

from . import urdf_files
from .pelican_setup import plant


def xz_terms(robot, frame_id, q):
    """Position (x, z) of the frame and its Jacobian rows, straight from Pinocchio."""
    model, data = robot.model, robot.data
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    J = pin.computeFrameJacobian(model, data, q, frame_id, pin.LOCAL_WORLD_ALIGNED)
    return data.oMf[frame_id].translation[[0, 2]].copy(), J[[0, 2]].copy()


def test_transpose_jacobian_feed_forward_on_a_square_arm_is_its_closed_form(pelican):
    """tau = J'Kp e - Kv qd + M qd_r' + C qd_r + Kv qd_r + g with qd_r = J^-1 y_d' and
    qd_r' = J^-1 (y_d'' - Jdot qd_r); Jdot from a central difference of J along qd."""
    task = opfric.PositionTask(pelican, axes="xz")
    kp, kv = np.diag([300.0, 200.0]), np.diag([8.0, 5.0])
    ctrl = opfric.TransposeJacobianController(task, kp=kp, kv=kv, dt=0.01)
    q0 = task.inverse_kinematics([0.35, -0.1], [0.5, 1.5])
    reference = opfric.MinimumJerk(task.state(q0).y, [0.25, -0.2], 0.5)
    ctrl.set_reference(reference, q_guess=q0)
    ctrl.reset(q0)
    bound = reference.bind(task)
    model, data, fid = pelican.model, pelican.data, task.frame_id
    rng = np.random.default_rng(5)
    feed_forward = 0.0
    for k in range(20):
        q = q0 + rng.normal(0.0, 0.05, 2)
        v = rng.normal(0.0, 0.5, 2)
        tau = ctrl.step(q, v)
        y_d, y_d_dot, y_d_ddot = bound.sample(k * 0.01)
        y, J = xz_terms(pelican, fid, q)
        h = 1e-6
        jdot = (xz_terms(pelican, fid, q + h * v)[1] - xz_terms(pelican, fid, q - h * v)[1]) / (
            2 * h
        )
        qd_r = np.linalg.solve(J, y_d_dot)
        qdd_r = np.linalg.solve(J, y_d_ddot - jdot @ qd_r)
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        C = pin.computeCoriolisMatrix(model, data, q, v)
        g = pin.computeGeneralizedGravity(model, data, q)
        closed = J.T @ kp @ (y_d - y) - kv @ v + M @ qdd_r + C @ qd_r + kv @ qd_r + g
        np.testing.assert_allclose(tau, closed, rtol=1e-7, atol=1e-7)
        feed_forward = max(feed_forward, np.abs(M @ qdd_r + C @ qd_r + kv @ qd_r).max())
    assert feed_forward > 1e-3  # the test sees the feed-forward [N m]


def test_the_certificates_alpha_is_inside_both_strict_bounds():
    assert _alpha_and_reasons(None, 1.0, 4.0) == (2.0, [])  # sqrt(alpha_min alpha_max)
    for a_min, a_max in ((1.0, 1.0), (2.0, 1.0)):  # no alpha is > a_min and < a_max
        alpha, reasons = _alpha_and_reasons(None, a_min, a_max)
        assert alpha == a_max and reasons[0].startswith("no alpha satisfies both bounds")
    assert _alpha_and_reasons(2.0, 1.0, 4.0) == (2.0, [])
    _, reasons = _alpha_and_reasons(1.0, 1.0, 4.0)  # Q is singular at alpha_min
    assert reasons == ["alpha = 1 <= alpha_min = 1: Q is not positive definite"]
    _, reasons = _alpha_and_reasons(4.0, 1.0, 4.0)
    assert reasons == ["alpha = 4 >= alpha_max = 4, past the paper's (14)"]
    _, reasons = _alpha_and_reasons(0.5, 1.0, 4.0)
    assert len(reasons) == 1 and "Q is not positive definite" in reasons[0]


def test_the_default_posture_engages_a_quarter_range_from_a_narrow_joints_limits(tmp_path, ur5):
    """j1 moves over 0.6 rad: the margin is 0.15 rad (< POSTURE_LIMIT_MARGIN); on ur5,
    every range is wide and the margin is POSTURE_LIMIT_MARGIN."""
    narrow = (
        '<parent link="base"/><child link="l1"/><origin xyz="0 0 0.2"/><axis xyz="0 0 1"/>'
        '<limit lower="-0.2" upper="0.4" effort="20" velocity="3"/>'
    )
    path = urdf_files.write(tmp_path, urdf_files.chain(3, joint={1: narrow}))
    robot = opfric.load_robot(path, tip="tool0")
    posture = default_posture(robot, [0.1, 0.0, 0.0])
    assert posture.limit_margin == pytest.approx(0.25 * 0.6, rel=1e-12)
    assert posture.limit_gain == POSTURE_LIMIT_GAIN
    assert default_posture(ur5, ur5.neutral()).limit_margin == POSTURE_LIMIT_MARGIN


def test_a_posture_says_its_gains_and_limit_spring(ur5):
    posture = opfric.Posture([0.1, 0.2], kp=10.0, kv=[6.0, 7.0])
    assert repr(posture) == "Posture(q_rest=[0.1, 0.2], kp=10.0, kv=[6.0, 7.0])"
    springy = opfric.Posture(
        [0.1234567, 0.0], kp=[1.0, 2.0], kv=3.0, limit_gain=50, limit_margin=0.3
    )
    assert repr(springy) == (
        "Posture(q_rest=[0.123457, 0.0], kp=[1.0, 2.0], kv=3.0, limit_gain=50, limit_margin=0.3)"
    )
    with pytest.raises(ShapeError, match=r"^kp has shape \(2,\); expected \(6,\)"):
        opfric.Posture(ur5.neutral(), kp=[1.0, 2.0], kv=1.0).bind(ur5)


def test_a_redundant_controller_names_its_posture(ur5):
    posture = opfric.Posture(ur5.neutral(), kp=10.0, kv=6.0)
    task = opfric.PositionTask(ur5, axes="xyz")
    ctrl = opfric.ResolvedAccelerationController(task, kp=100.0, kv=20.0, posture=posture)
    assert repr(ctrl) == (
        f"ResolvedAccelerationController({task!r}, compensation=NoCompensation(), "
        f"dt=0.001, posture={posture!r})"
    )
    square = opfric.ResolvedAccelerationController(opfric.PoseTask(ur5), kp=100.0, kv=20.0)
    assert repr(square).endswith("compensation=NoCompensation(), dt=0.001)")


def test_check_singularity_reads_the_last_steps_configuration(pelican):
    """The Pelican's x-z position is singular with the elbow straight (q2 = 0): after a
    step there, while the reference moves (the law inverts J), the check raises."""
    task = opfric.PositionTask(pelican, axes="xz")
    ctrl = opfric.TransposeJacobianController(task, kp=100.0, kv=20.0)
    q0 = np.array([0.3, 1.0])
    ctrl.set_reference(opfric.MinimumJerk(task.state(q0).y, [0.3, -0.3], 1.0), q_guess=q0)
    ctrl.reset(q0)
    near_straight = np.array([0.3, 1e-7])
    ctrl.check_singularity(near_straight)  # no step yet: nothing to check
    ctrl.step(q0, np.zeros(2))
    ctrl.check_singularity(q0)  # a regular configuration passes
    ctrl.step(near_straight, np.zeros(2))
    with pytest.raises(KinematicSingularityError, match=r"\[0\.3, 1e-07\]"):
        ctrl.check_singularity(near_straight)


def lugre(n=2):
    return opfric.LuGreFriction(
        sigma0=[1e4] * n, sigma1=[10.0] * n, sigma2=[1.0] * n, fc=[1.0] * n, fs=[1.5] * n,
        vs=[0.1] * n,
    )  # fmt: skip


def test_lugre_observer_reset_starts_at_the_estimate_given_while_moving():
    """x = z_hat0 + K0 v, so z_hat = x - K0 v is z_hat0 whatever v."""
    obs = LuGreObserver(lugre(), k0=[0.01, 0.02])
    obs.reset([1.0, -2.0], [1e-4, -3e-4])
    np.testing.assert_allclose(obs.z_hat, [1e-4, -3e-4], atol=1e-18)
    obs.reset([1.0, -2.0])
    np.testing.assert_allclose(obs.z_hat, [0.0, 0.0], atol=1e-18)
    with pytest.raises(ShapeError, match=r"^v has shape \(3,\); expected \(2,\)"):
        obs.reset([1.0, 2.0, 3.0])
    with pytest.raises(ShapeError, match=r"^z_hat0 has shape \(3,\); expected \(2,\)"):
        obs.reset([1.0, 2.0], [1.0, 2.0, 3.0])
    with pytest.raises(GainError, match=r"^k0 must be positive"):
        LuGreObserver(lugre(), k0=[1.0, -1.0])


def test_a_scalar_viscous_compensation_takes_the_joint_count_given():
    comp = opfric.ViscousCompensation(0.5, n_joints=3)
    assert comp.n_joints == 3
    np.testing.assert_array_equal(comp.torque(np.array([1.0, -2.0, 0.0])), [0.5, -1.0, 0.0])


class _OwnTorque(opfric.NoCompensation):
    def torque(self, v):
        return 0.1 * np.asarray(v)


class _OwnAdvance(opfric.NoCompensation):
    def advance(self, v, u, dt):
        pass


class _ViscousOwnTorque(opfric.ViscousCompensation):
    def torque(self, v):
        return 2.0 * super().torque(v)


class _ViscousOwnAdvance(opfric.ViscousCompensation):
    def advance(self, v, u, dt):
        pass


class _OwnViscousFriction(opfric.ViscousFriction):
    def force(self, state, v):
        return 3.0 * super().force(state, v)


@pytest.mark.parametrize(
    "compensation",
    [
        _OwnTorque(),
        _OwnAdvance(),
        _ViscousOwnTorque([0.1, 0.2]),
        _ViscousOwnAdvance([0.1, 0.2]),
        opfric.control.StaticCompensation(_OwnViscousFriction([0.1, 0.2])),
    ],
    ids=["torque", "advance", "viscous-torque", "viscous-advance", "model-force"],
)
def test_a_compensation_with_its_own_maths_is_not_compiled(compensation):
    """The compiled step knows the classes' maths only: any method redefined (the
    compensation's torque or advance, or the cancelled model's force) runs NumPy."""
    assert compensation.kernel_spec() is None


def test_the_euler_speed_limit_is_two_over_psi_dt():
    """2 fc / (sigma0 dt): at dt = 2 ms the Pelican's joints (sigma0 / fc = 1000 /rad)
    diverge above 1 rad/s (where dt Psi = 2)."""
    friction = plant()
    obs = opfric.DahlObserver(friction, k0=[0.01, 0.01], method="euler")
    np.testing.assert_allclose(
        obs.euler_speed_limit(2e-3), 2 * friction.fc / (friction.sigma0 * 2e-3)
    )
    np.testing.assert_allclose(obs.euler_speed_limit(2e-3), [1.0, 1.0])


def test_a_run_records_the_rotvec_tasks_reference_rotation(ur5):
    rotation = pin.rpy.rpyToMatrix(0.3, -0.2, 1.0)
    task = opfric.PoseTask(ur5, orientation="rotvec", reference=rotation)
    q0 = np.array([0.1, -1.2, 1.4, -1.6, -1.5, 0.2])
    ctrl = opfric.ResolvedAccelerationController(task, kp=100.0, kv=20.0)
    ctrl.set_target(task.state(q0).y, q_guess=q0)
    traj = opfric.simulate(
        ur5, ctrl, friction=opfric.ViscousFriction(np.zeros(6)), q0=q0, duration=0.002
    )
    assert traj.settings["orientation_reference"] == rotation.tolist()
