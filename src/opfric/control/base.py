"""What every task-space controller shares: gains, reference, posture, compensation,
its clock, results, settings.

A controller samples ``(q, v)`` every ``dt``, computes a torque from one Pinocchio pass,
and advances its compensation's state once. It hands the compensation the joint
acceleration ``u`` it commands, the one for which ``tau = M u + C qd + g + tau_f``: that
identity is what the Dahl observer's error dynamics (11) rest on, whatever the law.

It tracks a reference ``y_d(t)`` (:meth:`TaskSpaceController.set_reference`; a constant
target is :meth:`~TaskSpaceController.set_target`) on its own clock: ``t_k = k dt`` at its
``k``-th step since :meth:`~TaskSpaceController.reset`, so that a hardware loop calls
``step(q, v)`` only (docs/theory.md, "Tracking"). On a redundant arm (a task of fewer
outputs than joints) it needs a :class:`~opfric.control.redundancy.Posture` for the
joint motions the task leaves free (docs/theory.md, "Redundant arms").
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from .._kernel_spec import StepMatrix, StepRow, step_matrix_start, step_work_rows
from .._validation import FloatArray, gain_matrix, positive_scalar
from .._warnings import warn
from ..exceptions import InvalidInputError, RedundantRobotError, ShapeError, WrongTypeError
from ..references import BoundReference, Constant, Reference
from ..tasks.base import Task, TaskState
from .compensation import Compensation, NoCompensation
from .margins import MarginWarning, discrete_margins
from .redundancy import BoundPosture, Posture

__all__ = ["MarginWarning", "TaskSpaceController"]


class TaskSpaceController(ABC):
    """Base class: a task-space law tracking a reference ``y_d(t)`` of ``task``'s output.

    Args:
        task: the output y = h(q), with ``task.dim <= robot.nv``.
        kp: proportional gain, (dim, dim): a scalar, a diagonal or an SPD matrix.
        kv: derivative gain, same forms, in task space ((dim, dim)) or joint space
            ((nv, nv)) as ``kv_space`` says.
        kv_space: ``"task"`` or ``"joint"``: where the law applies ``kv``.
        compensation: the friction compensation (default :class:`NoCompensation`).
        dt: sampling period [s].
        check_margins: warn at :meth:`reset` when a discrete-time margin of the observer
            (:func:`~opfric.control.margins.discrete_margins`) is past its limit.
        posture: for a redundant arm (``task.dim < robot.nv``), the joint-space target of
            the joint motions the task leaves free, acting in the null space; required
            there, refused for a square task (which leaves no motion free).

    Raises:
        WrongTypeError: ``task`` is not a :class:`~opfric.tasks.Task`, ``compensation``
            not a :class:`Compensation` (a friction model is not one: wrap it, e.g.
            ``DahlObserver(model, k0)``) or ``posture`` not a
            :class:`~opfric.control.redundancy.Posture`.
        RedundantRobotError: a redundant arm without ``posture``.
        InvalidInputError: a ``posture`` for a square task, or one that does not fit the
            arm (:meth:`Posture.bind`).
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
        posture: Posture | None = None,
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
        if posture is not None and not isinstance(posture, Posture):
            raise WrongTypeError("posture", posture, "Posture (opfric.Posture(q_rest, kp, kv))")
        self.task = task
        self.robot = task.robot
        n, nv = task.dim, self.robot.nv
        #: whether the task leaves joint motions free (``task.dim < robot.nv``)
        self.redundant = n < nv
        if self.redundant and posture is None:
            raise RedundantRobotError(n, nv, repr(task), advice=task.size_advice())
        if not self.redundant and posture is not None:
            raise InvalidInputError(
                f"posture= is for a redundant arm; {task!r} has as many outputs as the arm "
                f"has joints ({nv}), so no joint motion is left for a posture: leave it out"
            )
        self._posture: BoundPosture | None = (
            posture.bind(self.robot) if posture is not None else None
        )
        self._kp = gain_matrix("kp", kp, n)  # (n, n)
        self._kv_size = n if kv_space == "task" else nv
        self._kv = gain_matrix("kv", kv, self._kv_size)
        self._compensation = compensation if compensation is not None else NoCompensation()
        if self._compensation.n_joints not in (None, nv):
            raise ShapeError(
                f"compensation {self._compensation!r}",
                (self._compensation.n_joints or 0,),
                f"parameters for the robot's {nv} joints",
            )
        self.dt = positive_scalar("dt", dt)
        self.check_margins = bool(check_margins)
        #: the reference's last point, where it ends (``None`` until one is set)
        self.y_desired: FloatArray | None = None
        #: a configuration with output :attr:`y_desired` (from the inverse kinematics)
        self.q_desired: FloatArray | None = None
        #: the reference tracked (``None`` until one is set)
        self.reference: Reference | None = None
        self._bound: BoundReference | None = None
        # the clock: steps since reset(), the next step's time is k dt (a compiled law's
        # is a view of its step's StepInt.SAMPLE, advanced by the kernel)
        self._clock = np.zeros(1, dtype=np.int64)
        self._q_reset: FloatArray | None = None
        self._last_state: TaskState | None = None
        # results of the last step and scratch: the StepRow rows (joint rows of nv
        # entries, task rows of the first n), then the StepMatrix matrices (n rows each)
        self._work = np.zeros((step_work_rows(n), nv))
        start = step_matrix_start(StepMatrix.JACOBIAN, n)
        self._jacobian = self._work[start : start + n]  # the compiled step's J, (n, nv)
        # the result rows, as views made once (read every sample by the simulator)
        work = self._work
        self._tau_row: FloatArray = work[StepRow.TAU]
        self._u_row: FloatArray = work[StepRow.U]
        self._z_hat_row: FloatArray = work[StepRow.Z_HAT, : self._compensation.state_dim]
        self._u0_row: FloatArray = work[StepRow.U0]
        self._y_row: FloatArray = work[StepRow.Y, :n]
        self._error_row: FloatArray = work[StepRow.ERROR, :n]
        self._y_d_row: FloatArray = work[StepRow.Y_D, :n]
        self._reference_rows: FloatArray = work[StepRow.Y_D : StepRow.Y_D_DDOT + 1, :n]
        self._reference_out = np.zeros((3, n))  # the NumPy path's evaluation (contiguous)

    @property
    def compensation(self) -> Compensation:
        """The friction compensation, fixed at construction (it owns the observer state)."""
        return self._compensation

    @property
    def posture(self) -> Posture | None:
        """The posture of a redundant arm (``None`` for a square task), fixed at
        construction."""
        return self._posture.posture if self._posture is not None else None

    @property
    def time(self) -> float:
        """The controller's clock [s]: the time of the next step, ``k dt`` after ``k``
        steps since :meth:`reset`."""
        return int(self._clock[0]) * self.dt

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
        """Called when gains, reference or state arrays change (a compiled path re-reads)."""

    # --- results of the last step (views, overwritten by the next step) ---------------

    @property
    def last_output(self) -> FloatArray:
        """y = h(q) at the last step, shape (dim,)."""
        return self._y_row

    @property
    def last_y_desired(self) -> FloatArray:
        """The reference y_d(t_k) at the last step, shape (dim,)."""
        return self._y_d_row

    @property
    def last_error(self) -> FloatArray:
        """The tracking error y_d(t_k) - y at the last step, shape (dim,)."""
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
        """Set a constant target pose y_d: :meth:`set_reference` with a
        :class:`~opfric.references.Constant`.

        The target is checked by inverse kinematics from ``q_guess`` (default: the last
        configuration given to :meth:`reset`, else the neutral one): a target the task
        cannot reach, or one at a singular configuration, is refused.

        Raises:
            InverseKinematicsError: the target is unreachable.
            SingularityError: the target's configuration is singular.
        """
        y_d = self.task.check_output(y_desired, "y_desired")
        self.set_reference(Constant(y_d), q_guess=q_guess)

    def set_reference(self, reference: Reference, *, q_guess: ArrayLike | None = None) -> None:
        """Track ``reference``, a path ``y_d(t)`` on the controller's clock (:attr:`time`).

        The reference is bound to the task (:meth:`Reference.bind`: its dimension, its
        orientation coordinates and its distance to the task's representation
        singularity are checked), and every point of it is checked by inverse kinematics,
        each from the configuration of the one before (the first from ``q_guess``,
        default: the last configuration given to :meth:`reset`, else the neutral one): a
        point the task cannot reach, or one at a singular configuration, is refused.
        The clock is not reset: a reference set before :meth:`reset` starts with the run.

        Raises:
            WrongTypeError: ``reference`` is not a :class:`~opfric.references.Reference`.
            ShapeError: its points are not of the task's dimension.
            ReferencePathError: its orientation leaves the task's coordinates.
            InverseKinematicsError: a point is unreachable.
            SingularityError: a point's configuration is singular.
        """
        if not isinstance(reference, Reference):
            raise WrongTypeError(
                "reference",
                reference,
                "Reference (opfric.MinimumJerk(start, goal, duration), "
                "opfric.Waypoints(points, times); a constant target: set_target(y))",
            )
        bound = reference.bind(self.task)
        guess = q_guess if q_guess is not None else self._q_reset
        q = None
        for point in reference.points:
            q = self.task.inverse_kinematics(point, guess)
            guess = q
        self.q_desired = q
        self.y_desired = reference.goal
        self.reference = reference
        self._bound = bound
        self._pack()

    def reset(
        self, q: ArrayLike, v: ArrayLike | None = None, *, z_hat0: ArrayLike | None = None
    ) -> None:
        """Start a run at ``(q, v)`` (``v`` defaults to rest), with estimate ``z_hat0``;
        the clock restarts at 0.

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
        self._clock[0] = 0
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
        """One sample: the torque [N m] for measured ``(q, v)``; advances the state and
        the clock.

        Args:
            q: measured configuration, (nq,).
            v: measured joint velocity [rad/s], (nv,).
            out: if given, an array of shape (nv,) the torque is written into and
                returned (no new array); else a new array.
        """

    def _no_reference(self) -> InvalidInputError:
        return InvalidInputError(
            "set_target(y_desired) or set_reference(reference) must be called before step()"
        )

    def _reference_now(self, bound: BoundReference) -> FloatArray:
        """The NumPy path: ``y_d``, ``y_d'``, ``y_d''`` at this sample's time (rows of a
        (3, dim) array), recorded; advances the clock."""
        out = self._reference_out
        k = int(self._clock[0])
        bound.evaluate(k * self.dt, out)
        self._clock[0] = k + 1
        self._reference_rows[:] = out
        return out

    def _posture_acceleration(self, q: FloatArray, v: FloatArray) -> FloatArray:
        """The NumPy path: the posture's ``u_0`` [rad/s^2] (nv,), recorded."""
        assert self._posture is not None  # a redundant arm has one
        self._posture.acceleration(q, v, self._u0_row)
        return self._u0_row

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
        self._tau_row[:] = tau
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
        if self.reference is not None:
            out["reference"] = {
                "kind": type(self.reference).__name__,
                "points": self.reference.points.tolist(),
                "times": self.reference.times.tolist(),
            }
        if self._posture is not None:
            out["posture"] = {
                "q_rest": self._posture.q_rest.tolist(),
                "kp": self._posture.kp.tolist(),
                "kv": self._posture.kv.tolist(),
                "limit_gain": self._posture.posture.limit_gain,
                "limit_margin": self._posture.posture.limit_margin,
            }
        return out

    def __repr__(self) -> str:
        posture = f", posture={self.posture!r}" if self._posture is not None else ""
        return (
            f"{type(self).__name__}({self.task!r}, compensation={self.compensation!r}, "
            f"dt={self.dt}{posture})"
        )
