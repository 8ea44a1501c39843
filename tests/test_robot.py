"""Robot loading, the Pelican's dynamics against its closed form, bad input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import opfric
from opfric.exceptions import (
    FrameNotFoundError,
    JointNotFoundError,
    NonFiniteError,
    OpfricError,
    RobotNotFoundError,
    ShapeError,
    URDFError,
)
from opfric.robot import bundled_robot_data

from . import pelican_closed_form as cf


def _random_states(rng: np.random.Generator, n: int) -> list[tuple[np.ndarray, np.ndarray]]:
    return [(rng.uniform(-np.pi, np.pi, 2), rng.uniform(-3, 3, 2)) for _ in range(n)]


def test_pelican_mass_coriolis_gravity_match_closed_form(pelican, rng):
    for q, v in _random_states(rng, 60):
        np.testing.assert_allclose(pelican.mass_matrix(q), cf.mass(q), atol=1e-10, rtol=0)
        np.testing.assert_allclose(pelican.coriolis_matrix(q, v), cf.coriolis(q, v), atol=1e-10)
        np.testing.assert_allclose(pelican.gravity(q), cf.gravity(q), atol=1e-10)
        np.testing.assert_allclose(
            pelican.nonlinear_effects(q, v), cf.coriolis(q, v) @ v + cf.gravity(q), atol=1e-10
        )


@pytest.mark.parametrize("name", ["pelican", "ur5"])
def test_mdot_minus_2c_is_skew_symmetric(name, pelican, ur5, rng):
    robot = {"pelican": pelican, "ur5": ur5}[name]
    eps = 1e-6
    largest_c = 0.0
    for _ in range(20):
        q = robot.random_configuration(rng)
        v = rng.uniform(-2, 2, robot.nv)
        m_plus = robot.mass_matrix(robot.integrate(q, eps * v))
        m_minus = robot.mass_matrix(robot.integrate(q, -eps * v))
        mdot = (m_plus - m_minus) / (2 * eps)
        n = mdot - 2 * robot.coriolis_matrix(q, v)
        scale = max(1.0, float(np.abs(mdot).max()))
        assert np.abs(n + n.T).max() < 1e-7 * scale
        largest_c = max(largest_c, float(np.abs(robot.coriolis_matrix(q, v)).max()))
    assert largest_c > 1e-2  # the check is not vacuous: C carries the velocity terms


def test_pelican_position_output_is_the_papers_h(pelican, rng):
    task = opfric.PositionTask(pelican, axes="xz")
    for q, _ in _random_states(rng, 50):
        np.testing.assert_allclose(task.output(q), cf.h(q), atol=1e-12)


def test_pelican_description(pelican):
    assert (pelican.nq, pelican.nv, pelican.tip) == (2, 2, "tip")
    assert pelican.joint_names == ["shoulder", "elbow"]
    np.testing.assert_array_equal(pelican.effort_limit, [150.0, 15.0])
    np.testing.assert_array_equal(pelican.neutral(), [0.0, 0.0])
    data = bundled_robot_data("pelican")
    assert data["experiment"]["target"] == [0.1, 0.35]
    assert data["friction"]["sigma0"] == [1500.0, 500.0]


def test_continuous_joints_take_two_entries(kinova, rng):
    assert kinova.nq == 9
    assert kinova.nv == 6
    angles = rng.uniform(-np.pi, np.pi, 6)
    q = kinova.q_from_angles(angles)
    np.testing.assert_allclose(kinova.angles_from_q(q), angles, atol=1e-12)
    with pytest.raises(ShapeError, match=r"\(9,\).*6 angles"):
        kinova.mass_matrix(angles)
    bad = q.copy()
    bad[0] *= 2.0
    with pytest.raises(ShapeError, match="continuous joint"):
        kinova.mass_matrix(bad)


def test_locked_joints_are_removed(z1_3dof):
    full = opfric.load_robot("z1")
    assert full.nv == 7
    assert z1_3dof.nv == 3
    assert z1_3dof.joint_names == ["joint1", "joint2", "joint3"]


def test_urdf_path_loads_and_resolves_frames(tmp_path):
    src = Path(opfric.robot.bundled_robots_dir()) / "pelican" / "pelican.urdf"
    robot = opfric.load_robot(src, tip="link2")
    assert robot.tip == "link2"
    assert robot.nv == 2


# --- bad input ----------------------------------------------------------------------------


def test_unknown_robot_lists_the_choices():
    with pytest.raises(RobotNotFoundError) as info:
        opfric.load_robot("no_such_arm")
    msg = str(info.value)
    assert "'no_such_arm'" in msg
    assert "'pelican'" in msg
    assert "'ur5'" in msg
    assert isinstance(info.value, OpfricError)


def test_missing_urdf():
    with pytest.raises(URDFError, match="no such file"):
        opfric.load_robot("/nonexistent/arm.urdf")


def test_malformed_urdf(tmp_path):
    bad = tmp_path / "broken.urdf"
    bad.write_text("<robot name='x'><link name='a'></robot")
    with pytest.raises(URDFError, match=r"broken\.urdf"):
        opfric.load_robot(bad)


def test_urdf_without_joints(tmp_path):
    lonely = tmp_path / "lonely.urdf"
    lonely.write_text("<robot name='x'><link name='a'/></robot>")
    with pytest.raises(URDFError, match="no joints"):
        opfric.load_robot(lonely)


def test_unknown_frame_lists_frames():
    with pytest.raises(FrameNotFoundError) as info:
        opfric.load_robot("pelican", tip="hand")
    assert "'hand'" in str(info.value)
    assert "'tip'" in str(info.value)


def test_unknown_locked_joint_lists_joints():
    with pytest.raises(JointNotFoundError, match=r"'wrist'.*'elbow'"):
        opfric.load_robot("pelican", locked_joints=["wrist"])


def test_bad_q_shape_and_nan(pelican):
    with pytest.raises(ShapeError, match=r"q has shape \(3,\); expected \(2,\)"):
        pelican.mass_matrix([0.0, 0.0, 0.0])
    with pytest.raises(NonFiniteError, match="nan"):
        pelican.gravity([0.0, np.nan])
    with pytest.raises(ShapeError, match="v has shape"):
        pelican.coriolis_matrix([0.0, 0.0], [1.0])


def test_random_configuration_with_equal_limits(rng):
    # double_pendulum's URDF gives lower = upper = 0: no limits
    robot = opfric.load_robot("double_pendulum")
    lower, upper = robot.position_limits
    assert np.all(lower == upper)
    qs = np.array([robot.random_configuration(rng, margin=0.1) for _ in range(50)])
    assert qs.std(axis=0).min() > 0.5  # drawn over the circle, not stuck at 0


def test_urdf_path_resolves_package_meshes():
    from opfric.robot import _example_robot_data_urdf

    path, _ = _example_robot_data_urdf("ur5")
    robot = opfric.load_robot(str(path))  # by path: package:// found above the file
    meshes = [g.meshPath for g in robot.visual_model.geometryObjects]
    assert meshes
    assert all(Path(m).is_file() for m in meshes)


def test_missing_mesh_is_a_urdf_error(tmp_path):
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(
        "<robot name='arm'><link name='base'/>"
        "<link name='l1'><visual><geometry><mesh filename='package://nopkg/l1.stl'/>"
        "</geometry></visual></link>"
        "<joint name='j1' type='revolute'><parent link='base'/><child link='l1'/>"
        "<axis xyz='0 0 1'/><limit lower='-1' upper='1' effort='1' velocity='1'/></joint>"
        "</robot>"
    )
    robot = opfric.load_robot(urdf)
    assert robot.nv == 1  # the kinematics load without the meshes
    with pytest.raises(URDFError, match=r"l1\.stl.*package_dirs"):
        _ = robot.visual_model
