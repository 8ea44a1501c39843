"""Closed-loop simulation: the rigid arm (1) with friction at the joints, a sampled controller.

Between two control samples the torque is held and the plant

    M(q) qdd + C(q, qd) qd + g(q) + f(z, qd) = tau,     dz/dt = state_rate(z, qd)

is integrated over ``substeps`` steps of ``h = dt / substeps``, each a symmetric
(Strang) splitting:

1. the friction state over ``h/2`` with the velocity held, by the model's exact,
   unconditionally stable :meth:`~opfric.friction.base.FrictionModel.step`;
2. the mechanics ``(q, qd)`` over ``h`` by the explicit midpoint rule (Runge-Kutta 2)
   with ``z`` held, the joint accelerations from Pinocchio's ABA;
3. the friction state over ``h/2`` again, with the new velocity.

The splitting is second order in ``h`` (its error dominates: Runge-Kutta 4 in step 2
gives no better accuracy than the midpoint rule, at twice the ABA calls) and never
unstable in the stiff bristle state, whatever the speed. Its accuracy against a tight
``solve_ivp`` Radau reference is a tested property (``tests/test_simulator.py``): at the
default two substeps per 1 ms sample, a few micrometres at the Pelican's tip.

With numba installed, the vector arithmetic between the ABA calls runs compiled
(:mod:`opfric.sim._kernel`) for the friction models it knows, in three kinds of calls
per control period over one work array, with the parameters packed in one array.
"""

from __future__ import annotations

import math
import numbers
import os
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from .._files import check_output_path
from .._kernel_spec import BACKENDS, PlantRow, choose_backend, pack_plant_parameters
from .._validation import FloatArray, as_vector
from .._warnings import warn
from ..control.base import TaskSpaceController
from ..exceptions import (
    ChoiceError,
    DivergenceError,
    GainError,
    InvalidInputError,
    JointLimitWarning,
    OutputPathError,
    SaturationWarning,
    SaveWarning,
    ShapeError,
    SimulationError,
    SimulationInterruptedError,
    SimulationSingularityError,
    SingularityError,
)
from ..friction.base import FrictionModel
from ..robot import Robot
from ..tasks.base import Task
from ._checks import (
    bounded_joints,
    flag,
    instance,
    positive_number,
    substep_count,
    within_joint_limits,
)
from .sensors import IdealSensor, Sensor
from .trajectory import Trajectory

INTEGRATORS = ("splitting", "radau")
#: a run clipping its torque on more than this fraction of its samples is warned about
SATURATION_WARNING = 0.05
#: the most memory :func:`simulate` gives to a run's rows [bytes] (4 GiB)
MAX_RUN_BYTES = 4 << 30


#: right-hand-side evaluations the Radau reference may spend on one control period
#: (a smooth period takes tens to a few hundred; a discontinuity such as Coulomb's
#: ``sign(qd)`` at ``qd = 0`` makes it shrink its step without end)
RADAU_MAX_EVALUATIONS = 20_000


class _EvaluationBudgetError(Exception):
    """Raised inside the Radau right-hand side when its budget is spent."""


class Plant:
    """The rigid arm (1) with a friction model at its joints, advanced over held torque.

    With the compiled backend the kernels are compiled (or loaded from numba's cache)
    when the plant is built, so that its first :meth:`advance` costs what the others do.

    Args:
        robot: the rigid-body model.
        friction: the joint friction model.
        substeps: splitting steps per control period, a whole number ``>= 1``.
        integrator: ``"splitting"`` (the default, see the module docstring) or
            ``"radau"``, the reference: ``scipy.integrate.solve_ivp`` (Radau, rtol 1e-10)
            over every control period, slow and tight.
        backend: ``"auto"`` (compiled arithmetic when numba is installed and knows the
            friction model), ``"numba"`` or ``"numpy"``.
        max_evaluations: the Radau reference's budget of right-hand-side evaluations per
            control period (see :data:`RADAU_MAX_EVALUATIONS`).

    Raises:
        WrongTypeError: ``robot`` is not a :class:`~opfric.Robot` or ``friction`` not a
            :class:`~opfric.friction.FrictionModel`.
        ShapeError: the friction model is for another number of joints.
        GainError: ``substeps`` is not a whole number from 1 to
            :data:`~opfric.sim._checks.MAX_SUBSTEPS`, or ``max_evaluations`` not a positive
            integer.
        ChoiceError: unknown ``integrator`` or ``backend``.
    """

    def __init__(
        self,
        robot: Robot,
        friction: FrictionModel,
        *,
        substeps: int = 2,
        integrator: str = "splitting",
        backend: str = "auto",
        max_evaluations: int = RADAU_MAX_EVALUATIONS,
    ) -> None:
        instance("robot", robot, Robot, "Robot (from opfric.load_robot)")
        instance("friction", friction, FrictionModel, "FrictionModel (e.g. DahlFriction(...))")
        if friction.n_joints != robot.nv:
            raise ShapeError(
                f"friction {friction!r}", (friction.n_joints,), f"parameters for {robot.nv} joints"
            )
        self.substeps = substep_count(substeps)
        self.max_evaluations = _positive_integer("max_evaluations", max_evaluations)
        if not isinstance(integrator, str) or integrator not in INTEGRATORS:
            raise ChoiceError("integrator", integrator, INTEGRATORS)
        self.robot = robot
        self.friction = friction
        self.integrator = integrator
        spec = friction.kernel_spec()
        self.backend = choose_backend(
            backend, known=spec is not None, subject=f"the friction model {friction!r}"
        )
        nq, nv = robot.nq, robot.nv
        self._direct = nq == nv  # no continuous joint: q advances like v
        # the compiled path's parameters, state and scratch: rows of one work array
        self._work = np.zeros((PlantRow.COUNT, nq))
        self._kind = 0 if spec is None else int(spec.kind)
        if spec is not None:
            pack_plant_parameters(spec, self._work)
        w = self._work
        self._q, self._q_mid = w[PlantRow.Q], w[PlantRow.Q_MID]
        self._v, self._v_mid = w[PlantRow.V, :nv], w[PlantRow.V_MID, :nv]
        self._z, self._net = w[PlantRow.Z, : friction.state_dim], w[PlantRow.NET, :nv]
        self._model, self._data = robot.model, robot.data
        self._compiled = self.backend == "numba" and integrator == "splitting"
        self._clip: Callable[[FloatArray, FloatArray, np.ndarray], bool] = _clip_torque
        self._speed_ok: Callable[[FloatArray, float], bool] = _within_speed
        if self.backend == "numba":
            from . import _kernel

            self._begin, self._midpoint = _kernel.plant_begin, _kernel.plant_midpoint
            self._finish = _kernel.plant_finish
            self._clip, self._speed_ok = _kernel.clip_torque, _kernel.within_speed
            self._warm_up()

    def _warm_up(self) -> None:
        """One period at rest and a clip, so that every kernel is compiled (or loaded)."""
        robot = self.robot
        nv = robot.nv
        zeros = np.zeros(nv)
        self._advance_compiled(robot.neutral(), zeros, self.friction.initial_state(), zeros, 1e-3)
        self._clip(np.zeros(nv), np.ones(nv), np.zeros(nv, dtype=bool))
        self._speed_ok(zeros, 1.0)

    def acceleration(
        self, q: FloatArray, v: FloatArray, z: FloatArray, tau: FloatArray
    ) -> FloatArray:
        """qdd of (1) with the friction state ``z`` given."""
        return self.robot.forward_dynamics(q, v, tau - self.friction.force(z, v))

    def advance(
        self, q: FloatArray, v: FloatArray, z: FloatArray, tau: FloatArray, dt: float
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The state after ``dt`` [s] with ``tau`` held (see the module docstring).

        Inputs are not validated here (it runs every sample): float64 arrays of shape
        (nq,), (nv,), (state_dim,) and (nv,). The returned arrays are new.

        Raises:
            SimulationError: the Radau reference spent its evaluation budget (a
                discontinuity in the friction model stalls it: use ``"splitting"``) or
                failed.
        """
        if self._compiled:
            return self._advance_compiled(q, v, z, tau, dt)
        if self.integrator == "radau":
            return self._advance_reference(q, v, z, tau, dt)
        return self._advance_numpy(q, v, z, tau, dt)

    def clip_torque(self, tau: FloatArray, limit: FloatArray, saturated: np.ndarray) -> bool:
        """Clip ``tau`` to ``+-limit`` in place and mark the clipped joints ``True`` in
        ``saturated`` (others are left as they are); ``False`` if ``tau`` is not finite."""
        return self._clip(tau, limit, saturated)

    def within_speed(self, v: FloatArray, max_speed: float) -> bool:
        """Whether every ``|v_i| <= max_speed`` [rad/s] (``False`` for NaN)."""
        return self._speed_ok(v, max_speed)

    def _advance_numpy(
        self, q: FloatArray, v: FloatArray, z: FloatArray, tau: FloatArray, dt: float
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        h = dt / self.substeps
        half = 0.5 * h
        step, acc, integrate = self.friction.step, self.acceleration, self.robot.integrate
        for _ in range(self.substeps):
            z = step(z, v, half)
            a1 = acc(q, v, z, tau)
            v_mid = v + half * a1
            a2 = acc(integrate(q, half * v), v_mid, z, tau)
            q = integrate(q, h * v_mid)
            v = v + h * a2
            z = step(z, v, half)
        return q, v, z

    def _advance_compiled(
        self, q: FloatArray, v: FloatArray, z: FloatArray, tau: FloatArray, dt: float
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        kind, work = self._kind, self._work
        model, data, aba = self._model, self._data, pin.aba
        wq, wv, wq_mid, wv_mid, net = self._q, self._v, self._q_mid, self._v_mid, self._net
        h = dt / self.substeps
        last = self.substeps - 1
        # two half steps of z with the same v in a row make one whole step
        self._begin(kind, work, q, v, z, tau, 0.5 * h)
        for i in range(self.substeps):
            a1 = aba(model, data, wq, wv, net)
            if not self._direct:
                wq_mid[:] = self.robot.integrate(wq, 0.5 * h * wv)
            self._midpoint(kind, work, a1, h)
            a2 = aba(model, data, wq_mid, wv_mid, net)
            if not self._direct:
                wq[:] = self.robot.integrate(wq, h * wv_mid)
            self._finish(kind, work, a2, h, h if i < last else 0.5 * h)
        return wq.copy(), wv.copy(), self._z.copy()

    def _advance_reference(
        self, q: FloatArray, v: FloatArray, z: FloatArray, tau: FloatArray, dt: float
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        from scipy.integrate import solve_ivp

        robot, friction, nv = self.robot, self.friction, self.robot.nv
        budget = self.max_evaluations
        evaluations = 0

        def rhs(_t: float, x: FloatArray) -> FloatArray:
            nonlocal evaluations
            evaluations += 1
            if evaluations > budget:
                raise _EvaluationBudgetError
            qq = robot.integrate(q, x[:nv])
            vv, zz = x[nv : 2 * nv], x[2 * nv :]
            a = self.acceleration(qq, vv, zz, tau)
            return np.concatenate((vv, a, friction.state_rate(zz, vv)))

        x0 = np.concatenate((np.zeros(nv), v, z))
        try:
            sol = solve_ivp(rhs, (0.0, dt), x0, method="Radau", rtol=1e-10, atol=1e-13)
        except _EvaluationBudgetError:
            raise SimulationError(
                f"the 'radau' reference integrator spent its {budget} evaluations on one "
                f"control period of {dt:g} s without reaching its end: {friction!r} is "
                "discontinuous (sign(qd) at qd = 0) or too stiff for it; use "
                "integrator='splitting'"
            ) from None
        if not sol.success:
            raise SimulationError(
                f"the 'radau' reference integrator failed: {sol.message}; use "
                "integrator='splitting'"
            )
        x = sol.y[:, -1]
        return robot.integrate(q, x[:nv]), x[nv : 2 * nv].copy(), x[2 * nv :].copy()


def _positive_integer(name: str, value: int) -> int:
    """``value`` as an int >= 1 (bools and non-integral numbers refused)."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Integral) or value < 1:
        raise GainError(name, value, "a positive integer")
    return int(value)


def _clip_torque(tau: FloatArray, limit: FloatArray, saturated: np.ndarray) -> bool:
    """Clip tau to +-limit in place, marking clipped joints; False if tau is not finite."""
    over = np.abs(tau) > limit
    if over.any():
        np.clip(tau, -limit, limit, out=tau)
        saturated |= over
    return bool(np.all(np.isfinite(tau)))


def _within_speed(v: FloatArray, max_speed: float) -> bool:
    return bool(np.all(np.abs(v) <= max_speed))


def _orientation_reference(task: Task) -> list[list[float]] | None:
    """The reference rotation of a rotation-vector pose task, as plain data."""
    reference = getattr(task, "reference", None)
    return reference.tolist() if isinstance(reference, np.ndarray) else None


def _check_start(
    robot: Robot,
    controller: TaskSpaceController,
    friction: FrictionModel,
    q0: ArrayLike,
    v0: ArrayLike | None,
    z0: ArrayLike | None,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The initial state ``(q, v, z)`` checked against the robot and the friction model,
    and that the controller has a reference."""
    if controller.robot is not robot and controller.robot.model.nv != robot.nv:
        raise ShapeError("controller", (controller.robot.nv,), f"a controller for nv = {robot.nv}")
    if controller.y_desired is None:
        raise InvalidInputError(
            "the controller has no target: call controller.set_target(y_d) or "
            "controller.set_reference(reference)"
        )
    q = robot.check_q(q0, "q0")
    within_joint_limits(robot, q, "q0")
    v = np.zeros(robot.nv) if v0 is None else robot.check_v(v0, "v0")
    z = friction.initial_state() if z0 is None else as_vector("z0", z0, friction.state_dim)
    return q, v, z.copy()


def _saturation_warning(traj: Trajectory, robot: Robot) -> SaturationWarning | None:
    """The warning for a run clipped on more than :data:`SATURATION_WARNING` of its samples."""
    if not len(traj):
        return None
    fraction = float(traj.saturated.any(axis=1).mean())
    if fraction <= SATURATION_WARNING:
        return None
    per_joint = traj.saturated.mean(axis=0)
    joints = ", ".join(
        f"{name!r} {100 * share:.1f} %"
        for name, share in zip(robot.joint_names, per_joint, strict=True)
        if share > 0
    )
    return SaturationWarning(
        f"the torque was clipped to the effort limits on {100 * fraction:.1f} % of the "
        f"samples (more than {100 * SATURATION_WARNING:g} %; by joint: {joints}): the run "
        "shows the limits more than the control law; lower the gains or the distance to "
        "the target"
    )


def _joint_limit_warning(traj: Trajectory) -> JointLimitWarning | None:
    """The warning for a run in which a joint reached a position limit."""
    m = traj.metrics()
    if not m.joint_limit_hit:
        return None
    return JointLimitWarning(
        f"joint {' and '.join(map(repr, m.joint_limit_joints))} reached its position limit "
        f"(first at t = {m.joint_limit_time:.4g} s); the simulated arm has no stop and went "
        "on, a real one would not: move the target or the start away from the limit, or "
        "on a redundant arm keep the joint off it with the posture (its q_rest, or "
        "limit_gain= of opfric.Posture)"
    )


def simulate(
    robot: Robot,
    controller: TaskSpaceController,
    *,
    friction: FrictionModel,
    q0: ArrayLike,
    duration: float,
    v0: ArrayLike | None = None,
    z0: ArrayLike | None = None,
    sensor: Sensor | None = None,
    substeps: int = 2,
    integrator: str = "splitting",
    backend: str = "auto",
    torque_limit: bool = True,
    max_speed: float = 100.0,
    check_singularity: bool = True,
    out: str | Path | None = None,
) -> Trajectory:
    """Run the closed loop for ``duration`` seconds and return the :class:`Trajectory`.

    The controller (whose target or reference must be set) is reset at the start, so that
    its clock starts with the run, and runs every ``controller.dt`` on what the ``sensor``
    gives it; its torque is clipped to ``robot.effort_limit`` when ``torque_limit`` is on,
    and held until the next sample while the plant (the rigid arm with ``friction``) is
    integrated (see the module docstring). The trajectory records, per sample, the
    reference the controller used (``y_desired``, its ``last_y_desired``), and the run's
    settings the reference's points and times and the arm's joint limits.

    Every argument is checked before the run starts, ``out`` included (its folder must
    be writable), so a run is never computed only to find it cannot be saved. The file
    is written atomically (a temporary name, then renamed): ``out`` holds either its old
    content or the whole run. A run that clips its torque on more than
    :data:`SATURATION_WARNING` of its samples issues a
    :class:`~opfric.exceptions.SaturationWarning`, one in which a joint reaches a position
    limit a :class:`~opfric.exceptions.JointLimitWarning` (the plant has no stops: the run
    goes on; :attr:`Metrics.joint_limit_time` says when).

    Args:
        robot: the plant's rigid-body model.
        controller: a controller built on a task of ``robot``, target or reference set.
        friction: the plant's friction model (the truth).
        q0: initial configuration, shape (nq,), inside the joint limits.
        duration: simulated time [s].
        v0: initial joint velocity (default rest), shape (nv,).
        z0: initial friction state of the plant (default zero), shape (state_dim,).
        sensor: :class:`IdealSensor` (default) or :class:`EncoderSensor`.
        substeps: plant steps per control period, a whole number from 1 to
            :data:`~opfric.sim._checks.MAX_SUBSTEPS`.
        integrator: ``"splitting"`` or the slow reference ``"radau"`` (see :class:`Plant`).
        backend: the plant's arithmetic, ``"auto"``, ``"numba"`` or ``"numpy"``.
        torque_limit: clip torques to the robot's effort limits.
        max_speed: a joint faster than this [rad/s] counts as divergence.
        check_singularity: stop at a kinematic singularity of the task.
        out: if given, the trajectory is saved there (also when the run fails).

    Returns:
        The run. If saving it to ``out`` failed at the end, a
        :class:`~opfric.exceptions.SaveWarning` says why and the run is returned all the
        same.

    Raises:
        InvalidInputError: a bad argument (the message names it and what would work).
        OutputPathError: ``out`` cannot be written (checked before the run).
        SimulationError: the run stopped early (divergence, singularity, interruption);
            ``error.trajectory`` holds every sample computed until then, also saved to
            ``out`` if given; if that save failed, ``error.save_error`` says why (the
            run's own error is still the one raised).
    """
    instance("robot", robot, Robot, "Robot (from opfric.load_robot)")
    instance(
        "controller",
        controller,
        TaskSpaceController,
        "controller (ResolvedAccelerationController or TransposeJacobianController)",
    )
    instance("friction", friction, FrictionModel, "FrictionModel (e.g. DahlFriction(...))")
    sensor = IdealSensor() if sensor is None else sensor
    instance("sensor", sensor, Sensor, "Sensor (IdealSensor() or EncoderSensor(...))")
    duration = positive_number("duration", duration)
    substeps = substep_count(substeps)
    max_speed = positive_number("max_speed", max_speed)
    instance("integrator", integrator, str, f"str, one of {', '.join(map(repr, INTEGRATORS))}")
    instance("backend", backend, str, f"str, one of {', '.join(map(repr, BACKENDS))}")
    torque_limit = flag("torque_limit", torque_limit)
    check_singularity = flag("check_singularity", check_singularity)
    if out is not None:
        instance("out", out, (str, os.PathLike), "file path (str or pathlib.Path)")
        check_output_path(out, what="trajectory")
    q, v, z = _check_start(robot, controller, friction, q0, v0, z0)
    plant = Plant(robot, friction, substeps=substeps, integrator=integrator, backend=backend)
    dt = controller.dt
    n_samples = math.floor(duration / dt + 1e-9) + 1
    task = controller.task
    columns = 1 + robot.nq + 2 * robot.nv + 2 * task.dim + friction.state_dim
    columns += controller.compensation.state_dim
    size = n_samples * (8 * columns + robot.nv)  # [bytes] of the rows below
    if size > MAX_RUN_BYTES:
        raise InvalidInputError(
            f"duration = {duration:g} s at dt = {dt:g} s is {n_samples:,} samples, "
            f"{size / 2**30:.1f} GiB of rows, past the limit of {MAX_RUN_BYTES / 2**30:g} "
            "GiB: simulate shorter runs, each starting where the last one ended"
        )
    limit = robot.effort_limit if torque_limit else np.full(robot.nv, np.inf)
    limit = np.where(limit > 0, limit, np.inf)  # a zero limit in a URDF means "none given"

    rows_t = np.empty(n_samples)
    rows_q = np.empty((n_samples, robot.nq))
    rows_v = np.empty((n_samples, robot.nv))
    rows_tau = np.empty((n_samples, robot.nv))
    rows_y = np.empty((n_samples, task.dim))
    rows_yd = np.empty((n_samples, task.dim))
    rows_z = np.empty((n_samples, friction.state_dim))
    rows_zh = np.empty((n_samples, controller.compensation.state_dim))
    rows_sat = np.zeros((n_samples, robot.nv), dtype=bool)

    settings = {
        "robot": robot.name,
        "tip": task.frame,
        "locked_joints": robot.locked_joints,
        "task": repr(task),
        "task_settings": task.settings(),
        "angular": list(task.angular),
        "orientation_reference": _orientation_reference(task),
        "friction": repr(friction),
        "friction_parameters": {k: v.tolist() for k, v in friction.parameters.items()},
        "sensor": sensor.settings(),
        "duration": duration,
        "substeps": substeps,
        "integrator": integrator,
        "torque_limit": torque_limit,
        "joint_limits": bounded_joints(robot),
        "q0": q.tolist(),
        **controller.settings(),
    }

    def trajectory(count: int, status: str) -> Trajectory:
        traj = Trajectory(
            t=rows_t[:count].copy(),
            q=rows_q[:count].copy(),
            v=rows_v[:count].copy(),
            tau=rows_tau[:count].copy(),
            y=rows_y[:count].copy(),
            y_desired=rows_yd[:count].copy(),
            z=rows_z[:count].copy(),
            z_hat=rows_zh[:count].copy(),
            saturated=rows_sat[:count].copy(),
            settings=settings,
            status=status,
        )
        for warning in (_saturation_warning(traj, robot), _joint_limit_warning(traj)):
            if warning is not None:
                warn(warning)
        return traj

    def stopped(
        kind: type[SimulationError], message: str, count: int, status: str
    ) -> SimulationError:
        """The run's error, with its samples, saved to ``out`` if asked (a failed save is
        reported on the error, never in its place)."""
        error = kind(message, trajectory(count, status))
        error.save_error = _save(error.trajectory, out)
        if error.save_error is not None:
            error.add_note(f"the samples were not saved: {error.save_error}")
        return error

    clip, speed_ok = plant.clip_torque, plant.within_speed
    sensor.reset(robot, q, v, dt)
    q_meas, v_meas = sensor.measure(q, v)
    controller.reset(q_meas, v_meas)
    k = filled = 0  # the sample being computed, and how many rows are complete
    try:
        for k in range(n_samples):
            if k:
                q_meas, v_meas = sensor.measure(q, v)
            tau = controller.step(q_meas, v_meas)
            y = controller.last_output if sensor.ideal else task.output(q)
            rows_t[k] = k * dt
            rows_q[k], rows_v[k], rows_y[k], rows_z[k] = q, v, y, z
            rows_yd[k] = controller.last_y_desired
            rows_zh[k] = controller.last_z_hat
            finite = clip(tau, limit, rows_sat[k])
            rows_tau[k] = tau
            filled = k + 1
            if check_singularity:
                controller.check_singularity(q_meas)
            if not finite:
                raise DivergenceError(f"non-finite torque {tau.tolist()} at t = {k * dt:.4f} s")
            if k == n_samples - 1:
                break
            q, v, z = plant.advance(q, v, z, tau, dt)
            if not speed_ok(v, max_speed):
                raise DivergenceError(
                    f"joint velocity {v.tolist()} [rad/s] beyond max_speed = {max_speed} at "
                    f"t = {(k + 1) * dt:.4f} s"
                )
    except SingularityError as exc:
        raise stopped(
            SimulationSingularityError,
            f"stopped at t = {k * dt:.4f} s: {exc}",
            filled,
            f"singular: {exc}",
        ) from exc
    except DivergenceError as exc:
        raise stopped(DivergenceError, str(exc), filled, f"diverged: {exc}") from None
    except SimulationError as exc:  # the plant's integrator gave up (Plant.advance)
        raise stopped(
            SimulationError, f"stopped at t = {k * dt:.4f} s: {exc}", filled, f"failed: {exc}"
        ) from None
    except KeyboardInterrupt:
        raise stopped(
            SimulationInterruptedError, f"interrupted at t = {k * dt:.4f} s", filled, "interrupted"
        ) from None
    except (FloatingPointError, np.linalg.LinAlgError) as exc:
        raise stopped(
            SimulationError, f"stopped at t = {k * dt:.4f} s: {exc}", filled, f"failed: {exc}"
        ) from exc
    traj = trajectory(n_samples, "complete")
    try:
        failed = _save(traj, out, interruptible=True)
    except KeyboardInterrupt:
        error = SimulationInterruptedError(
            f"interrupted while saving to {str(out)!r}: the run completed ({n_samples} "
            "samples, in error.trajectory) and the file keeps its previous content",
            traj,
        )
        error.save_error = OutputPathError(str(out), "interrupted while writing it")
        raise error from None
    if failed is not None:
        warn(
            SaveWarning(
                f"the run completed but was not saved: {failed}; it is returned all the "
                "same (save it elsewhere with trajectory.save(path))",
                failed,
            )
        )
    return traj


def _save(
    traj: Trajectory, out: str | Path | None, *, interruptible: bool = False
) -> OutputPathError | None:
    """Save ``traj`` to ``out`` if given; the error of a failed save, else ``None``.

    A second Ctrl-C during the save of a stopped run (``interruptible`` off) is recorded
    as a failed save, so the run's own error still reaches the caller; the file keeps its
    previous content either way (the write is atomic).
    """
    if out is None:
        return None
    try:
        traj.save(out)
    except OutputPathError as exc:
        return exc
    except KeyboardInterrupt:
        if interruptible:
            raise
        return OutputPathError(str(out), "interrupted while writing it; it keeps its old content")
    return None
