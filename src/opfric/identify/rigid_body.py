"""The rigid-body part of the torque, from the URDF through Pinocchio.

What the drives apply and the rigid arm does not use is friction, (1) in docs/theory.md:

    tau_f = tau - (M(q) qdd + C(q, qd) qd + g(q))

evaluated by the recursive Newton-Euler algorithm at the measured (smoothed) motion.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .._validation import FloatArray
from ..robot import Robot

__all__ = ["inverse_dynamics"]


def inverse_dynamics(
    robot: Robot, angles: FloatArray, rates: FloatArray, accelerations: FloatArray
) -> FloatArray:
    """``M(q) qdd + C(q, qd) qd + g(q)`` [N m] at every sample, shape (N, nv).

    Args:
        robot: the arm (its URDF's rigid body).
        angles: joint angles [rad], one per joint, shape (N, nv).
        rates: joint rates [rad/s], shape (N, nv).
        accelerations: joint accelerations [rad/s^2], shape (N, nv).
    """
    model, data, rnea = robot.model, robot.data, pin.rnea
    direct = robot.nq == robot.nv
    out = np.empty_like(rates)
    for k in range(angles.shape[0]):
        q = angles[k] if direct else robot.q_from_angles(angles[k])
        out[k] = rnea(model, data, q, rates[k], accelerations[k])
    return out
