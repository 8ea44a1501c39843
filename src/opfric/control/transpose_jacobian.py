"""Transpose-Jacobian regulation with friction compensation (beyond the paper).

The paper's conclusion names transpose-Jacobian controllers (its references [7], [8],
[14]: Takegaki and Arimoto) as the next design to study. The law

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
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray
from ..exceptions import InvalidInputError
from ..tasks.base import Task
from .base import TaskSpaceController
from .compensation import Compensation


class TransposeJacobianController(TaskSpaceController):
    """``tau = J' Kp ytilde - Kv qd + g(q) + tau_f``, sampled every ``dt``.

    Args:
        task: the output y = h(q), with ``task.dim == robot.nv``.
        kp: task-space stiffness Kp [N/m, N m/rad], (dim, dim): a scalar, a diagonal or
            an SPD matrix.
        kv: joint damping Kv [N m s/rad], (nv, nv), same forms.
        compensation: the friction compensation (default none).
        dt: sampling period [s].
        check_margins: warn at :meth:`reset` when the observer's discrete-time margins
            are past their limits.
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
        super().__init__(
            task,
            kp=kp,
            kv=kv,
            kv_space="joint",
            compensation=compensation,
            dt=dt,
            check_margins=check_margins,
        )

    def step(self, q: FloatArray, v: FloatArray, *, out: FloatArray | None = None) -> FloatArray:
        """One sample: the torque [N m] for measured ``(q, v)``; advances the state.

        Inputs are not validated here (this is the real-time path).

        Args:
            q: measured configuration, (nq,).
            v: measured joint velocity [rad/s], (nv,).
            out: if given, an array of shape (nv,) the torque is written into and
                returned; else a new array.
        """
        y_d = self.y_desired
        if y_d is None:
            raise InvalidInputError("set_target(y_desired) must be called before step()")
        terms = self.robot.compute_terms(q, v, self.task.frame_id, gravity=True)
        state = self.task.evaluate(terms)
        error = self.task.error(y_d, state.y)
        g = terms.gravity
        assert g is not None  # asked for
        nominal = state.jacobian.T @ (self.kp @ error) - self.kv @ v  # (nv,) [N m]
        # the acceleration this law commands: tau = M u + C qd + g + tau_f
        u = np.asarray(
            np.linalg.solve(terms.mass_matrix, nominal + g - terms.nonlinear), dtype=np.float64
        )
        comp = self.compensation
        tau: FloatArray = nominal + g + comp.torque(v)
        self._advance(v, u, state, error)
        return self._result(tau, out)

    def check_singularity(self, q: FloatArray) -> None:
        """Nothing to check: the law inverts no Jacobian (only M, always invertible)."""
