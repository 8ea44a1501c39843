"""A smooth path through waypoints at given times (docs/theory.md, "Tracking")."""

from __future__ import annotations

from numpy.typing import ArrayLike

from ..exceptions import InvalidInputError
from .base import Reference, as_points


class Waypoints(Reference):
    """Through ``points[i]`` at ``times[i]``, starting and ending at rest, with least jerk.

    The path is the minimum-jerk spline: among all paths through the points at those
    times with zero velocity and acceleration at both ends, the one of least integrated
    squared jerk, which is quintic between the points and four times continuously
    differentiable through them (so the reference and its first two derivatives are
    continuous everywhere, including at both ends). It does not stop at the interior
    points. Two points give :class:`~opfric.references.MinimumJerk`.

    For the orientation of a :class:`~opfric.tasks.pose.PoseTask`, the spline runs in
    exponential coordinates about the first point's rotation ``R_0``: ``R(t) =
    R_0 Exp(phi(t))`` through ``phi_i = log3(R_0' R_i)``, so every orientation point must
    be less than pi from the first one.

    Args:
        points: (N, dim) outputs in the task's coordinates [m, rad], N >= 2.
        times: (N,) strictly increasing times [s] on the controller's clock.
    """

    def __init__(self, points: ArrayLike, times: ArrayLike) -> None:
        pts = as_points("points", points)
        if pts.shape[0] < 2:
            raise InvalidInputError(
                f"Waypoints needs at least 2 points; got {pts.shape[0]} (use Constant(y) "
                "for a constant target)"
            )
        super().__init__(pts, times)

    def __repr__(self) -> str:
        return (
            f"Waypoints(points={len(self.times)}, dim={self.dim}, "
            f"times=[{self.start_time:g}, ..., {self.end_time:g}])"
        )
