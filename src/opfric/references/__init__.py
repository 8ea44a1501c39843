"""References ``y_d(t)`` for a task's output: constant, minimum-jerk move, waypoints.

A reference is given in the task's coordinates and bound to one task
(:meth:`Reference.bind`); the bound reference evaluates ``y_d``, ``dy_d/dt`` and
``d2y_d/dt2`` at any time without allocating (docs/theory.md, "Tracking").
"""

from .base import BoundReference, Reference, ReferenceData, ReferenceSample
from .constant import Constant
from .minimum_jerk import MinimumJerk
from .waypoints import Waypoints

__all__ = [
    "BoundReference",
    "Constant",
    "MinimumJerk",
    "Reference",
    "ReferenceData",
    "ReferenceSample",
    "Waypoints",
]
