"""A task rebuilt from the plain data of :meth:`Task.settings` (as a saved run records it).

A run saved by :func:`~opfric.simulate` keeps ``task.settings()`` under
``settings["task_settings"]``; :func:`task_from_settings` turns it back into a task on the
same robot, so that a reader (the player) never parses ``repr(task)``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from ..exceptions import ChoiceError, InvalidInputError, ShapeError, WrongTypeError
from ..robot import Robot
from .base import Task
from .pose import PoseTask
from .position import PositionTask

__all__ = ["TASK_KINDS", "task_from_settings"]


def _position(robot: Robot, s: Mapping[str, Any]) -> Task:
    return PositionTask(robot, s.get("axes", "xyz"), **_common(s))


def _pose(robot: Robot, s: Mapping[str, Any]) -> Task:
    orientation, reference = s.get("orientation", "rpy"), _rotation(s.get("reference"))
    return PoseTask(robot, orientation, reference=reference, **_common(s))


#: every kind a task's ``settings()["kind"]`` may name: its builder and the keys it reads
TASK_KINDS: dict[str, tuple[Callable[[Robot, Mapping[str, Any]], Task], frozenset[str]]] = {
    "position": (_position, frozenset({"kind", "axes", "frame", "max_condition"})),
    "pose": (_pose, frozenset({"kind", "orientation", "reference", "frame", "max_condition"})),
}


def task_from_settings(robot: Robot, settings: Mapping[str, Any]) -> Task:
    """The task that ``settings`` (from :meth:`Task.settings`) describes, on ``robot``.

    A missing option takes the task's default (``frame``: ``robot.tip``); the constructor
    checks every value as it does for a direct call.

    Args:
        robot: the arm the task is built on.
        settings: ``task.settings()``, or the same mapping read back from a file.

    Returns:
        A :class:`~opfric.PositionTask` or :class:`~opfric.PoseTask`.

    Raises:
        WrongTypeError: ``settings`` is not a mapping, or ``frame`` is not a name.
        ChoiceError: ``kind`` is not a kind opfric rebuilds (a task of another class
            records ``kind = None``).
        InvalidInputError: a key that the kind does not have (the message lists those it
            has), or a value the task's constructor refuses.
    """
    if not isinstance(settings, Mapping):
        raise WrongTypeError("task settings", settings, "dict from Task.settings()")
    kind = settings.get("kind")
    if not isinstance(kind, str) or kind not in TASK_KINDS:
        raise ChoiceError("task kind", kind, TASK_KINDS)
    build, keys = TASK_KINDS[kind]
    unknown = sorted(str(k) for k in settings if k not in keys)
    if unknown:
        raise InvalidInputError(
            f"task settings of kind {kind!r} have unknown keys {unknown}; "
            f"the keys of this kind: {sorted(keys)}"
        )
    return build(robot, settings)


def _common(s: Mapping[str, Any]) -> dict[str, Any]:
    """The options of every task: ``frame`` (a name, or ``None`` for the robot's tip) and
    ``max_condition``."""
    frame = s.get("frame")
    if frame is not None and not isinstance(frame, str):
        raise WrongTypeError("task frame", frame, "frame name (str) or None")
    return {"frame": frame, "max_condition": s.get("max_condition", 1e4)}


def _rotation(value: Any) -> np.ndarray | None:
    """A rotation given as nested lists, as a (3, 3) array (checked by the task)."""
    if value is None:
        return None
    try:
        matrix = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ShapeError("task reference", (), "a 3 x 3 rotation matrix (nested lists)") from None
    if matrix.shape != (3, 3):
        raise ShapeError("task reference", matrix.shape, "(3, 3), a rotation matrix")
    return matrix
