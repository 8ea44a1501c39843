"""Position and roll-pitch-yaw orientation of the tip: y = (p, rpy) in R^6."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .._overrides import overrides
from .._validation import FloatArray
from ..exceptions import ChoiceError, RepresentationSingularityError
from ..robot import FrameTerms, Robot
from .base import Task, TaskState

ORIENTATIONS = ("rpy",)


def rpy_rate_matrix(rpy: FloatArray) -> FloatArray:
    """E(rpy) with ``omega = E(rpy) d(rpy)/dt``, omega in the world frame.

    Pinocchio's convention ``R = Rz(yaw) Ry(pitch) Rx(roll)`` gives
    ``E = [Rz Ry e_x, Rz e_y, e_z]``, singular at pitch = +-pi/2.
    """
    _, p, y = rpy
    cp, sp, cy, sy = np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array([[cy * cp, -sy, 0.0], [sy * cp, cy, 0.0], [-sp, 0.0, 1.0]])


def rpy_rate_matrix_inverse(rpy: FloatArray) -> FloatArray:
    """E(rpy)^-1 in closed form (``d(rpy)/dt = E^-1 omega``)."""
    _, p, y = rpy
    cp, sp, cy, sy = np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array([[cy / cp, sy / cp, 0.0], [-sy, cy, 0.0], [cy * sp / cp, sy * sp / cp, 1.0]])


def rpy_rate_matrix_dot(rpy: FloatArray, rpy_dot: FloatArray) -> FloatArray:
    """dE/dt along ``d(rpy)/dt``."""
    _, p, y = rpy
    _, dp, dy = rpy_dot
    cp, sp, cy, sy = np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array(
        [
            [-sy * cp * dy - cy * sp * dp, -cy * dy, 0.0],
            [cy * cp * dy - sy * sp * dp, -sy * dy, 0.0],
            [-cp * dp, 0.0, 0.0],
        ]
    )


class PoseTask(Task):
    """``y = (p, rpy)``: tip position [m] and roll-pitch-yaw [rad] in the world frame.

    With ``J_geom = (J_v; J_w)`` the world-aligned geometric Jacobian,

    .. math:: J = \\operatorname{blockdiag}(I, E(rpy)^{-1}) J_{geom}

    and ``dJ/dt = (dJ_v; E^-1 dJ_w - E^-1 dE E^-1 J_w)``. The roll-pitch-yaw angles are
    Pinocchio's (``pin.rpy.matrixToRpy``); E is singular at pitch = +-pi/2 (a
    representation singularity, reported by :class:`RepresentationSingularityError`).

    Args:
        robot: a 6-DOF arm.
        orientation: the orientation parameterisation; ``"rpy"``.
        frame: the output frame; defaults to ``robot.tip``.
        max_condition: see :class:`~opfric.tasks.base.Task`; also bounds cond(E).
    """

    angular = (3, 4, 5)

    def __init__(
        self,
        robot: Robot,
        orientation: str = "rpy",
        *,
        frame: str | None = None,
        max_condition: float = 1e4,
    ) -> None:
        if orientation not in ORIENTATIONS:
            raise ChoiceError("orientation", orientation, ORIENTATIONS)
        self.orientation = orientation
        super().__init__(robot, frame=frame, max_condition=max_condition)
        # |cos(pitch)| below this makes cond(E) exceed max_condition (cond(E) ~ 2/|cos p|)
        self._min_cos_pitch = 2.0 / self.max_condition

    @property
    def dim(self) -> int:
        return 6

    def evaluate(self, terms: FrameTerms) -> TaskState:
        rpy = np.asarray(pin.rpy.matrixToRpy(terms.rotation))
        if abs(np.cos(rpy[1])) < self._min_cos_pitch:
            cond = float(np.linalg.cond(rpy_rate_matrix(rpy)))
            raise RepresentationSingularityError(None, cond, self.max_condition, float(rpy[1]))
        e_inv = rpy_rate_matrix_inverse(rpy)
        Jg = terms.jacobian
        J = np.empty_like(Jg)
        J[:3] = Jg[:3]
        J[3:] = e_inv @ Jg[3:]
        jdot = None
        if terms.jacobian_dot is not None and terms.velocity is not None:
            rpy_dot = e_inv @ (Jg[3:] @ terms.velocity)
            e_dot = rpy_rate_matrix_dot(rpy, rpy_dot)
            jdot = np.empty_like(Jg)
            jdot[:3] = terms.jacobian_dot[:3]
            jdot[3:] = e_inv @ (terms.jacobian_dot[3:] - e_dot @ J[3:])
        y = np.concatenate((terms.position, rpy))
        return TaskState(y=y, jacobian=J, jacobian_dot=jdot, geometric=Jg)

    def kernel_spec(self) -> tuple[int, np.ndarray] | None:
        if overrides(self, PoseTask, "evaluate", "error"):
            return None  # a subclass with its own maths runs the NumPy path
        return 1, np.zeros(0, dtype=np.int64)

    def __repr__(self) -> str:
        return f"PoseTask(orientation={self.orientation!r}, frame={self.frame!r})"
