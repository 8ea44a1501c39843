"""Sensor behaviour that mutation testing (docs/mutation.md) found unchecked.

The expected measurements are written from the encoder model of :class:`EncoderSensor`'s
docstring: angles rounded to ``2 pi / counts_per_rev``, the backward difference, and the
first-order low-pass ``v_k = v_{k-1} + (1 - exp(-2 pi f_c dt)) (d_k - v_{k-1})``.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import opfric
from opfric.control.joint_space import JointSpaceController
from opfric.exceptions import (
    GainError,
    JointLimitError,
    JointLimitWarning,
    OutputPathError,
    SimulationInterruptedError,
)
from opfric.sim._checks import LIMIT_TOLERANCE, MAX_SUBSTEPS, substep_count, within_joint_limits

from .test_saving import _interrupt_after, _run, _writer_that_fails
from .urdf_files import chain, write

DT = 1e-3  # [s]


@pytest.mark.parametrize(
    "sensor",
    [
        opfric.IdealSensor(),
        opfric.EncoderSensor(4096, velocity="filtered", cutoff_hz=20.0, noise_counts=0.5),
    ],
    ids=["ideal", "encoder"],
)
def test_a_sensors_repr_rebuilds_it(sensor):
    names = {"IdealSensor": opfric.IdealSensor, "EncoderSensor": opfric.EncoderSensor}
    rebuilt = eval(repr(sensor), names)
    assert type(rebuilt) is type(sensor)
    assert rebuilt.settings() == sensor.settings()
    assert rebuilt.ideal == sensor.ideal


def test_encoder_defaults_and_settings_are_the_documented_ones():
    """655,360 counts per revolution (the Pelican's), the backward difference, 50 Hz, no
    noise, seed 0: the plain data a saved run records."""
    assert opfric.EncoderSensor().settings() == {
        "sensor": "EncoderSensor",
        "counts_per_rev": 655_360,
        "velocity": "backward",
        "cutoff_hz": 50.0,
        "noise_counts": 0.0,
        "seed": 0,
    }


def test_one_count_per_revolution_is_the_coarsest_encoder():
    assert opfric.EncoderSensor(1).resolution == pytest.approx(2 * np.pi)
    with pytest.raises(GainError, match="at least 1 count per revolution"):
        opfric.EncoderSensor(0.999)


def test_filtered_velocity_is_the_exact_first_order_low_pass(pelican):
    counts, cutoff = 65_536, 30.0  # [counts/rev], [Hz]
    sensor = opfric.EncoderSensor(counts, velocity="filtered", cutoff_hz=cutoff)
    q0, v0 = np.array([0.3, -0.2]), np.array([0.5, -1.0])
    sensor.reset(pelican, q0, v0, DT)
    resolution = 2 * np.pi / counts
    beta = 1 - np.exp(-2 * np.pi * cutoff * DT)
    theta_prev, v_expected = np.round(q0 / resolution) * resolution, v0.copy()
    for k in range(1, 200):
        q = q0 + np.array([0.8, -0.3]) * np.sin(5.0 * k * DT)
        q_meas, v_meas = sensor.measure(q, np.zeros(2))
        theta = np.round(q / resolution) * resolution
        v_expected = v_expected + beta * ((theta - theta_prev) / DT - v_expected)
        theta_prev = theta
        np.testing.assert_allclose(q_meas, theta, rtol=0, atol=1e-15)
        np.testing.assert_allclose(v_meas, v_expected, rtol=1e-12, atol=1e-12)


def test_angle_noise_has_the_given_size_and_is_independent_per_joint(pelican):
    """Noise of ``noise_counts`` counts (standard deviation), drawn per joint: the rounding
    adds a uniform error of variance 1/12 count^2."""
    sensor = opfric.EncoderSensor(2**20, noise_counts=3.0, seed=11)
    q = np.array([0.4, 1.1])
    sensor.reset(pelican, q, np.zeros(2), DT)
    errors = np.array([sensor.measure(q, np.zeros(2))[0] - q for _ in range(4000)])
    errors /= sensor.resolution  # [counts]
    np.testing.assert_allclose(errors.std(axis=0), np.sqrt(9 + 1 / 12), rtol=0.06)
    assert np.abs(errors.mean(axis=0)).max() < 0.2
    assert abs(np.corrcoef(errors.T)[0, 1]) < 0.1


def test_a_continuous_joint_differences_the_short_way_round(kinova):
    """Joint 1 of the Kinova is continuous: its angle wraps at +-pi, and the backward
    difference takes the step modulo 2 pi into (-pi, pi] (the shorter way)."""
    sensor = opfric.EncoderSensor(2**24)
    angles = np.full(6, 0.2)
    angles[0] = np.pi - 0.001
    sensor.reset(kinova, kinova.q_from_angles(angles), np.zeros(6), DT)
    for step, expected in ((0.002, 0.002), (0.004, 0.004), (1.2 * np.pi, -0.8 * np.pi)):
        angles[0] += step  # past +pi: read as about -pi
        _, v = sensor.measure(kinova.q_from_angles(angles), np.zeros(6))
        np.testing.assert_allclose(v[0], expected / DT, rtol=1e-4)
        np.testing.assert_allclose(v[1:], 0.0, atol=1e-9)


def test_an_ideal_sensor_records_only_its_kind():
    assert opfric.IdealSensor().settings() == {"sensor": "IdealSensor"}


def test_substeps_run_from_1_to_max_substeps():
    assert substep_count(1) == 1
    assert substep_count(MAX_SUBSTEPS) == MAX_SUBSTEPS
    with pytest.raises(GainError, match=f"a whole number from 1 to {MAX_SUBSTEPS}"):
        substep_count(MAX_SUBSTEPS + 1)


def test_joint_limits_are_checked_past_a_continuous_joint(kinova):
    """Kinova joint 1 is continuous (no limit); joint 2, after it, has [0.82, 5.46] rad."""
    angles = np.full(6, 1.0)
    within_joint_limits(kinova, kinova.q_from_angles(angles), "q0")
    angles[1] = 0.5
    with pytest.raises(JointLimitError, match="j2s6s200_joint_2"):
        within_joint_limits(kinova, kinova.q_from_angles(angles), "q0")


def test_a_joint_limit_holds_up_to_its_tolerance(pelican):
    lower, upper = pelican.position_limits
    for x in (lower[0] - LIMIT_TOLERANCE, lower[0] - 0.5 * LIMIT_TOLERANCE):
        within_joint_limits(pelican, np.array([x, 0.0]), "q0")
    within_joint_limits(pelican, np.array([0.0, upper[1] + LIMIT_TOLERANCE]), "q0")
    with pytest.raises(JointLimitError):
        within_joint_limits(pelican, np.array([lower[0] - 2 * LIMIT_TOLERANCE, 0.0]), "q0")


def test_a_joint_whose_urdf_gives_no_limit_takes_any_position(tmp_path):
    free = chain(2).replace('lower="-3" upper="3"', 'lower="0" upper="0"')
    robot = opfric.load_robot(write(tmp_path, free))
    within_joint_limits(robot, np.array([2.5, -2.5]), "q0")


def test_a_run_that_reaches_two_joint_limits_names_both(tmp_path):
    """Both joints of a chain limited to +-0.1 rad start at 3 rad/s: both reach a limit."""
    bodies = {
        i: f'<parent link="{p}"/><child link="l{i}"/><origin xyz="0 0 0.2"/><axis xyz="{a}"/>'
        '<limit lower="-0.1" upper="0.1" effort="20" velocity="3"/>'
        for i, p, a in ((1, "base", "0 0 1"), (2, "l1", "0 1 0"))
    }
    robot = opfric.load_robot(write(tmp_path, chain(2, joint=bodies)), tip="tool0")
    ctrl = JointSpaceController(robot, kp=1.0, kv=0.1)
    ctrl.set_target([0.0, 0.0])
    with pytest.warns(JointLimitWarning, match=r"^joint 'j1' and 'j2' reached its position limit"):
        traj = opfric.simulate(
            robot, ctrl, friction=opfric.ViscousFriction([0.0, 0.0]), q0=[0.0, 0.0],
            v0=[3.0, 3.0], duration=0.2,
        )  # fmt: skip
    metrics = json.loads(json.dumps(traj.metrics().as_dict()))  # plain data throughout
    assert metrics["joint_limit_joints"] == ["j1", "j2"]


def test_a_ctrl_c_during_the_save_names_the_file_it_spared(pelican, tmp_path, monkeypatch):
    path = tmp_path / "run.npz"
    _interrupt_after(monkeypatch, 5)
    monkeypatch.setattr(np, "savez_compressed", _writer_that_fails(KeyboardInterrupt()))
    with pytest.raises(SimulationInterruptedError) as info:
        _run(pelican, duration=1.0, out=path)
    assert isinstance(info.value.save_error, OutputPathError)
    assert str(path) in str(info.value.save_error)
