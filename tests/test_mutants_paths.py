"""Paths the sampled mutation run (docs/mutation.md) found unchecked: the compiled law on
a frame other than the tip, the transpose-Jacobian law's defaults, its ``out`` and its
redundant feed-forward against the closed form, a posture at a joint limit, the
simulator's start checks and records, a stopped run's last rows, the metrics' peak torque
and relative error, and inverse kinematics that ends at a singular configuration."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

import opfric
from opfric.control.compensation import NoCompensation
from opfric.exceptions import (
    InvalidInputError,
    KinematicSingularityError,
    NonFiniteError,
    OutputPathError,
    ShapeError,
    SimulationInterruptedError,
)

from . import urdf_files
from .pelican_setup import controller, observer, plant
from .test_saving import _writer_that_fails

Q_UR5 = np.array([0.1, -1.2, 1.4, -1.6, -1.5, 0.2])


def test_the_compiled_law_reads_the_tasks_own_frame(ur5):
    """A pose task of wrist_3_link, not the tip tool0: compiled and NumPy torques agree."""
    task = opfric.PoseTask(ur5, frame="wrist_3_link")
    laws = {
        backend: opfric.ResolvedAccelerationController(task, kp=100.0, kv=20.0, backend=backend)
        for backend in ("numba", "numpy")
    }
    rng = np.random.default_rng(11)
    for law in laws.values():
        law.set_target(task.state(Q_UR5).y, q_guess=Q_UR5)
        law.reset(Q_UR5)
    for _ in range(3):
        q, v = Q_UR5 + rng.normal(0.0, 0.05, 6), rng.normal(0.0, 0.2, 6)
        compiled, plain = (laws[b].step(q, v).copy() for b in ("numba", "numpy"))
        np.testing.assert_allclose(compiled, plain, rtol=1e-9, atol=1e-9)


def test_the_transpose_law_checks_margins_by_default_and_fills_out(pelican):
    stiff = plant(1e-4)  # the elbow's observer correction per sample passes its limit
    task = opfric.PositionTask(pelican, axes="xz")
    ctrl = opfric.TransposeJacobianController(task, kp=100.0, kv=20.0, compensation=observer(stiff))
    _, q0 = controller(pelican, NoCompensation())
    ctrl.set_target(task.state(q0).y, q_guess=q0)
    with pytest.warns(opfric.control.MarginWarning, match="joint 'elbow'"):
        ctrl.reset(q0)
    out = np.zeros(2)
    tau = ctrl.step(q0, np.array([0.1, -0.2]), out=out)
    assert tau is out and np.any(out != 0.0)


def test_the_redundant_transpose_feed_forward_is_its_closed_form(ur5):
    """The torque with a moving reference minus the one with the same point held is
    M qd_r' + C qd_r + Kv qd_r, with qd_r = J# y_d', qd_r' = J# (y_d'' - Jdot qd_r) and
    J# = M^-1 J' (J M^-1 J')^-1 (the dynamically consistent inverse)."""
    task = opfric.PositionTask(ur5, axes="xyz")
    posture = opfric.Posture(Q_UR5, kp=10.0, kv=6.0)
    kv = 5.0
    moving = opfric.TransposeJacobianController(task, kp=200.0, kv=kv, posture=posture)
    reference = opfric.MinimumJerk(task.state(Q_UR5).y, task.state(Q_UR5).y + 0.05, 0.5)
    moving.set_reference(reference, q_guess=Q_UR5)
    moving.reset(Q_UR5)
    k = 10
    for _ in range(k):
        moving.step(Q_UR5, np.zeros(6))
    y_d, y_d_dot, y_d_ddot = reference.bind(task).sample(k * moving.dt)
    held = opfric.TransposeJacobianController(task, kp=200.0, kv=kv, posture=posture)
    held.set_target(y_d, q_guess=Q_UR5)
    held.reset(Q_UR5)
    q, v = Q_UR5 + 0.02, np.linspace(-0.2, 0.3, 6)
    difference = moving.step(q, v) - held.step(q, v)
    model, data, fid = ur5.model, ur5.data, task.frame_id

    def jacobian(qq):
        pin.computeJointJacobians(model, data, qq)
        pin.updateFramePlacements(model, data)
        return pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:3].copy()

    J = jacobian(q)
    jdot = (jacobian(q + 1e-6 * v) - jacobian(q - 1e-6 * v)) / 2e-6
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    M_inv = np.linalg.inv(M)
    J_sharp = M_inv @ J.T @ np.linalg.inv(J @ M_inv @ J.T)
    qd_r = J_sharp @ y_d_dot
    qdd_r = J_sharp @ (y_d_ddot - jdot @ qd_r)
    C = pin.computeCoriolisMatrix(model, data, q, v)
    closed = M @ qdd_r + C @ qd_r + kv * qd_r
    assert np.abs(closed).max() > 1e-3  # the reference moves at sample k
    np.testing.assert_allclose(difference, closed, rtol=1e-6, atol=1e-8)


def test_a_posture_may_rest_at_a_joint_limit(tmp_path):
    narrow = (
        '<parent link="base"/><child link="l1"/><origin xyz="0 0 0.2"/><axis xyz="0 0 1"/>'
        '<limit lower="-0.2" upper="0.4" effort="20" velocity="3"/>'
    )
    robot = opfric.load_robot(urdf_files.write(tmp_path, urdf_files.chain(2, joint={1: narrow})))
    opfric.Posture([-0.2, 0.0], kp=1.0, kv=1.0).bind(robot)  # both limits belong to the range
    opfric.Posture([0.4, 0.0], kp=1.0, kv=1.0).bind(robot)
    with pytest.raises(InvalidInputError, match=r"q_rest puts joint 'j1' at -0\.2001, outside"):
        opfric.Posture([-0.2001, 0.0], kp=1.0, kv=1.0).bind(robot)


def test_simulate_takes_a_controller_of_an_equal_arm_and_refuses_another(pelican, ur5):
    friction = plant()
    ctrl, q0 = controller(opfric.load_robot("pelican"), observer(friction))  # another object
    traj = opfric.simulate(pelican, ctrl, friction=friction, q0=q0, duration=0.002)
    assert traj.settings["sensor"] == opfric.IdealSensor().settings()
    with pytest.raises(ShapeError, match=r"^controller has shape \(2,\); expected a controller"):
        opfric.simulate(
            ur5, ctrl, friction=opfric.ViscousFriction(np.zeros(6)), q0=ur5.neutral(), duration=0.01
        )


def test_ctrl_c_during_the_final_save_says_the_file_was_being_written(
    pelican, tmp_path, monkeypatch
):
    friction = plant()
    ctrl, q0 = controller(pelican, observer(friction))
    monkeypatch.setattr(np, "savez_compressed", _writer_that_fails(KeyboardInterrupt()))
    path = tmp_path / "run.npz"
    with pytest.raises(SimulationInterruptedError) as info:
        opfric.simulate(pelican, ctrl, friction=friction, q0=q0, duration=0.005, out=path)
    assert isinstance(info.value.save_error, OutputPathError)
    assert str(info.value.save_error).endswith("interrupted while writing it")


@pytest.fixture(scope="module")
def run(pelican) -> opfric.Trajectory:
    friction = plant()
    ctrl, q0 = controller(pelican, observer(friction))
    return opfric.simulate(pelican, ctrl, friction=friction, q0=q0, duration=0.02)


def test_a_stopped_run_may_end_in_one_non_finite_row_only(run):
    tau = run.tau.copy()
    tau[-1, 0] = np.nan
    dataclasses.replace(run, tau=tau, status="diverged: the test")  # its last row: accepted
    tau[-2, 0] = np.nan
    with pytest.raises(NonFiniteError, match=r"tau"):
        dataclasses.replace(run, tau=tau, status="diverged: the test")


def test_metrics_peak_torque_and_relative_error_are_their_definitions(run):
    m = run.metrics(window=0.01)
    np.testing.assert_array_equal(m.peak_torque, np.abs(run.tau).max(axis=0))
    y_ss = run.y[run.t >= run.t[-1] - 0.01].mean(axis=0)
    y_d = run.y_desired[-1]
    np.testing.assert_allclose(m.rel_err, np.abs(y_d - y_ss) / np.abs(y_d), rtol=1e-12)


def test_inverse_kinematics_onto_a_singular_configuration_names_it(pelican):
    """The Pelican's tip at full stretch (elbow straight) is singular for (x, z)."""
    task = opfric.PositionTask(pelican, axes="xz")
    stretched = task.state(np.array([0.4, 0.0])).y
    with pytest.raises(KinematicSingularityError, match=r"\[0\.4"):
        task.inverse_kinematics(stretched, [0.4, 0.0])
