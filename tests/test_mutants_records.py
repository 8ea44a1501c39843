"""What the library records and says, where the partial mutation run (docs/mutation.md)
found it unchecked: the compiled law's representation-singularity error, a controller's
settings and its error before a target, a run's settings, the q_from_angles hint, a static
compensation's text, and the default posture on an arm with a joint that cannot move."""

from __future__ import annotations

import warnings

import numpy as np
import pinocchio as pin
import pytest

import opfric
from opfric.control import StaticCompensation
from opfric.control.redundancy import POSTURE_LIMIT_MARGIN, default_posture
from opfric.exceptions import InvalidInputError, RepresentationSingularityError, ShapeError

from . import urdf_files

Q_UR5 = np.array([0.1, -1.2, 1.4, -1.6, -1.5, 0.2])


def test_every_law_names_the_rpy_singularity_and_its_configuration(ur5):
    """A configuration whose tool has pitch pi/2 (found through a rotation-vector task,
    which is regular there): the compiled and the NumPy laws raise the same error, naming
    the configuration."""
    rotation = pin.rpy.rpyToMatrix(0.2, np.pi / 2, 0.1)
    rotvec = opfric.PoseTask(ur5, orientation="rotvec", reference=rotation)
    y = np.concatenate((rotvec.state(Q_UR5).y[:3], np.zeros(3)))
    q = rotvec.inverse_kinematics(y, Q_UR5)
    errors = []
    laws = [
        lambda task: opfric.ResolvedAccelerationController(task, kp=60, kv=25, backend="numba"),
        lambda task: opfric.ResolvedAccelerationController(task, kp=60, kv=25, backend="numpy"),
        lambda task: opfric.TransposeJacobianController(task, kp=60, kv=25),
    ]
    for law in laws:
        task = opfric.PoseTask(ur5)
        ctrl = law(task)
        ctrl.set_target(task.state(Q_UR5).y, q_guess=Q_UR5)
        ctrl.reset(Q_UR5)
        with pytest.raises(RepresentationSingularityError) as info:
            ctrl.step(q, np.zeros(6))
        errors.append(info.value)
    for error in errors:
        assert error.q == q.tolist()
        assert "representation (pitch = 1.5708 rad)" in str(error)
        assert error.condition_number > 1e6
    assert errors[0].condition_number == pytest.approx(errors[1].condition_number, rel=1e-3)


def test_a_controllers_settings_name_it_and_its_posture(ur5):
    posture = opfric.Posture(Q_UR5, kp=[1.0, 2, 3, 4, 5, 6], kv=6.0, limit_gain=5, limit_margin=0.2)
    task = opfric.PositionTask(ur5, axes="xyz")
    ctrl = opfric.ResolvedAccelerationController(task, kp=100.0, kv=20.0, posture=posture)
    settings = ctrl.settings()
    assert settings["controller"] == "ResolvedAccelerationController"
    assert settings["posture"] == {
        "q_rest": Q_UR5.tolist(),
        "kp": [1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
        "kv": [6.0] * 6,
        "limit_gain": 5.0,
        "limit_margin": 0.2,
    }
    with pytest.raises(InvalidInputError, match=r"^set_target\(y_desired\) or set_reference"):
        ctrl.step(Q_UR5, np.zeros(6))


def test_a_run_records_its_task_friction_and_torque_limit(ur5):
    task = opfric.PoseTask(ur5)
    ctrl = opfric.ResolvedAccelerationController(task, kp=100.0, kv=20.0)
    ctrl.set_target(task.state(Q_UR5).y, q_guess=Q_UR5)
    friction = opfric.ViscousFriction(np.full(6, 0.1))
    traj = opfric.simulate(
        ur5, ctrl, friction=friction, q0=Q_UR5, duration=0.002, torque_limit=False
    )
    assert traj.settings["angular"] == [3, 4, 5]
    assert traj.settings["friction"] == repr(friction)
    assert traj.settings["torque_limit"] is False


def test_the_q_from_angles_hint_is_for_arms_with_continuous_joints(pelican, kinova):
    with pytest.raises(ShapeError, match=r"expected \(2,\) for robot 'pelican'$"):
        pelican.check_q([1.0, 2.0, 3.0])
    with pytest.raises(ShapeError, match=r"\(6 angles: use robot\.q_from_angles\)$"):
        kinova.check_q([1.0, 2.0, 3.0])


def test_a_static_compensation_names_its_model():
    model = opfric.ViscousFriction([0.1, 0.2])
    assert repr(StaticCompensation(model)) == f"StaticCompensation({model!r})"


def test_the_default_posture_ignores_a_joint_that_cannot_move(tmp_path):
    """j2's two limits are equal: it has no range to keep a margin in."""
    fixed = (
        '<parent link="l1"/><child link="l2"/><origin xyz="0 0 0.2"/><axis xyz="0 1 0"/>'
        '<limit lower="0" upper="0" effort="20" velocity="3"/>'
    )
    robot = opfric.load_robot(urdf_files.write(tmp_path, urdf_files.chain(3, joint={2: fixed})))
    assert default_posture(robot, np.zeros(3)).limit_margin == POSTURE_LIMIT_MARGIN


def test_metrics_of_a_target_with_a_zero_coordinate_warn_nothing(run_to_zero):
    """rel_err divides by |y_d|: where y_d is 0 it is inf or nan, without a NumPy warning."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        m = run_to_zero.metrics()
    assert np.isinf(m.rel_err[0]) or np.isnan(m.rel_err[0])
    assert np.isfinite(m.rel_err[1])


@pytest.fixture(scope="module")
def run_to_zero(pelican) -> opfric.Trajectory:
    """The Pelican held at a target whose x is 0 (the tip straight above or below)."""
    task = opfric.PositionTask(pelican, axes="xz")
    q0 = np.array([0.5, 1.5])
    target = task.state(np.array([0.0, 0.5])).y
    target[0] = 0.0
    ctrl = opfric.ResolvedAccelerationController(task, kp=100.0, kv=20.0)
    ctrl.set_target(target, q_guess=q0)
    return opfric.simulate(
        pelican, ctrl, friction=opfric.ViscousFriction([0.0, 0.0]), q0=q0, duration=0.01
    )
