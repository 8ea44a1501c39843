"""Position of the tip along chosen world axes (the paper's output on the Pelican)."""

from __future__ import annotations

from typing import Any

import numpy as np

from .._kernel_spec import TaskKind, TaskSpec
from .._overrides import overrides
from ..exceptions import ChoiceError
from ..robot import FrameTerms, Robot
from .base import Task, TaskState

_AXES = {"x": 0, "y": 1, "z": 2}


class PositionTask(Task):
    """``y = (p_a)_{a in axes}``: the tip's world position along ``axes`` [m].

    The analytical Jacobian is the matching rows of the linear part of the world-aligned
    geometric Jacobian, and dJ/dt the same rows of its time variation.

    Args:
        robot: the arm.
        axes: any non-empty subset of ``"xyz"``, in order (``"xz"`` for the Pelican).
        frame: the output frame; defaults to ``robot.tip``.
        max_condition: see :class:`~opfric.tasks.base.Task`.
    """

    def __init__(
        self,
        robot: Robot,
        axes: str = "xyz",
        *,
        frame: str | None = None,
        max_condition: float = 1e4,
    ) -> None:
        if (
            not isinstance(axes, str)
            or not axes
            or any(a not in _AXES for a in axes)
            or len(set(axes)) != len(axes)
        ):
            raise ChoiceError("axes", axes, ["x", "y", "z", "xy", "xz", "yz", "xyz"])
        self.axes = axes
        self._rows = np.array([_AXES[a] for a in axes], dtype=int)
        super().__init__(robot, frame=frame, max_condition=max_condition)

    @property
    def dim(self) -> int:
        return len(self.axes)

    def evaluate(self, terms: FrameTerms) -> TaskState:
        rows = self._rows
        J = terms.jacobian[rows]
        jdot = None if terms.jacobian_dot is None else terms.jacobian_dot[rows]
        return TaskState(y=terms.position[rows], jacobian=J, jacobian_dot=jdot, geometric=J)

    def kernel_spec(self) -> TaskSpec | None:
        """The compiled step's ``POSITION`` kind with the world axes (``None`` for a
        subclass with its own maths)."""
        if overrides(self, PositionTask, "evaluate", "error"):
            return None  # a subclass with its own maths runs the NumPy path
        return TaskSpec(TaskKind.POSITION, self._rows.astype(np.int64))

    def __repr__(self) -> str:
        return f"PositionTask(axes={self.axes!r}, frame={self.frame!r})"

    def settings(self) -> dict[str, Any]:
        """``{"kind": "position", "axes": ..., "frame": ..., "max_condition": ...}``."""
        return {**super().settings(), "kind": "position", "axes": self.axes}
