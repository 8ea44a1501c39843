"""The simulator: accuracy against a tight reference, sensors, files, failures."""

from __future__ import annotations

import numpy as np
import pytest

import opfric
from opfric.exceptions import (
    ChoiceError,
    GainError,
    InverseKinematicsError,
    KinematicSingularityError,
    ShapeError,
    SimulationSingularityError,
    TrajectoryFileError,
)

from .pelican_setup import FRICTION, START, controller, observer, plant
from .ur5_setup import ur5_case


def _deviation_from_reference(robot, ctrl, friction, q0, duration):
    """Run the same closed loop with the splitting integrator and with the Radau
    reference (solve_ivp, rtol 1e-10, every control period); the largest distance
    between the two tip positions [m], and the fast run."""
    fast = opfric.simulate(robot, ctrl, friction=friction, q0=q0, duration=duration)
    ref = opfric.simulate(
        robot, ctrl, friction=friction, q0=q0, duration=duration, integrator="radau"
    )
    return float(np.linalg.norm(fast.y[:, :3] - ref.y[:, :3], axis=1).max()), fast


def test_integrator_matches_radau_reference_pelican(pelican):
    friction = plant()
    ctrl, q0 = controller(pelican, observer(friction))
    err, traj = _deviation_from_reference(pelican, ctrl, friction, q0, 0.8)
    assert err < 1e-5, err
    assert np.abs(traj.v).max() > 1.0  # the run covers fast sliding, not only presliding


def test_integrator_matches_radau_reference_ur5(ur5):
    ctrl, friction, q0, _ = ur5_case(ur5)
    err, traj = _deviation_from_reference(ur5, ctrl, friction, q0, 0.3)
    assert err < 1e-5, err
    assert np.abs(traj.v).max() > 0.3


def test_torque_limits_are_applied_and_recorded(pelican):
    friction = plant()
    ctrl, q0 = controller(pelican, observer(friction))
    ctrl.kp = 40.0 * ctrl.kp  # an aggressive loop asks for more than 15 N m at the elbow
    with pytest.warns(opfric.exceptions.SaturationWarning):
        traj = opfric.simulate(pelican, ctrl, friction=friction, q0=q0, duration=0.3)
    assert traj.saturated[:, 1].any()
    assert np.all(np.abs(traj.tau) <= pelican.effort_limit + 1e-12)
    assert traj.metrics().saturated_fraction > 0
    free = opfric.simulate(
        pelican, ctrl, friction=friction, q0=q0, duration=0.3, torque_limit=False
    )
    assert np.abs(free.tau[:, 1]).max() > 15.0
    assert not free.saturated.any()


def test_encoder_sensor_quantises_and_estimates_velocity(pelican):
    sensor = opfric.EncoderSensor(1000, velocity="backward")
    res = 2 * np.pi / 1000
    sensor.reset(pelican, np.array([0.0, 0.0]), np.zeros(2), 1e-3)
    q_meas, v_meas = sensor.measure(np.array([1.3 * res, -2.6 * res]), np.zeros(2))
    np.testing.assert_allclose(q_meas, [res, -3 * res])
    np.testing.assert_allclose(v_meas, [res / 1e-3, -3 * res / 1e-3])
    filt = opfric.EncoderSensor(1e7, velocity="filtered", cutoff_hz=10.0)
    filt.reset(pelican, np.zeros(2), np.zeros(2), 1e-3)
    # a constant true speed: the filtered estimate approaches it at the filter's rate
    speed = 0.5
    for k in range(1, 200):
        _, v_f = filt.measure(np.full(2, speed * k * 1e-3), np.full(2, speed))
    expected = speed * (1 - np.exp(-2 * np.pi * 10.0 * 199e-3))
    np.testing.assert_allclose(v_f, expected, rtol=0.02)


def test_encoder_noise_is_seeded(pelican):
    a, b = (opfric.EncoderSensor(1e5, noise_counts=2.0, seed=7) for _ in range(2))
    for s in (a, b):
        s.reset(pelican, np.zeros(2), np.zeros(2), 1e-3)
    q = np.array([0.1, 0.2])
    np.testing.assert_array_equal(a.measure(q, q)[0], b.measure(q, q)[0])


def test_encoder_run_with_dahl_observer(pelican):
    friction = plant()
    ctrl, q0 = controller(pelican, observer(friction))
    sensor = opfric.EncoderSensor(655_360, velocity="filtered", cutoff_hz=100.0)
    traj = opfric.simulate(pelican, ctrl, friction=friction, q0=q0, duration=3.0, sensor=sensor)
    assert traj.status == "complete"
    assert traj.metrics().final_error < 1e-2


# --- files ----------------------------------------------------------------------------


def test_trajectory_round_trip(pelican, tmp_path):
    friction = plant()
    ctrl, q0 = controller(pelican, observer(friction))
    traj = opfric.simulate(pelican, ctrl, friction=friction, q0=q0, duration=0.05)
    path = traj.save(tmp_path / "run.npz")
    back = opfric.Trajectory.load(path)
    for name in ("t", "q", "v", "tau", "y", "y_desired", "z", "z_hat", "saturated"):
        np.testing.assert_array_equal(getattr(back, name), getattr(traj, name))
    assert back.settings == traj.settings
    assert back.settings["robot"] == "pelican"
    assert back.settings["kp"] == [[55.0, 0.0], [0.0, 55.0]]
    assert back.status == "complete"


def test_corrupt_and_foreign_files(tmp_path):
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"PK\x03\x04 not really a zip")
    with pytest.raises(TrajectoryFileError, match="corrupt"):
        opfric.Trajectory.load(bad)
    foreign = tmp_path / "foreign.npz"
    np.savez(foreign, a=np.arange(3))
    with pytest.raises(TrajectoryFileError, match=r"not an opfric trajectory \(arrays: \['a'\]\)"):
        opfric.Trajectory.load(foreign)
    with pytest.raises(TrajectoryFileError, match="no such file"):
        opfric.Trajectory.load(tmp_path / "missing.npz")


# --- bad input and failures -------------------------------------------------------------


def test_bad_simulation_input(pelican):
    friction = plant()
    ctrl, q0 = controller(pelican, observer(friction))
    with pytest.raises(ShapeError, match=r"q0 has shape \(3,\)"):
        opfric.simulate(pelican, ctrl, friction=friction, q0=[0, 0, 0], duration=1.0)
    with pytest.raises(GainError, match="duration must be a positive number; got -1"):
        opfric.simulate(pelican, ctrl, friction=friction, q0=q0, duration=-1)
    with pytest.raises(ShapeError, match="friction"):
        opfric.simulate(
            pelican, ctrl, friction=opfric.ViscousFriction([1, 1, 1]), q0=q0, duration=1.0
        )
    with pytest.raises(ChoiceError, match=r"velocity estimate 'kalman'.*'backward', 'filtered'"):
        opfric.EncoderSensor(1000, velocity="kalman")


def test_bad_gains_are_named(pelican):
    task = opfric.PositionTask(pelican, axes="xz")
    with pytest.raises(GainError, match=r"kp must be positive definite.*-1\.0"):
        opfric.ResolvedAccelerationController(task, kp=[-1, 1], kv=1)
    with pytest.raises(GainError, match="kv must be symmetric"):
        opfric.ResolvedAccelerationController(task, kp=1, kv=[[1, 0.5], [0, 1]])
    with pytest.raises(GainError, match="dt must be a positive number"):
        opfric.ResolvedAccelerationController(task, kp=1, kv=1, dt=0)
    with pytest.raises(ShapeError, match="compensation"):
        opfric.ResolvedAccelerationController(
            task, kp=1, kv=1, compensation=opfric.ViscousCompensation([1.0, 1.0, 1.0])
        )


def test_unreachable_and_singular_targets_are_refused(pelican):
    friction = plant()
    with pytest.raises(InverseKinematicsError, match=r"did not reach y = \[0.6, 0.0\]"):
        controller(pelican, observer(friction), target=[0.6, 0.0])
    with pytest.raises(KinematicSingularityError):
        controller(pelican, observer(friction), target=[0.52, 0.0])  # arm stretched


@pytest.mark.filterwarnings("ignore::opfric.exceptions.SaturationWarning")
@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_a_run_through_a_singularity_stops_and_keeps_its_samples(pelican, tmp_path, backend):
    friction = plant()
    # from (0.345, 0) to (-0.345, 0): y2 stays ~0, so the tip passes the shoulder, q2 = pi
    ctrl, q0 = controller(
        pelican, observer(friction), target=[-START[0], START[1]], max_condition=100
    )
    ctrl = opfric.ResolvedAccelerationController(
        ctrl.task, kp=ctrl.kp, kv=ctrl.kv, compensation=observer(friction), backend=backend
    )
    ctrl.set_target([-START[0], START[1]], q_guess=[-q0[0], q0[1]])
    out = tmp_path / "partial.npz"
    with pytest.raises(SimulationSingularityError, match="kinematic singularity") as info:
        opfric.simulate(pelican, ctrl, friction=friction, q0=q0, duration=3.0, out=out)
    traj = info.value.trajectory
    assert 10 < len(traj) < 3001
    assert traj.status.startswith("singular")
    saved = opfric.Trajectory.load(out)
    np.testing.assert_array_equal(saved.q, traj.q)


def test_margin_warning_names_joint_and_fix(pelican):
    friction = plant(1e-4)
    ctrl, q0 = controller(pelican, observer(friction))
    with pytest.warns(
        opfric.control.MarginWarning, match=r"joint 'elbow'.*k0\[1\] = 0\.00\d+ would work"
    ):
        ctrl.reset(q0)
    assert FRICTION["fc"][1] == 0.5


def test_a_text_file_is_not_a_trajectory(tmp_path):
    text = tmp_path / "notes.npz"
    text.write_text("hello")
    with pytest.raises(TrajectoryFileError, match=r"not an \.npz file"):
        opfric.Trajectory.load(text)


def test_locked_joints_are_saved_with_the_run(tmp_path, z1_3dof):
    task = opfric.PositionTask(z1_3dof, axes="xyz")
    ctrl = opfric.ResolvedAccelerationController(task, kp=50, kv=20)
    q0 = z1_3dof.q_from_angles([0.1, 0.8, -0.9])
    ctrl.set_target(task.output(z1_3dof.q_from_angles([0.2, 0.9, -1.0])), q_guess=q0)
    friction = opfric.ViscousFriction(np.full(3, 0.1))
    traj = opfric.simulate(z1_3dof, ctrl, friction=friction, q0=q0, duration=0.02)
    back = opfric.Trajectory.load(traj.save(tmp_path / "z1.npz"))
    locked = back.settings["locked_joints"]
    assert locked == {"joint4": 0.3, "joint5": -0.2, "joint6": 0.1, "jointGripper": 0.0}
    again = opfric.load_robot(
        back.settings["robot"], tip=back.settings["tip"], locked_joints=locked
    )
    assert again.nv == 3


def test_encoder_velocity_across_the_wrap_of_a_continuous_joint(kinova):
    sensor = opfric.EncoderSensor(1e7, velocity="backward")
    angles = np.zeros(6)
    angles[0] = np.pi - 1e-3  # joint 1 is continuous: its angle wraps at +-pi
    sensor.reset(kinova, kinova.q_from_angles(angles), np.zeros(6), 1e-3)
    angles[0] += 2e-3  # crosses +pi, reads as -pi + 1e-3
    q_meas, v_meas = sensor.measure(kinova.q_from_angles(angles), np.zeros(6))
    assert v_meas[0] == pytest.approx(2.0, rel=1e-3)  # not -(2 pi - 2e-3) / 1e-3
    np.testing.assert_allclose(kinova.angles_from_q(q_meas)[0], -np.pi + 1e-3, atol=1e-6)


def test_a_run_stopped_inside_a_control_step_keeps_only_complete_samples(ur5):
    """A representation singularity raised by the step itself: no half-written row."""
    task = opfric.PoseTask(ur5, max_condition=1e4)
    q0 = ur5.q_from_angles([0.2, -1.2, 1.4, -1.3, -1.4, 0.3])
    ctrl = opfric.ResolvedAccelerationController(task, kp=60, kv=25, backend="numpy")
    ctrl.set_target(task.output(q0), q_guess=q0)
    calls = {"n": 0}
    step = ctrl.step

    def failing_step(q, v):
        calls["n"] += 1
        if calls["n"] == 5:
            raise opfric.exceptions.RepresentationSingularityError(q.tolist(), 1e5, 1e4, 1.57)
        return step(q, v)

    ctrl.step = failing_step
    with pytest.raises(SimulationSingularityError) as info:
        opfric.simulate(ur5, ctrl, friction=opfric.ViscousFriction(np.full(6, 0.1)), q0=q0,
                        duration=0.1)  # fmt: skip
    traj = info.value.trajectory
    assert len(traj) == 4
    assert np.all(np.isfinite(traj.q)) and np.all(np.isfinite(traj.tau))
    np.testing.assert_allclose(traj.t, [0.0, 1e-3, 2e-3, 3e-3])
