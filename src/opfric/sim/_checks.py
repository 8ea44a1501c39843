"""Checks of :func:`~opfric.simulate`'s arguments, made once before a run starts.

Each raises an :class:`~opfric.exceptions.OpfricError` subclass whose message names the
argument, the value given and what would work; none of them runs inside the loop.
"""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np

from .._validation import FloatArray
from ..exceptions import GainError, JointLimitError, WrongTypeError
from ..robot import Robot

#: the most plant steps per control period :func:`~opfric.simulate` accepts
MAX_SUBSTEPS = 1000
#: a configuration this far outside a joint limit [rad or m] still counts as inside
LIMIT_TOLERANCE = 1e-9


def flag(name: str, value: Any) -> bool:
    """``value`` if it is a bool (Python's or NumPy's); a number or a string is refused."""
    if isinstance(value, bool | np.bool_):
        return bool(value)
    raise WrongTypeError(name, value, "bool (True or False)")


def positive_number(name: str, value: Any) -> float:
    """A finite real number > 0; a bool, a string or NaN is refused."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real):
        raise GainError(name, value, "a positive number (a float or an int, not a bool)")
    try:
        x = float(value)
    except OverflowError:  # an int beyond float range, e.g. 10**400
        raise GainError(name, value, "a finite positive number") from None
    if not math.isfinite(x):
        raise GainError(name, value, "a finite positive number")
    if x <= 0:
        raise GainError(name, value, "a positive number")
    return x


def substep_count(value: Any) -> int:
    """A whole number of plant steps per control period, in ``1..MAX_SUBSTEPS``."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Integral):
        raise GainError(
            "substeps", value, f"a whole number of plant steps per sample, 1 to {MAX_SUBSTEPS}"
        )
    n = int(value)
    if not 1 <= n <= MAX_SUBSTEPS:
        raise GainError("substeps", value, f"a whole number from 1 to {MAX_SUBSTEPS}")
    return n


def instance(name: str, value: Any, kind: type | tuple[type, ...], expected: str) -> Any:
    """``value`` if it is a ``kind``; else a :class:`WrongTypeError` saying ``expected``."""
    if not isinstance(value, kind):
        raise WrongTypeError(name, value, expected)
    return value


def bounded_joints(robot: Robot) -> dict[str, list[Any]]:
    """The joints with position limits, as plain data: ``names``, ``q_index`` (where each
    one's coordinate is in ``q``), ``lower`` and ``upper`` [rad or m].

    A joint whose lower and upper limits are equal (a URDF's way of giving none), whose
    limits are not finite, or which is continuous has no limit.
    """
    lower, upper = robot.position_limits
    out: dict[str, list[Any]] = {"names": [], "q_index": [], "lower": [], "upper": []}
    for i in range(1, robot.model.njoints):
        joint = robot.model.joints[i]
        if joint.nq != 1:
            continue
        lo, hi = float(lower[joint.idx_q]), float(upper[joint.idx_q])
        if lo < hi and math.isfinite(lo) and math.isfinite(hi):
            out["names"].append(str(robot.model.names[i]))
            out["q_index"].append(int(joint.idx_q))
            out["lower"].append(lo)
            out["upper"].append(hi)
    return out


def within_joint_limits(robot: Robot, q: FloatArray, name: str) -> None:
    """Refuse a configuration with a bounded joint (:func:`bounded_joints`) outside
    ``robot.position_limits``."""
    limits = bounded_joints(robot)
    for joint, i, lo, hi in zip(*limits.values(), strict=True):
        x = float(q[i])
        if not lo - LIMIT_TOLERANCE <= x <= hi + LIMIT_TOLERANCE:
            raise JointLimitError(name, joint, x, lo, hi)
