"""The resolved-acceleration pose controller (7), with a friction compensation."""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, gain_matrix, positive_scalar
from ..exceptions import InvalidInputError, ShapeError
from ..tasks.base import Task, TaskState
from .compensation import Compensation, NoCompensation


class MarginWarning(UserWarning):
    """A discrete-time margin of the loop is past its documented limit."""


class ResolvedAccelerationController:
    """Resolved-acceleration control (7) plus a friction compensation, sampled every ``dt``.

    At each sample, from one Pinocchio pass at the measured ``(q, v)``:

    .. math::

        u &= J^{-1} (K_p \\tilde y - K_v J \\dot q - \\dot J \\dot q) \\\\
        \\tau &= M u + C \\dot q + g + \\tau_f

    where ``tau_f`` is the compensation's torque: ``Fv qd + Sigma0 zhat`` for the Dahl
    observer (7)-(9), ``Fv qd + Fc sign(qd)`` for (17), ``Fv qd`` for (18), zero for the
    plain law. The compensation's state is then advanced once, over ``dt`` with ``u`` and
    ``v`` held.

    Args:
        task: the output y = h(q), with ``task.dim == robot.nv``.
        kp: proportional gain Kp [1/s^2]: a scalar, a diagonal or a symmetric positive
            definite matrix.
        kv: derivative gain Kv [1/s], same forms.
        compensation: the friction compensation (default :class:`NoCompensation`).
        dt: sampling period [s].
        check_margins: warn at :meth:`reset` when a discrete-time margin of
            :func:`~opfric.control.certificate.certificate` is past its limit.
    """

    def __init__(
        self,
        task: Task,
        *,
        kp: ArrayLike,
        kv: ArrayLike,
        compensation: Compensation | None = None,
        dt: float = 1e-3,
        check_margins: bool = True,
    ) -> None:
        self.task = task
        self.robot = task.robot
        n = task.dim
        self.kp = gain_matrix("kp", kp, n)  # (n, n) [1/s^2]
        self.kv = gain_matrix("kv", kv, n)  # (n, n) [1/s]
        self.compensation = compensation if compensation is not None else NoCompensation()
        if self.compensation.n_joints not in (None, self.robot.nv):
            raise ShapeError(
                f"compensation {self.compensation!r}",
                (self.compensation.n_joints or 0,),
                f"parameters for the robot's {self.robot.nv} joints",
            )
        self.dt = positive_scalar("dt", dt)
        self.check_margins = check_margins
        self.y_desired: FloatArray | None = None
        self.q_desired: FloatArray | None = None
        #: output, pose error, resolved acceleration and z_hat of the last step
        self.last_state: TaskState | None = None
        self.last_error = np.zeros(n)
        self.last_u = np.zeros(n)
        self.last_z_hat = np.zeros(self.compensation.state_dim)

    # --- set-up -------------------------------------------------------------------------

    def set_target(self, y_desired: ArrayLike, *, q_guess: ArrayLike | None = None) -> None:
        """Set the constant target pose y_d.

        The target is checked by inverse kinematics from ``q_guess`` (default: the last
        configuration given to :meth:`reset`, else the neutral one): a target the task
        cannot reach, or one at a singular configuration, is refused.

        Raises:
            InverseKinematicsError: the target is unreachable.
            SingularityError: the target's configuration is singular.
        """
        y_d = self.task.check_output(y_desired, "y_desired")
        guess = q_guess if q_guess is not None else getattr(self, "_q_reset", None)
        self.q_desired = self.task.inverse_kinematics(y_d, guess)
        self.y_desired = y_d

    def reset(
        self, q: ArrayLike, v: ArrayLike | None = None, *, z_hat0: ArrayLike | None = None
    ) -> None:
        """Start a run at ``(q, v)`` (``v`` defaults to rest), with estimate ``z_hat0``."""
        qq = self.robot.check_q(q)
        vv = np.zeros(self.robot.nv) if v is None else self.robot.check_v(v)
        self._q_reset = qq
        self.compensation.reset(vv, z_hat0)
        self.last_z_hat = self.compensation.z_hat.copy()
        if self.check_margins and self.compensation.state_dim:
            from .certificate import certificate

            for message in certificate(self, qq).warnings:
                warnings.warn(message, MarginWarning, stacklevel=2)

    # --- the control step ---------------------------------------------------------------

    def step(self, q: FloatArray, v: FloatArray) -> FloatArray:
        """One sample of (7): the torque [N m] for measured ``(q, v)``; advances the state.

        Inputs are not validated here (this is the real-time path): pass arrays of shape
        (nq,) and (nv,).
        """
        y_d = self.y_desired
        if y_d is None:
            raise InvalidInputError("set_target(y_desired) must be called before step()")
        terms = self.robot.compute_terms(q, v, self.task.frame_id)
        state = self.task.evaluate(terms)
        J = state.jacobian
        jdot = state.jacobian_dot
        assert jdot is not None  # compute_terms always provides dJ/dt
        error = self.task.error(y_d, state.y)
        rhs = self.kp @ error - self.kv @ (J @ v) - jdot @ v
        u = np.asarray(np.linalg.solve(J, rhs), dtype=np.float64)
        comp = self.compensation
        tau: FloatArray = terms.mass_matrix @ u + terms.nonlinear + comp.torque(v)
        if comp.state_dim:
            self.last_z_hat = comp.z_hat.copy()
        comp.advance(v, u, self.dt)
        self.last_state, self.last_error, self.last_u = state, error, u
        return tau

    def settings(self) -> dict[str, Any]:
        """The controller's parameters, as plain data (saved with a trajectory)."""
        comp = self.compensation
        out: dict[str, Any] = {
            "controller": type(self).__name__,
            "task": repr(self.task),
            "kp": self.kp.tolist(),
            "kv": self.kv.tolist(),
            "dt": self.dt,
            "compensation": repr(comp),
        }
        if self.y_desired is not None:
            out["y_desired"] = self.y_desired.tolist()
        return out

    def __repr__(self) -> str:
        return (
            f"ResolvedAccelerationController({self.task!r}, compensation={self.compensation!r}, "
            f"dt={self.dt})"
        )
