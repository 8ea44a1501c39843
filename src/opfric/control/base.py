"""What every task-space regulator shares: gains, target, compensation, results, settings.

A controller samples ``(q, v)`` every ``dt``, computes a torque from one Pinocchio pass,
and advances its compensation's state once. It hands the compensation the joint
acceleration ``u`` it commands, the one for which ``tau = M u + C qd + g + tau_f``: that
identity is what the Dahl observer's error dynamics (11) rest on, whatever the law.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from .._kernel_spec import StepMatrix, StepRow, step_matrix_start, step_work_rows
from .._validation import FloatArray, gain_matrix, positive_scalar
from .._warnings import warn
from ..exceptions import ShapeError, WrongTypeError
from ..tasks.base import Task, TaskState
from .compensation import Compensation, NoCompensation
from .margins import MarginWarning, discrete_margins

__all__ = ["MarginWarning", "TaskSpaceController"]


class TaskSpaceController(ABC):
    """Base class: regulation of ``task``'s output to a constant target.

    Args:
        task: the output y = h(q), with ``task.dim == robot.nv``.
        kp: proportional gain, (dim, dim): a scalar, a diagonal or an SPD matrix.
        kv: derivative gain, same forms, in task space ((dim, dim)) or joint space
            ((nv, nv)) as ``kv_space`` says.
        kv_space: ``"task"`` or ``"joint"``: where the law applies ``kv``.
        compensation: the friction compensation (default :class:`NoCompensation`).
        dt: sampling period [s].
        check_margins: warn at :meth:`reset` when a discrete-time margin of the observer
            (:func:`~opfric.control.margins.discrete_margins`) is past its limit.

    Raises:
        WrongTypeError: ``task`` is not a :class:`~opfric.tasks.Task` or ``compensation``
            not a :class:`Compensation` (a friction model is not one: wrap it, e.g.
            ``DahlObserver(model, k0)``).
        ShapeError: the compensation is for another number of joints.
        GainError, NonFiniteError: a gain or ``dt`` is not valid.
    """

    #: the arithmetic of :meth:`step`: ``"numpy"``, or ``"numba"`` for a compiled law
    backend: str = "numpy"

    def __init__(
        self,
        task: Task,
        *,
        kp: ArrayLike,
        kv: ArrayLike,
        kv_space: Literal["task", "joint"],
        compensation: Compensation | None,
        dt: float,
        check_margins: bool,
    ) -> None:
        if not isinstance(task, Task):
            raise WrongTypeError(
                "task", task, "Task (e.g. opfric.PositionTask(robot) or opfric.PoseTask(robot))"
            )
        if compensation is not None and not isinstance(compensation, Compensation):
            raise WrongTypeError(
                "compensation",
                compensation,
                "Compensation (NoCompensation(), ViscousCompensation(fv), "
                "ViscousCoulombCompensation(fv, fc), DahlObserver(dahl, k0), "
                "LuGreObserver(lugre, k0)); a friction model is wrapped by one of them",
            )
        self.task = task
        self.robot = task.robot
        n = task.dim
        self._kp = gain_matrix("kp", kp, n)  # (n, n)
        self._kv_size = n if kv_space == "task" else self.robot.nv
        self._kv = gain_matrix("kv", kv, self._kv_size)
        self._compensation = compensation if compensation is not None else NoCompensation()
        if self._compensation.n_joints not in (None, self.robot.nv):
            raise ShapeError(
                f"compensation {self._compensation!r}",
                (self._compensation.n_joints or 0,),
                f"parameters for the robot's {self.robot.nv} joints",
            )
        self.dt = positive_scalar("dt", dt)
        self.check_margins = bool(check_margins)
        self.y_desired: FloatArray | None = None
        self.q_desired: FloatArray | None = None
        self._q_reset: FloatArray | None = None
        self._last_state: TaskState | None = None
        # results of the last step and scratch: the StepRow rows, then StepMatrix matrices
        self._work = np.zeros((step_work_rows(n), n))
        self._out = self._work[: StepRow.COUNT]
        start = step_matrix_start(StepMatrix.JACOBIAN, n)
        self._jacobian = self._work[start : start + n]  # the compiled step's J
        # the result rows, as views made once (read every sample by the simulator)
        self._y_row: FloatArray = self._out[StepRow.Y]
        self._error_row: FloatArray = self._out[StepRow.ERROR]
        self._u_row: FloatArray = self._out[StepRow.U]
        self._z_hat_row: FloatArray = self._out[StepRow.Z_HAT, : self._compensation.state_dim]

    @property
    def compensation(self) -> Compensation:
        """The friction compensation, fixed at construction (it owns the observer state)."""
        return self._compensation

    # --- gains ----------------------------------------------------------------------------

    @property
    def kp(self) -> FloatArray:
        """Kp, (dim, dim); set with a scalar, diagonal or matrix."""
        return self._kp

    @kp.setter
    def kp(self, value: ArrayLike) -> None:
        self._kp = gain_matrix("kp", value, self.task.dim)
        self._pack()

    @property
    def kv(self) -> FloatArray:
        """Kv; set with a scalar, diagonal or matrix."""
        return self._kv

    @kv.setter
    def kv(self, value: ArrayLike) -> None:
        self._kv = gain_matrix("kv", value, self._kv_size)
        self._pack()

    def _pack(self) -> None:  # noqa: B027 - a hook, empty unless a compiled path needs it
        """Called when gains, target or state arrays change (a compiled path re-reads)."""

    # --- results of the last step (views, overwritten by the next step) ---------------

    @property
    def last_output(self) -> FloatArray:
        """y = h(q) at the last step, shape (dim,)."""
        return self._y_row

    @property
    def last_error(self) -> FloatArray:
        """The pose error y_d - y at the last step, shape (dim,)."""
        return self._error_row

    @property
    def last_u(self) -> FloatArray:
        """The joint acceleration u the last step commanded [rad/s^2], shape (nv,)."""
        return self._u_row

    @property
    def last_z_hat(self) -> FloatArray:
        """The friction state estimate used in the last torque, shape (state_dim,)."""
        return self._z_hat_row

    @property
    def last_state(self) -> TaskState | None:
        """Output and Jacobians of the last step."""
        return self._last_state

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
        guess = q_guess if q_guess is not None else self._q_reset
        self.q_desired = self.task.inverse_kinematics(y_d, guess)
        self.y_desired = y_d
        self._pack()

    def reset(
        self, q: ArrayLike, v: ArrayLike | None = None, *, z_hat0: ArrayLike | None = None
    ) -> None:
        """Start a run at ``(q, v)`` (``v`` defaults to rest), with estimate ``z_hat0``.

        When this returns the controller is ready for a real-time loop: a compiled step
        has been compiled (or loaded from numba's cache) at construction, and
        :meth:`step` allocates nothing that it keeps.

        Warns:
            MarginWarning: a discrete-time margin of the observer is past its limit
                (with ``check_margins``).
        """
        qq = self.robot.check_q(q)
        vv = np.zeros(self.robot.nv) if v is None else self.robot.check_v(v)
        self._q_reset = qq
        self.compensation.reset(vv, z_hat0)
        self._z_hat_row[:] = self._compensation.z_hat
        self._pack()
        if self.check_margins:
            margins = discrete_margins(self, qq)
            for message in margins.warnings if margins is not None else []:
                warn(MarginWarning(message))

    # --- the control step ---------------------------------------------------------------

    @abstractmethod
    def step(self, q: FloatArray, v: FloatArray, *, out: FloatArray | None = None) -> FloatArray:
        """One sample: the torque [N m] for measured ``(q, v)``; advances the state.

        Args:
            q: measured configuration, (nq,).
            v: measured joint velocity [rad/s], (nv,).
            out: if given, an array of shape (nv,) the torque is written into and
                returned (no new array); else a new array.
        """

    def _advance(self, v: FloatArray, u: FloatArray, state: TaskState, error: FloatArray) -> None:
        """After the torque: record the step and advance the compensation over ``dt``.

        ``z_hat`` is read before the advance: it is the estimate the torque used.
        """
        comp = self._compensation
        if comp.state_dim:
            self._z_hat_row[:] = comp.z_hat
        comp.advance(v, u, self.dt)
        self._last_state = state
        self._u_row[:], self._y_row[:], self._error_row[:] = u, state.y, error

    def _result(self, tau: FloatArray, out: FloatArray | None) -> FloatArray:
        """The torque of the NumPy path, recorded, in ``out`` if given."""
        self._out[StepRow.TAU] = tau
        if out is None:
            return tau
        out[:] = tau
        return out

    def check_singularity(self, q: FloatArray) -> None:
        """Raise :class:`SingularityError` if the last step's configuration is singular
        for this law (a law that inverts no Jacobian may accept it)."""
        state = self.last_state
        if state is not None:
            self.task.check_singularity(state, q)

    def settings(self) -> dict[str, Any]:
        """The controller's parameters, as plain data (saved with a trajectory)."""
        out: dict[str, Any] = {
            "controller": type(self).__name__,
            "task": repr(self.task),
            "kp": self.kp.tolist(),
            "kv": self.kv.tolist(),
            "dt": self.dt,
            "compensation": repr(self.compensation),
        }
        if self.y_desired is not None:
            out["y_desired"] = self.y_desired.tolist()
        return out

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}({self.task!r}, compensation={self.compensation!r}, "
            f"dt={self.dt})"
        )
