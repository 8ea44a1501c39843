"""Robot behaviour that mutation testing (docs/mutation.md) found unchecked."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import opfric
from opfric.exceptions import (
    GainError,
    InvalidInputError,
    JointNotFoundError,
    RobotNotFoundError,
    ShapeError,
    URDFError,
    WrongTypeError,
)

from .urdf_files import chain, write


def test_overflowing_dynamics_name_the_term_and_the_sizes_of_q_and_v(pelican):
    """C(q, v) is linear in v: at |v| = 1e300 it is finite, at 1e308 it overflows."""
    q = [0.1, 0.2]
    assert abs(pelican.coriolis_matrix(q, [1e300, 1e300])).max() > 1e296
    with pytest.raises(InvalidInputError) as info:
        pelican.coriolis_matrix(q, [1e308, -1e308])
    assert str(info.value) == (
        "C(q, v) overflows float64 at |q| = 0.2, |v| = 1e+308: far beyond any physical "
        "configuration or speed"
    )
    with pytest.raises(InvalidInputError) as info:
        pelican.nonlinear_effects(q, [1e200, 1e200])
    assert str(info.value).startswith(
        "C(q, v) v + g(q) overflows float64 at |q| = 0.2, |v| = 1e+200: "
    )


def test_an_unknown_name_gets_at_most_three_suggestions():
    with pytest.raises(RobotNotFoundError) as info:
        opfric.load_robot("talos_")  # six example-robot-data names are as close
    assert len(info.value.suggestions) == 3
    assert all(name.startswith("talos") for name in info.value.suggestions)


def _same_kinematics(reduced, full, locks, rng):
    """The reduced model's tip pose against the full model's with ``locks`` applied."""
    for _ in range(3):
        angles = reduced.angles_from_q(reduced.random_configuration(rng))
        full_angles = full.angles_from_q(full.neutral())
        for i, name in enumerate(reduced.joint_names):
            full_angles[full.joint_names.index(name)] = angles[i]
        for name, value in locks.items():
            full_angles[full.joint_names.index(name)] = 0.0 if value is None else value
        a = reduced.frame_terms(reduced.q_from_angles(angles))
        b = full.frame_terms(full.q_from_angles(full_angles))
        np.testing.assert_allclose(a.position, b.position, atol=1e-12)
        np.testing.assert_allclose(a.rotation, b.rotation, atol=1e-12)


@pytest.mark.parametrize(
    ("name", "tip", "locks"),
    [
        ("z1", "link06", {"joint4": None, "joint5": -0.2, "joint6": 0.1, "jointGripper": None}),
        ("kinova", "j2s6s200_end_effector", {"j2s6s200_joint_1": 0.7, "j2s6s200_joint_2": 2.0}),
    ],
    ids=["neutral-then-value", "continuous-then-revolute"],
)
def test_every_locked_joint_is_held_at_its_own_value(name, tip, locks, rng):
    full = opfric.load_robot(name, tip=tip)
    reduced = opfric.load_robot(name, tip=tip, locked_joints=locks)
    assert reduced.nv == full.nv - len(locks)
    _same_kinematics(reduced, full, locks, rng)


def test_a_joint_is_lockable_at_its_limits_and_anywhere_without_limits(tmp_path, rng):
    full = opfric.load_robot("ur5")
    lower, upper = full.position_limits
    at_limits = {"elbow_joint": float(lower[2]), "wrist_1_joint": float(upper[3])}
    _same_kinematics(opfric.load_robot("ur5", locked_joints=at_limits), full, at_limits, rng)
    # a URDF gives no limit with lower == upper: any position is allowed
    free = chain(2).replace('lower="-3" upper="3"', 'lower="0" upper="0"')
    path = write(tmp_path, free)
    robot = opfric.load_robot(path, locked_joints={"j2": 1.3})
    assert robot.locked_joints == {"j2": 1.3}
    _same_kinematics(robot, opfric.load_robot(path), {"j2": 1.3}, rng)


def test_package_dirs_given_come_first_and_are_kept(tmp_path):
    (tmp_path / "meshes").mkdir()
    mine = str(tmp_path / "meshes")  # not a folder the URDF's own location gives
    urdf = write(tmp_path, chain(2))
    for name in ("pelican", str(urdf), "ur5"):
        for given in (mine, [mine], (tmp_path / "meshes",)):
            robot = opfric.load_robot(name, package_dirs=given)
            assert robot.package_dirs[0] == mine
            assert len(robot.package_dirs) > 1  # and the defaults after it
    assert opfric.load_robot("pelican").package_dirs == [str(Path(opfric.load_robot(
        "pelican").urdf_path).parent)]  # fmt: skip


@pytest.mark.parametrize("name", ["pelican", "ur5"])
def test_the_meshes_are_found_through_the_default_package_dirs(name):
    robot = opfric.load_robot(name)
    assert robot.visual_model.ngeoms > 0


def test_a_robot_is_named_as_it_was_asked_for(tmp_path):
    assert opfric.load_robot("ur5").name == "ur5"  # not its URDF's stem, ur5_robot
    urdf = write(tmp_path, chain(2), "my_arm.urdf")
    assert opfric.Robot.from_urdf(urdf).name == "my_arm"
    assert opfric.Robot.from_urdf(urdf, name="left").name == "left"
    model = pin.buildModelFromUrdf(str(urdf))
    assert opfric.Robot(model).name == "robot"


def test_a_missing_xml_file_is_a_missing_urdf(tmp_path):
    with pytest.raises(URDFError, match="no such file"):
        opfric.load_robot(str(tmp_path / "arm.xml"))
    with pytest.raises(URDFError, match="no such file"):
        opfric.load_robot(str(tmp_path / "arm.URDF"))


def test_max_joints_counts_degrees_of_freedom(tmp_path):
    one_joint = chain(1).split('<link name="tool0"/>')[0] + "</robot>"  # no fixed tool0 joint
    urdf = write(tmp_path, one_joint)
    assert opfric.Robot.from_urdf(urdf, max_joints=1).nv == 1
    model = pin.buildModelFromUrdf(str(urdf))
    assert opfric.Robot(model, max_joints=1).nv == 1
    with pytest.raises(GainError, match="max_joints must be an integer"):
        opfric.Robot.from_urdf(urdf, max_joints=0)
    with pytest.raises(GainError, match="max_joints must be an integer"):
        opfric.Robot(model, max_joints=0)


def test_a_urdf_without_joints_is_refused(tmp_path):
    urdf = write(tmp_path, '<robot name="r"><link name="base"/></robot>')
    with pytest.raises(URDFError):
        opfric.load_robot(urdf)


def test_continuous_joints_are_on_the_circle(rng):
    """Kinova joints 1, 4 and 6 are continuous, each (cos, sin) in q (a robot built here:
    the session's fixture is built once, before this test)."""
    kinova = opfric.load_robot("kinova", tip="j2s6s200_end_effector")
    q = kinova.q_from_angles(rng.uniform(-3, 3, 6))
    starts = [0, 4, 7]  # where each (cos, sin) pair sits in q
    for i in starts:
        bad = q.copy()
        bad[i : i + 2] *= 1.1
        with pytest.raises(ShapeError, match=rf"q\[{i}:{i + 2}\] \(cos, sin of a continuous"):
            kinova.check_q(bad)
    moved = kinova.integrate(q, rng.uniform(-2, 2, 6))
    for i in starts:
        assert np.hypot(moved[i], moved[i + 1]) == pytest.approx(1.0, abs=1e-12)


def test_random_configurations_keep_the_margin_and_fall_back_to_the_centre():
    """z1 joint 2 has limits [0, 2.967] rad: a margin keeps the draws that far inside, and
    a margin of half the range or more puts the joint at the middle."""
    z1 = opfric.load_robot("z1", tip="link06")
    lower, upper = z1.position_limits
    lo, hi = float(lower[1]), float(upper[1])
    rng = np.random.default_rng(5)
    draws = np.array([z1.random_configuration(rng, margin=1.2)[1] for _ in range(300)])
    assert draws.min() >= lo + 1.2
    assert draws.max() <= hi - 1.2
    assert draws.std() > 0.1  # 2.4 < hi - lo < 3.6: still drawn, not centred
    centred = z1.random_configuration(rng, margin=1.6)  # hi - lo < 3.2
    assert centred[1] == pytest.approx(0.5 * (lo + hi), abs=1e-15)


def test_angles_of_the_wrong_length_are_refused(kinova):
    with pytest.raises(ShapeError, match=r"angles has shape \(9,\); expected \(6,\)"):
        kinova.q_from_angles(np.zeros(9))


def test_compute_terms_gives_gravity_when_asked_and_the_frame_asked_for(ur5, rng):
    q, v = ur5.random_configuration(rng), rng.uniform(-1, 1, 6)
    assert ur5.compute_terms(q, v).gravity is None
    np.testing.assert_allclose(ur5.compute_terms(q, v, gravity=True).gravity, ur5.gravity(q))
    frame = ur5.frame_id("wrist_1_link")
    np.testing.assert_allclose(
        ur5.compute_terms(q, v, frame).position, ur5.frame_terms(q, None, frame).position
    )
    assert not np.allclose(
        ur5.compute_terms(q, v).position, ur5.compute_terms(q, v, frame).position
    )


def test_locks_pinocchio_cannot_reduce_are_a_urdf_error():
    """Locking z1's joint 2 alone leaves two frames named gripperStator, which Pinocchio's
    buildReducedModel cannot tell apart (a ValueError): an OpfricError names the locks."""
    with pytest.raises(URDFError, match=r"Pinocchio cannot lock the joints \['joint2'\]"):
        opfric.load_robot("z1", locked_joints={"joint2": 0.3})


def test_a_bytes_package_dir_is_refused_as_such():
    with pytest.raises(WrongTypeError, match="package_dirs must be a sequence of folder paths; "
                       "got bytes"):  # fmt: skip
        opfric.load_robot("pelican", package_dirs=b"meshes")


def test_an_unknown_locked_joint_lists_every_joint():
    with pytest.raises(JointNotFoundError, match="joints: 'elbow', 'shoulder'"):
        opfric.load_robot("pelican", locked_joints=["wrist"])


def test_a_model_past_max_joints_is_refused_by_name(tmp_path):
    model = pin.buildModelFromUrdf(str(write(tmp_path, chain(2))))
    with pytest.raises(URDFError, match="'two-link'"):
        opfric.Robot(model, name="two-link", max_joints=1)


def test_dynamics_that_grow_with_a_prismatic_joint_overflow_by_name(tmp_path):
    """An arm j1 (revolute, z), j2 (revolute, y), j3 (prismatic, along x): the mass matrix
    grows as q3^2 and gravity as q3, so both overflow at finite, absurd extensions."""
    text = chain(3).replace(
        '<joint name="j3" type="revolute">', '<joint name="j3" type="prismatic">'
    )
    text = text.replace(
        '<child link="l3"/><origin xyz="0 0 0.2"/><axis xyz="0 1 0"/>',
        '<child link="l3"/><origin xyz="0 0 0.2"/><axis xyz="1 0 0"/>',
    )
    robot = opfric.load_robot(write(tmp_path, text))
    assert abs(robot.gravity([0.0, 0.0, 1e300])).max() > 1e300  # finite up to there
    with pytest.raises(InvalidInputError, match=r"^M\(q\) overflows float64 at \|q\| = 1e\+200: "):
        robot.mass_matrix([0.0, 0.0, 1e200])
    with pytest.raises(
        InvalidInputError, match=r"^g\(q\) overflows float64 at \|q\| = 1\.7e\+308: "
    ):
        robot.gravity([0.0, 0.0, 1.7e308])


def test_a_urdf_without_joints_is_named_by_its_path(tmp_path):
    path = write(tmp_path, '<robot name="rock"><link name="base"/></robot>', "rock.urdf")
    with pytest.raises(URDFError, match="the model has no joints") as info:
        opfric.load_robot(path)
    assert str(path) in str(info.value)
