"""Transpose-Jacobian regulation and tracking with friction compensation (beyond the paper).

The paper's conclusion names transpose-Jacobian controllers (its references [7], [8],
[14]: Takegaki and Arimoto) as the next design to study. The regulation law

    tau = J' Kp ytilde - Kv qd + g(q) + tau_f

inverts no Jacobian, so it regulates through kinematic singularities the
resolved-acceleration law (7) must stop at. With the plant (1) and the Dahl observer
``tau_f = Fv qd + Sigma0 zhat``, the closed loop is

    M qdd + C qd = J' Kp ytilde - Kv qd + Sigma0 ztilde,

and the observer, fed the acceleration the law commands,
``u = M^-1 (J' Kp ytilde - Kv qd - C qd)`` (so that ``tau = M u + C qd + g + tau_f``),
keeps its error dynamics (11) and its exponential convergence. With ``ztilde = 0`` the
function ``V = 1/2 qd'M qd + 1/2 ytilde' Kp ytilde`` has ``dV/dt = -qd'Kv qd``
(``dM/dt - 2C`` skew-symmetric): LaSalle gives ``ytilde -> 0`` wherever J has full rank at
the rest points; the exponentially vanishing ``Sigma0 ztilde`` does not change that.

While the reference moves, the law is its PD+ counterpart (docs/theory.md, "The
transpose-Jacobian law while tracking"), with the joint reference velocity
``qd_r = J^# y_d'`` and ``qd_r' = J^# (y_d'' - Jdot qd_r)``:

    tau = M qd_r' + C(q, qd) qd_r + g + J' Kp ytilde + Kv (qd_r - qd) + tau_f [+ N' M u0]

which is the regulation law when ``y_d' = y_d'' = 0``. On a redundant arm ``J^#`` is the
dynamically consistent inverse of :mod:`opfric.control.redundancy` and the posture enters
as the null-space torque ``N' M u0`` (docs/theory.md, "The transpose-Jacobian law with a
posture").
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from .._validation import FloatArray
from ..exceptions import KinematicSingularityError, RepresentationSingularityError
from ..tasks.base import Task
from .base import TaskSpaceController
from .compensation import Compensation
from .redundancy import Posture, null_space_torque, resolve_acceleration


class TransposeJacobianController(TaskSpaceController):
    """``tau = J' Kp ytilde - Kv qd + g(q) + tau_f``, with its PD+ feed-forward while the
    reference moves and a null-space posture torque on a redundant arm, every ``dt``.

    Args:
        task: the output y = h(q), with ``task.dim <= robot.nv``.
        kp: task-space stiffness Kp [N/m, N m/rad], (dim, dim): a scalar, a diagonal or
            an SPD matrix.
        kv: joint damping Kv [N m s/rad], (nv, nv), same forms.
        compensation: the friction compensation (default none).
        dt: sampling period [s].
        check_margins: warn at :meth:`reset` when the observer's discrete-time margins
            are past their limits.
        posture: required on a redundant arm, refused on a square one (see
            :class:`~opfric.control.base.TaskSpaceController`); its ``u0`` [rad/s^2]
            enters as the torque ``N' M u0``.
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
        posture: Posture | None = None,
    ) -> None:
        super().__init__(
            task,
            kp=kp,
            kv=kv,
            kv_space="joint",
            compensation=compensation,
            dt=dt,
            check_margins=check_margins,
            posture=posture,
        )
        nv = self.robot.nv
        self._qd_r = np.zeros(nv)  # the joint reference velocity [rad/s]
        self._qdd_r = np.zeros(nv)  # its time derivative [rad/s^2]
        self._posture_torque = np.zeros(nv)  # N' M u0 [N m]
        self._inverted = False  # whether the last step inverted a square J (feed-forward)

    def step(self, q: FloatArray, v: FloatArray, *, out: FloatArray | None = None) -> FloatArray:
        """One sample at the clock's time: the torque [N m] for measured ``(q, v)``;
        advances the observer's state and the clock.

        Inputs are not validated here (this is the real-time path).

        Args:
            q: measured configuration, (nq,).
            v: measured joint velocity [rad/s], (nv,).
            out: if given, an array of shape (nv,) the torque is written into and
                returned; else a new array.

        Raises:
            InvalidInputError: no reference (or target) was set.
            KinematicSingularityError: a square task's ``J`` is exactly singular while
                the reference moves (the feed-forward inverts it).
        """
        bound = self._bound
        if bound is None:
            raise self._no_reference()
        terms = self.robot.compute_terms(q, v, self.task.frame_id, gravity=True)
        try:
            state = self.task.evaluate(terms)
        except RepresentationSingularityError as exc:  # the task sees no q: name it
            raise exc.at(np.asarray(q).tolist()) from None
        y_d, y_d_dot, y_d_ddot = self._reference_now(bound)
        error = self.task.error(y_d, state.y)
        g = terms.gravity
        assert g is not None  # asked for
        M = terms.mass_matrix
        J = state.jacobian
        nominal = J.T @ (self.kp @ error) - self.kv @ v  # (nv,) [N m]
        moving = bool(y_d_dot.any() or y_d_ddot.any())
        self._inverted = moving and not self.redundant
        if moving:  # the PD+ feed-forward while the reference moves
            nominal += self._feed_forward(q, v, J, state.jacobian_dot, M, y_d_dot, y_d_ddot)
        if self.redundant:
            u0 = self._posture_acceleration(q, v)
            null_space_torque(J, M, M @ u0, self._posture_torque)
            nominal += self._posture_torque
        # the acceleration this law commands: tau = M u + C qd + g + tau_f
        u = np.asarray(np.linalg.solve(M, nominal + g - terms.nonlinear), dtype=np.float64)
        tau: FloatArray = nominal + g + self.compensation.torque(v)
        self._advance(v, u, state, error)
        return self._result(tau, out)

    def _feed_forward(
        self,
        q: FloatArray,
        v: FloatArray,
        J: FloatArray,
        jdot: FloatArray | None,
        M: FloatArray,
        y_d_dot: FloatArray,
        y_d_ddot: FloatArray,
    ) -> FloatArray:
        """``M qd_r' + C(q, qd) qd_r + Kv qd_r`` [N m] with ``qd_r = J^# y_d'`` and
        ``qd_r' = J^# (y_d'' - Jdot qd_r)``; ``C(q, qd)`` is Pinocchio's Coriolis matrix
        (the factorisation with ``dM/dt - 2 C`` skew-symmetric)."""
        assert jdot is not None  # compute_terms always provides dJ/dt
        qd_r, qdd_r = self._qd_r, self._qdd_r
        if self.redundant:
            zero = np.zeros(self.robot.nv)
            resolve_acceleration(J, M, y_d_dot, zero, qd_r)
            resolve_acceleration(J, M, y_d_ddot - jdot @ qd_r, zero, qdd_r)
        else:
            try:
                qd_r[:] = np.linalg.solve(J, y_d_dot)
                qdd_r[:] = np.linalg.solve(J, y_d_ddot - jdot @ qd_r)
            except np.linalg.LinAlgError:
                raise KinematicSingularityError(
                    np.asarray(q).tolist(), math.inf, self.task.max_condition
                ) from None
        C = pin.computeCoriolisMatrix(self.robot.model, self.robot.data, q, v)
        result: FloatArray = M @ qdd_r + C @ qd_r + self.kv @ qd_r
        return result

    def check_singularity(self, q: FloatArray) -> None:
        """Raise :class:`SingularityError` if the last step inverted a square ``J`` (its
        feed-forward, while the reference moves) at a singular configuration; otherwise
        nothing to check: the law inverts no Jacobian (only M, always invertible), and a
        redundant arm's inverse is damped."""
        if self._inverted:
            super().check_singularity(q)
