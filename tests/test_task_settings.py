"""Task.settings() and task_from_settings: a task as plain data, and the same task back."""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest

import opfric
from opfric.exceptions import (
    ChoiceError,
    FrameNotFoundError,
    GainError,
    InvalidInputError,
    ShapeError,
    WrongTypeError,
)
from opfric.tasks import Task, TaskState, task_from_settings
from opfric.tasks.settings import TASK_KINDS

REFERENCE = pin.rpy.rpyToMatrix(0.3, -0.2, 1.0)  # a rotation far from the identity


@pytest.fixture(
    params=["pelican-xz", "z1-xyz", "ur5-rpy", "ur5-rotvec", "kinova-rpy"],
)
def task(request, pelican, ur5, kinova, z1_3dof) -> Task:
    """Every shipped task class and option, with non-default values where there are any."""
    return {
        "pelican-xz": lambda: opfric.PositionTask(pelican, axes="xz"),
        "z1-xyz": lambda: opfric.PositionTask(z1_3dof, "zxy", frame="link05", max_condition=3e3),
        "ur5-rpy": lambda: opfric.PoseTask(ur5, "rpy", max_condition=2e3),
        "ur5-rotvec": lambda: opfric.PoseTask(ur5, "rotvec", reference=REFERENCE),
        "kinova-rpy": lambda: opfric.PoseTask(kinova, "rpy"),
    }[request.param]()


def test_settings_are_plain_data_and_rebuild_the_same_task(task, rng):
    """Through JSON (as a saved run stores them), the settings rebuild a task of the same
    class whose output, Jacobian and its derivative are the original's at random (q, v)."""
    data = json.loads(json.dumps(task.settings()))
    assert data == task.settings()
    assert data["kind"] in TASK_KINDS and data["frame"] == task.frame
    rebuilt = task_from_settings(task.robot, data)
    assert type(rebuilt) is type(task) and rebuilt.settings() == task.settings()
    robot = task.robot
    lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    for _ in range(3):
        q = pin.randomConfiguration(robot.model, np.maximum(lo, -2.0), np.minimum(hi, 2.0))
        v = rng.uniform(-1.0, 1.0, robot.nv)
        a, b = task.state(q, v), rebuilt.state(q, v)
        np.testing.assert_array_equal(b.y, a.y)
        np.testing.assert_array_equal(b.jacobian, a.jacobian)
        np.testing.assert_array_equal(b.jacobian_dot, a.jacobian_dot)


def test_each_kind_names_the_class_that_reports_it(pelican, ur5):
    """The table of kinds and the classes' own ``settings()["kind"]`` agree."""
    made = {
        "position": opfric.PositionTask(pelican, "xz"),
        "pose": opfric.PoseTask(ur5),
    }
    assert set(made) == set(TASK_KINDS)
    for kind, original in made.items():
        assert original.settings()["kind"] == kind
        assert type(task_from_settings(original.robot, original.settings())) is type(original)


def test_missing_options_take_the_task_defaults(pelican, ur5):
    position = task_from_settings(pelican, {"kind": "position", "axes": "xz"})
    assert position.frame == pelican.tip and position.max_condition == 1e4
    pose = task_from_settings(ur5, {"kind": "pose"})
    assert isinstance(pose, opfric.PoseTask) and pose.orientation == "rpy"
    assert pose.settings()["reference"] is None


def test_the_rotation_vector_reference_is_kept(ur5):
    settings = opfric.PoseTask(ur5, "rotvec", reference=REFERENCE).settings()
    np.testing.assert_array_equal(settings["reference"], REFERENCE)
    rebuilt = task_from_settings(ur5, settings)
    assert isinstance(rebuilt, opfric.PoseTask)
    np.testing.assert_array_equal(rebuilt.reference, REFERENCE)


class _Distance(Task):
    """A task of the user's own: the tip's distance from the base and its height."""

    @property
    def dim(self) -> int:
        return 2

    def evaluate(self, terms) -> TaskState:  # pragma: no cover - never evaluated here
        raise NotImplementedError


def test_a_task_of_another_class_is_recorded_but_not_rebuilt(pelican):
    own = _Distance(pelican)
    settings = own.settings()
    assert settings == {"kind": None, "frame": pelican.tip, "max_condition": 1e4}
    with pytest.raises(ChoiceError, match=r"unknown task kind None; valid choices: 'pose'"):
        task_from_settings(pelican, settings)


@pytest.mark.parametrize(
    ("settings", "error", "match"),
    [
        ("PositionTask(axes='xz')", WrongTypeError, r"task settings must be a dict"),
        ({"axes": "xz"}, ChoiceError, r"unknown task kind None"),
        ({"kind": "joint"}, ChoiceError, r"unknown task kind 'joint'.*'pose', 'position'"),
        ({"kind": ["pose"]}, ChoiceError, r"unknown task kind \['pose'\]"),
        (
            {"kind": "position", "axes": "xz", "orientation": "rpy"},
            InvalidInputError,
            r"unknown keys \['orientation'\]; the keys of this kind: \['axes', 'frame'",
        ),
        ({"kind": "position", "axes": "xq"}, ChoiceError, r"unknown axes 'xq'"),
        ({"kind": "position", "axes": "xz", "frame": 3}, WrongTypeError, r"task frame must be"),
        ({"kind": "position", "axes": "xz", "frame": "hand"}, FrameNotFoundError, r"'hand'"),
        (
            {"kind": "position", "axes": "xz", "max_condition": "big"},
            GainError,
            r"max_condition must be a positive number; got 'big'",
        ),
    ],
)
def test_bad_position_settings_name_the_value(pelican, settings, error, match):
    with pytest.raises(error, match=match):
        task_from_settings(pelican, settings)


@pytest.mark.parametrize(
    ("reference", "error", "match"),
    [
        ([[1, 0, 0], [0, 1]], ShapeError, r"task reference .*3 x 3 rotation matrix"),
        ([[1j, 0, 0], [0, 1, 0], [0, 0, 1]], ShapeError, r"task reference"),
        (np.eye(4).tolist(), ShapeError, r"task reference has shape \(4, 4\); expected \(3, 3\)"),
        ((2.0 * np.eye(3)).tolist(), GainError, r"reference must be a 3 x 3 rotation"),
        ([[float("nan")] * 3] * 3, GainError, r"reference must be a 3 x 3 rotation"),
    ],
)
def test_bad_references_name_the_value(ur5, reference, error, match):
    settings = {"kind": "pose", "orientation": "rotvec", "reference": reference}
    with pytest.raises(error, match=match):
        task_from_settings(ur5, settings)
