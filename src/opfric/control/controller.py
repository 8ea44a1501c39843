"""The resolved-acceleration pose controller (7), with a friction compensation."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray
from ..exceptions import ChoiceError, InvalidInputError
from ..tasks.base import Task, TaskState
from .base import MarginWarning, TaskSpaceController
from .compensation import Compensation

__all__ = ["BACKENDS", "MarginWarning", "ResolvedAccelerationController"]

BACKENDS = ("auto", "numba", "numpy")
TASK_POSITION, TASK_POSE_RPY = 0, 1  # as in opfric.control._kernel


class ResolvedAccelerationController(TaskSpaceController):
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
        backend: ``"numba"`` runs the arithmetic after the Pinocchio pass in one
            compiled call (:mod:`opfric.control._kernel`); ``"numpy"`` runs it with
            NumPy operations, straight from the equations; ``"auto"`` (default) takes
            numba when it is installed and knows the task and compensation.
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
        backend: str = "auto",
    ) -> None:
        self.backend = "numpy"  # until the compiled path is set up below
        super().__init__(
            task, kp=kp, kv=kv, kv_size=task.dim, compensation=compensation, dt=dt,
            check_margins=check_margins,
        )  # fmt: skip
        n = task.dim
        self._task_kind, self._rows = task.kernel_spec() or (0, np.zeros(0, dtype=np.int64))
        self._frame_id = task.frame_id
        self._min_cos_pitch = getattr(task, "_min_cos_pitch", 0.0)
        self.backend = self._choose_backend(backend)
        self._J6: FloatArray | None = None
        self._cond1 = np.inf
        if self.backend == "numba":
            from ._kernel import step_kernel

            self._kernel = step_kernel
            self._mats = np.zeros((3, n, n))  # analytical J, LU work
            self._piv = np.zeros(n, dtype=np.int64)
            self._pack()

    def _pack(self) -> None:
        """Gather what the compiled step reads: constants and the observer's live state."""
        if self.backend != "numba":
            return
        from ._kernel import pack_parameters

        spec = self.compensation.kernel_spec()
        assert spec is not None  # checked by _choose_backend
        n = self.task.dim
        y_d = self.y_desired if self.y_desired is not None else np.zeros(n)
        self._comp_kind = spec.kind
        self._params = pack_parameters(
            y_d, self._kp, self._kv, spec.fv, spec.fc, spec.sigma0, spec.k0,
            spec.psi_per_speed, self.dt,
        )  # fmt: skip
        self._state = spec.state if spec.state is not None else np.zeros((2, n))

    def _choose_backend(self, backend: str) -> str:
        if backend not in BACKENDS:
            raise ChoiceError("backend", backend, BACKENDS)
        if backend == "numpy":
            return backend
        known = self.task.kernel_spec() is not None and self.compensation.kernel_spec() is not None
        try:
            from . import _kernel  # noqa: F401
        except ImportError:
            if backend == "numba":
                raise InvalidInputError(
                    "backend 'numba' needs numba: pip install numba (or use backend='numpy')"
                ) from None
            return "numpy"
        if not known:
            if backend == "numba":
                raise InvalidInputError(
                    f"backend 'numba' does not know {self.task!r} with {self.compensation!r}; "
                    "use backend='numpy'"
                )
            return "numpy"
        return "numba"

    # --- the control step ---------------------------------------------------------------

    def step(self, q: FloatArray, v: FloatArray) -> FloatArray:
        """One sample of (7): the torque [N m] for measured ``(q, v)``; advances the state.

        Inputs are not validated here (this is the real-time path): pass arrays of shape
        (nq,) and (nv,).
        """
        y_d = self.y_desired
        if y_d is None:
            raise InvalidInputError("set_target(y_desired) must be called before step()")
        if self.backend == "numba":
            return self._step_compiled(q, v)
        return self._step_numpy(q, v, y_d)

    def _step_numpy(self, q: FloatArray, v: FloatArray, y_d: FloatArray) -> FloatArray:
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
        self._advance(v, u, state, error)
        return tau

    def _step_compiled(self, q: FloatArray, v: FloatArray) -> FloatArray:
        position, rotation, J6, dJ6, M, nle = self.robot.compute_terms_raw(q, v, self._frame_id)
        out = self._out
        self._cond1 = self._kernel(
            self._task_kind, self._comp_kind, self._rows, position, rotation, J6, dJ6, M, nle,
            v, self._params, self._state, out, self._mats, self._piv,
        )  # fmt: skip
        self._J6 = J6
        self._last_state = None
        if self._task_kind == TASK_POSE_RPY and abs(math.cos(out[2, 4])) < self._min_cos_pitch:
            self.task.state(q)  # raises RepresentationSingularityError with q and cond(E)
        tau: FloatArray = out[0].copy()
        return tau

    @property
    def last_state(self) -> TaskState | None:
        """Output and analytical Jacobian of the last step (``jacobian_dot`` may be None)."""
        if self._last_state is None and self.backend == "numba" and self._J6 is not None:
            Ja = self._mats[0].copy()
            geometric = Ja if self._task_kind == TASK_POSITION else self._J6
            self._last_state = TaskState(self.last_output.copy(), Ja, None, geometric)
        return self._last_state

    def check_singularity(self, q: FloatArray) -> None:
        """Raise :class:`SingularityError` if the last step's configuration is singular.

        The compiled backend first bounds the condition number cheaply
        (``cond_2 <= n cond_1``); the SVD of :meth:`Task.check_singularity` runs only
        when that bound does not settle it.
        """
        if self.backend == "numba" and self.task.dim * self._cond1 <= self.task.max_condition:
            return
        state = self.last_state
        if state is not None:
            self.task.check_singularity(state, q)

    def settings(self) -> dict[str, Any]:
        """The controller's parameters, as plain data (saved with a trajectory)."""
        return {**super().settings(), "backend": self.backend}
