"""Joint-space tracking: computed torque with a friction compensation, on its own clock.

The law, at every sample ``k`` (time ``t_k = k dt`` since :meth:`reset`), for a joint
reference ``(theta_d, thetad_d, thetadd_d)(t_k)``:

    u   = thetadd_d + Kv (thetad_d - qd) + Kp (theta_d - theta)
    tau = M(q) u + C(q, qd) qd + g(q) + tau_f

with ``tau_f`` the compensation's torque (``Fv qd + Sigma0 zhat`` for the Dahl observer,
(7)-(9) in docs/theory.md with ``J = I``). The compensation is fed this ``u``, the joint
acceleration the law commands, so the observer's error dynamics (11) hold as for the
task-space laws. The reference is read on the controller's sample clock: the hardware
loop calls ``step(q, v)`` only.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from .._files import write_text
from .._validation import FloatArray, as_vector, real_array
from ..exceptions import InvalidInputError, NonFiniteError, ShapeError, WrongTypeError
from ..references import Reference
from ..robot import Robot
from ..tasks.base import TaskState
from ..tasks.joint import JointTask
from .base import TaskSpaceController
from .compensation import Compensation

__all__ = ["MAX_REFERENCE_SAMPLES", "JointReference", "JointSpaceController"]

_rnea = pin.rnea

#: the most samples of a :class:`JointReference` a controller stores (at 6 joints, 144 MB)
MAX_REFERENCE_SAMPLES = 1_000_000


class JointReference:
    """A joint trajectory sampled at times ``t``: angles, rates and accelerations.

    Between samples it is interpolated by cubic Hermite polynomials on ``(theta, thetad)``
    (and linearly for ``thetadd``); before ``t[0]`` and after ``t[-1]`` it holds the end
    sample, at rest.

    Args:
        t: sample times [s], strictly increasing, shape (N,).
        angles: joint angles [rad], shape (N, nv).
        rates: joint rates [rad/s], shape (N, nv).
        accelerations: joint accelerations [rad/s^2], shape (N, nv); default: the
            central difference of ``rates``.
        joint_names: the joints, in the order of the columns (for the CSV file).

    Raises:
        ShapeError: arrays of mismatched shapes.
        NonFiniteError: NaN or infinity.
        InvalidInputError: ``t`` not strictly increasing.
    """

    def __init__(
        self,
        t: ArrayLike,
        angles: ArrayLike,
        rates: ArrayLike,
        accelerations: ArrayLike | None = None,
        *,
        joint_names: list[str] | None = None,
    ) -> None:
        self.t = as_vector("t", t)
        n = self.t.shape[0]
        if n == 0:
            raise ShapeError("t", self.t.shape, "(N,) with N >= 1 samples")
        self.angles = _matrix("angles", angles, n)
        nv = self.angles.shape[1]
        self.rates = _matrix("rates", rates, n, nv)
        if n > 1 and not np.all(np.diff(self.t) > 0):
            k = int(np.flatnonzero(np.diff(self.t) <= 0)[0])
            raise InvalidInputError(
                f"reference times must increase: t[{k + 1}] = {self.t[k + 1]} after "
                f"t[{k}] = {self.t[k]}"
            )
        if accelerations is None:
            accelerations = np.gradient(self.rates, self.t, axis=0) if n > 1 else self.rates * 0
        self.accelerations = _matrix("accelerations", accelerations, n, nv)
        if isinstance(joint_names, str):  # one name, not its letters
            joint_names = [joint_names]
        names = joint_names if joint_names is not None else [f"joint{i + 1}" for i in range(nv)]
        if not isinstance(names, list | tuple) or not all(isinstance(n, str) for n in names):
            raise WrongTypeError("joint_names", joint_names, "list of joint names (str)")
        if len(names) != nv:
            raise ShapeError("joint_names", (len(names),), f"({nv},), one per column")
        self.joint_names = list(names)

    @property
    def nv(self) -> int:
        """Number of joints."""
        return int(self.angles.shape[1])

    @property
    def duration(self) -> float:
        """``t[-1] - t[0]`` [s]."""
        return float(self.t[-1] - self.t[0])

    def sample(self, times: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(theta, thetad, thetadd)`` at ``times`` [s], each of shape (len(times), nv)."""
        tt = np.asarray(times, dtype=float)
        t = self.t
        if t.shape[0] == 1:
            m = tt.shape[0]
            return (np.tile(self.angles[0], (m, 1)), np.zeros((m, self.nv)), np.zeros((m, self.nv)))
        k = np.clip(np.searchsorted(t, tt, side="right") - 1, 0, t.shape[0] - 2)
        h = t[k + 1] - t[k]  # (m,)
        s = np.clip((tt - t[k]) / h, 0.0, 1.0)[:, None]  # (m, 1)
        p0, p1 = self.angles[k], self.angles[k + 1]
        m0, m1 = self.rates[k] * h[:, None], self.rates[k + 1] * h[:, None]
        s2, s3 = s * s, s * s * s
        theta = (2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * m0
        theta += (-2 * s3 + 3 * s2) * p1 + (s3 - s2) * m1
        rate = ((6 * s2 - 6 * s) * p0 + (3 * s2 - 4 * s + 1) * m0) / h[:, None]
        rate += ((-6 * s2 + 6 * s) * p1 + (3 * s2 - 2 * s) * m1) / h[:, None]
        acc = (1 - s) * self.accelerations[k] + s * self.accelerations[k + 1]
        outside = (tt < t[0]) | (tt > t[-1])
        if outside.any():
            ends = np.where(tt[outside] < t[0], 0, t.shape[0] - 1)
            theta[outside] = self.angles[ends]
            rate[outside] = 0.0
            acc[outside] = 0.0
        return theta, rate, acc

    def save_csv(self, path: str | Path) -> Path:
        """Write ``t, q_<joint>..., v_<joint>...`` (one row per sample) to ``path``."""
        header = ["t"] + [f"q_{n}" for n in self.joint_names] + [f"v_{n}" for n in self.joint_names]
        rows = np.column_stack((self.t, self.angles, self.rates))
        lines = [",".join(header)]
        lines += [",".join(repr(float(x)) for x in row) for row in rows]
        return write_text(path, "\n".join(lines) + "\n", what="reference")

    def __repr__(self) -> str:
        return f"JointReference({self.t.shape[0]} samples, {self.duration:g} s, nv={self.nv})"


def _matrix(name: str, value: ArrayLike, rows: int, cols: int | None = None) -> FloatArray:
    arr = real_array(name, value, "an array of numbers (samples, joints)")
    if arr.ndim != 2 or arr.shape[0] != rows or (cols is not None and arr.shape[1] != cols):
        raise ShapeError(name, arr.shape, f"({rows}, {cols if cols is not None else 'nv'})")
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise NonFiniteError(f"{name}[{bad[0]}, {bad[1]}]", float(arr[bad[0], bad[1]]))
    return arr


class JointSpaceController(TaskSpaceController):
    """Computed-torque tracking of a joint reference, with a friction compensation.

    See the module docstring for the law. Without a reference it regulates to the
    constant angles given to :meth:`set_target` (``y`` is the joint angles).

    Args:
        robot: the arm.
        kp: proportional gain Kp [1/s^2], (nv, nv): a scalar, a diagonal or an SPD matrix.
        kv: derivative gain Kv [1/s], same forms.
        compensation: the friction compensation (default: none).
        dt: sampling period [s]: the reference is read at ``t_k = k dt``.
        reference: the joint reference to track (or call :meth:`set_reference`).
        check_margins: warn at :meth:`reset` when a discrete-time margin of the observer
            is past its limit.
    """

    def __init__(
        self,
        robot: Robot,
        *,
        kp: ArrayLike,
        kv: ArrayLike,
        compensation: Compensation | None = None,
        dt: float = 1e-3,
        reference: JointReference | None = None,
        check_margins: bool = True,
    ) -> None:
        task = JointTask(robot)
        super().__init__(
            task, kp=kp, kv=kv, kv_space="joint", compensation=compensation, dt=dt,
            check_margins=check_margins,
        )  # fmt: skip
        self.joint_task = task
        #: the joint reference tracked, when one is (a task-space one is ``reference``)
        self.joint_reference: JointReference | None = None
        self._ref = np.zeros((0, 3, robot.nv))  # (samples, theta/rate/acc, nv) on the clock
        self._eye = np.eye(robot.nv)
        if reference is not None:
            self.set_reference(reference)

    def set_reference(
        self, reference: JointReference | Reference, *, q_guess: ArrayLike | None = None
    ) -> None:
        """Track ``reference`` from the next :meth:`reset` (its time 0 is the reset).

        A :class:`JointReference` (sampled here on the controller's clock, at most
        :data:`MAX_REFERENCE_SAMPLES` samples), or a reference of the joint angles
        (:class:`~opfric.MinimumJerk`, :class:`~opfric.Waypoints` of ``nv`` angles, bound to
        the joint task and checked as by every controller, evaluated at each step's time;
        ``q_guess`` is not needed, and checked if given). The target ``y_desired`` becomes
        the reference's last angles.

        Raises:
            ShapeError: the reference is not for ``robot.nv`` joints.
            InvalidInputError: a :class:`JointReference` of more than
                :data:`MAX_REFERENCE_SAMPLES` samples at ``dt``.
        """
        nv = self.robot.nv
        if isinstance(reference, Reference):  # evaluated at each step's time
            super().set_reference(reference, q_guess=q_guess)
            self._ref = np.zeros((0, 3, nv))
            self.joint_reference = None
            return
        if not isinstance(reference, JointReference) or reference.nv != nv:
            got = (reference.nv,) if isinstance(reference, JointReference) else ()
            raise ShapeError("reference", got, f"a JointReference for the robot's {nv} joints")
        if q_guess is not None:
            self.robot.check_q(q_guess, "q_guess")
        n = max(int(np.floor(reference.t[-1] / self.dt + 1e-9)) + 1, 1)
        if n > MAX_REFERENCE_SAMPLES:
            raise InvalidInputError(
                f"the joint reference ends at t = {reference.t[-1]:.6g} s: {n} samples of "
                f"dt = {self.dt:g} s, more than the {MAX_REFERENCE_SAMPLES} this controller "
                "keeps (its samples are stored for the run); split the reference, or give "
                "the motion as a MinimumJerk or Waypoints reference of the joint angles "
                "(evaluated at each step)"
            )
        theta, rate, acc = reference.sample(np.arange(n) * self.dt)
        self._store(theta, rate, acc)
        self.joint_reference = reference
        self.reference = None
        self._bound = None
        self.y_desired = theta[-1].copy()
        self.q_desired = self.robot.q_from_angles(self.y_desired)
        self._pack()

    def _store(self, theta: FloatArray, rate: FloatArray, acc: FloatArray) -> None:
        """The reference on the clock's samples, then at rest at its last angles."""
        rest = np.zeros((1, 3, self.robot.nv))
        rest[0, 0] = theta[-1]  # after the end: at rest at the last angles
        self._ref = np.concatenate((np.stack((theta, rate, acc), axis=1), rest))

    def set_target(self, y_desired: ArrayLike, *, q_guess: ArrayLike | None = None) -> None:
        """Regulate to the constant joint angles ``y_desired`` [rad] (drops a reference);
        ``q_guess`` is not needed (checked if given)."""
        y_d = self.task.check_output(y_desired, "y_desired")
        if q_guess is not None:
            self.robot.check_q(q_guess, "q_guess")
        self._ref = np.zeros((1, 3, self.robot.nv))
        self._ref[0, 0] = y_d
        self.reference = self.joint_reference = None
        self._bound = None
        self.y_desired = y_d
        self.q_desired = self.robot.q_from_angles(y_d)
        self._pack()

    def step(self, q: FloatArray, v: FloatArray, *, out: FloatArray | None = None) -> FloatArray:
        """One sample of the law: the torque [N m] for measured ``(q, v)`` (into ``out`` if
        given).

        Inputs are not validated (the real-time path). One Pinocchio pass (RNEA gives
        ``M u + C qd + g``).
        """
        k = int(self._clock[0])  # the clock of every controller
        if self._bound is not None:  # a reference of the joint angles, at this step's time
            row = self._reference_out
            self._bound.evaluate(k * self.dt, row)
        elif self._ref.shape[0]:  # a joint reference's samples, or a target
            row = self._ref[min(k, self._ref.shape[0] - 1)]
        else:
            raise InvalidInputError("set_reference() or set_target() must be called before step()")
        theta = self.joint_task.angles(q)
        error = self.task.error(row[0], theta)
        u = np.asarray(row[2] + self.kv @ (row[1] - v) + self.kp @ error, dtype=np.float64)
        comp = self.compensation
        tau: FloatArray = np.array(_rnea(self.robot.model, self.robot.data, q, v, u)) + comp.torque(
            v
        )
        state = TaskState(theta, self._eye, None, self._eye)
        self._reference_rows[:] = row  # recorded: last_y_desired
        self._advance(v, u, state, error)
        self._clock[0] += 1
        return self._result(tau, out)

    def check_singularity(self, q: FloatArray) -> None:
        """Nothing to check: joint space has no singularity."""

    def settings(self) -> dict[str, Any]:
        """The controller's parameters, as plain data (saved with a trajectory)."""
        out = super().settings()
        if self.joint_reference is not None:
            out["reference"] = repr(self.joint_reference)
        return out
