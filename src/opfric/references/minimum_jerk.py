"""The minimum-jerk move from a start to a goal (docs/theory.md, "Tracking")."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .._validation import as_vector, finite_scalar, positive_scalar
from ..exceptions import InvalidInputError, ShapeError
from .base import Reference


class MinimumJerk(Reference):
    """From ``start`` at rest to ``goal`` at rest in ``duration``, with least jerk.

    With ``s = (t - start_time) / duration`` clipped to [0, 1],

    .. math:: y_d(t) = y_0 + (y_1 - y_0) (10 s^3 - 15 s^4 + 6 s^5)

    component by component for positions, and on the rotation for the orientation of a
    :class:`~opfric.tasks.pose.PoseTask` (the geodesic ``R_0 Exp(s_5(t) log3(R_0' R_1))``
    with the same time scaling ``s_5``, converted to the task's roll-pitch-yaw or rotation
    vector when bound). Velocity and acceleration are zero at both ends.

    Args:
        start: the output at ``start_time`` in the task's coordinates [m, rad], (dim,).
        goal: the output at ``start_time + duration``, (dim,).
        duration: the length of the move [s], > 0.
        start_time: when the move begins on the controller's clock [s].
    """

    def __init__(
        self, start: ArrayLike, goal: ArrayLike, duration: float, *, start_time: float = 0.0
    ) -> None:
        y0 = as_vector("start", start)
        y1 = as_vector("goal", goal)
        if y1.shape != y0.shape:
            raise ShapeError("goal", y1.shape, f"{y0.shape}, the shape of start")
        length = positive_scalar("duration", duration)
        t0 = finite_scalar("start_time", start_time, "a finite number of seconds")
        if not np.isfinite(t0 + length) or t0 + length <= t0:
            raise InvalidInputError(
                f"start_time = {t0:g} s and duration = {length:g} s: the move must end "
                "after it starts, at a finite time (a duration too small to add to "
                "start_time, or too large, is refused)"
            )
        super().__init__(np.stack((y0, y1)), np.array([t0, t0 + length]))

    @property
    def duration(self) -> float:
        """The length of the move [s]."""
        return self.end_time - self.start_time

    def __repr__(self) -> str:
        return (
            f"MinimumJerk(start={np.round(self.points[0], 6).tolist()}, "
            f"goal={np.round(self.points[1], 6).tolist()}, duration={self.duration:g}"
            + (f", start_time={self.start_time:g})" if self.start_time else ")")
        )
