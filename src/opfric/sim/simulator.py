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
(:mod:`opfric.sim._kernel`) for the friction models it knows.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from .._validation import FloatArray, positive_scalar
from ..control.base import TaskSpaceController
from ..control.controller import BACKENDS
from ..exceptions import (
    ChoiceError,
    DivergenceError,
    InvalidInputError,
    ShapeError,
    SimulationError,
    SimulationInterruptedError,
    SimulationSingularityError,
    SingularityError,
)
from ..friction.base import FrictionModel
from ..robot import Robot
from ..tasks.base import Task
from .sensors import IdealSensor, Sensor
from .trajectory import Trajectory

INTEGRATORS = ("splitting", "radau")


class Plant:
    """The rigid arm (1) with a friction model at its joints, advanced over held torque.

    Args:
        robot: the rigid-body model.
        friction: the joint friction model.
        substeps: splitting steps per control period.
        backend: ``"auto"`` (compiled arithmetic when numba is installed and knows the
            friction model), ``"numba"`` or ``"numpy"``.
        integrator: ``"splitting"`` (the default, see the module docstring) or
            ``"radau"``, the reference: ``scipy.integrate.solve_ivp`` (Radau, rtol 1e-10)
            over every control period, slow and tight.
    """

    def __init__(
        self,
        robot: Robot,
        friction: FrictionModel,
        *,
        substeps: int = 2,
        integrator: str = "splitting",
        backend: str = "auto",
    ) -> None:
        if friction.n_joints != robot.nv:
            raise ShapeError(
                f"friction {friction!r}", (friction.n_joints,), f"parameters for {robot.nv} joints"
            )
        if substeps < 1:
            raise InvalidInputError(f"substeps must be >= 1; got {substeps}")
        if integrator not in INTEGRATORS:
            raise ChoiceError("integrator", integrator, INTEGRATORS)
        self.robot = robot
        self.friction = friction
        self.substeps = int(substeps)
        self.integrator = integrator
        self._spec = friction.kernel_spec()
        self._net, self._v_mid = np.empty(robot.nv), np.empty(robot.nv)
        self._q_mid = np.empty(robot.nq)
        self.backend = _plant_backend(backend, self._spec is not None, friction)

    def acceleration(
        self, q: FloatArray, v: FloatArray, z: FloatArray, tau: FloatArray
    ) -> FloatArray:
        """qdd of (1) with the friction state ``z`` given."""
        return self.robot.forward_dynamics(q, v, tau - self.friction.force(z, v))

    def advance(
        self, q: FloatArray, v: FloatArray, z: FloatArray, tau: FloatArray, dt: float
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The state after ``dt`` [s] with ``tau`` held (see the module docstring)."""
        if self.integrator == "radau":
            return self._advance_reference(q, v, z, tau, dt)
        if self.backend == "numba":
            return self._advance_compiled(q, v, z, tau, dt)
        return self._advance_numpy(q, v, z, tau, dt)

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
        from ._kernel import axpy, relax_net_torque

        assert self._spec is not None
        kind, fv, fc, sigma0, pps = self._spec
        model, data, aba = self.robot.model, self.robot.data, pin.aba
        direct = self.robot.nq == self.robot.nv
        q, v, z = q.copy(), v.copy(), z.copy()
        net, v_mid, q_mid = self._net, self._v_mid, self._q_mid  # scratch, kept
        h = dt / self.substeps
        relax_h = 0.5 * h  # two half steps with the same v in a row make one whole step
        for _ in range(self.substeps):
            relax_net_torque(kind, z, v, relax_h, tau, fv, fc, sigma0, pps, net)
            relax_h = h
            a1 = aba(model, data, q, v, net)
            axpy(v, 0.5 * h, a1, v_mid)
            if direct:
                axpy(q, 0.5 * h, v, q_mid)
            else:
                q_mid = self.robot.integrate(q, 0.5 * h * v)
            relax_net_torque(kind, z, v_mid, 0.0, tau, fv, fc, sigma0, pps, net)
            a2 = aba(model, data, q_mid, v_mid, net)
            if direct:
                axpy(q, h, v_mid, q)
            else:
                q = self.robot.integrate(q, h * v_mid)
            axpy(v, h, a2, v)
        relax_net_torque(kind, z, v, 0.5 * h, tau, fv, fc, sigma0, pps, net)
        return q, v, z

    def _advance_reference(
        self, q: FloatArray, v: FloatArray, z: FloatArray, tau: FloatArray, dt: float
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        from scipy.integrate import solve_ivp

        robot, friction, nv = self.robot, self.friction, self.robot.nv

        def rhs(_t: float, x: FloatArray) -> FloatArray:
            qq = robot.integrate(q, x[:nv])
            vv, zz = x[nv : 2 * nv], x[2 * nv :]
            a = self.acceleration(qq, vv, zz, tau)
            return np.concatenate((vv, a, friction.state_rate(zz, vv)))

        x0 = np.concatenate((np.zeros(nv), v, z))
        sol = solve_ivp(rhs, (0.0, dt), x0, method="Radau", rtol=1e-10, atol=1e-13)
        x = sol.y[:, -1]
        return robot.integrate(q, x[:nv]), x[nv : 2 * nv].copy(), x[2 * nv :].copy()


def _clip_torque(tau: FloatArray, limit: FloatArray, saturated: np.ndarray) -> bool:
    """Clip tau to +-limit in place, marking clipped joints; False if tau is not finite."""
    over = np.abs(tau) > limit
    if over.any():
        np.clip(tau, -limit, limit, out=tau)
        saturated[:] = over
    return bool(np.all(np.isfinite(tau)))


def _within_speed(v: FloatArray, max_speed: float) -> bool:
    return bool(np.all(np.abs(v) <= max_speed))


def _orientation_reference(task: Task) -> list[list[float]] | None:
    """The reference rotation of a rotation-vector pose task, as plain data."""
    reference = getattr(task, "reference", None)
    return reference.tolist() if isinstance(reference, np.ndarray) else None


def _plant_backend(backend: str, known: bool, friction: FrictionModel) -> str:
    if backend not in BACKENDS:
        raise ChoiceError("backend", backend, BACKENDS)
    if backend == "numpy":
        return backend
    try:
        from . import _kernel  # noqa: F401
    except ImportError:
        available = False
    else:
        available = True
    if available and known:
        return "numba"
    if backend == "numba":
        raise InvalidInputError(
            f"backend 'numba' needs numba installed and a friction model it knows; "
            f"got {friction!r} (use backend='numpy')"
        )
    return "numpy"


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

    The controller (whose target must be set) runs every ``controller.dt`` on what the
    ``sensor`` gives it; its torque is clipped to ``robot.effort_limit`` when
    ``torque_limit`` is on, and held until the next sample while the plant (the rigid arm
    with ``friction``) is integrated (see the module docstring).

    Args:
        robot: the plant's rigid-body model.
        controller: a controller built on a task of ``robot``, target set.
        friction: the plant's friction model (the truth).
        q0: initial configuration, shape (nq,).
        v0: initial joint velocity (default rest), shape (nv,).
        z0: initial friction state of the plant (default zero), shape (state_dim,).
        duration: simulated time [s].
        sensor: :class:`IdealSensor` (default) or :class:`EncoderSensor`.
        substeps: plant steps per control period.
        integrator: ``"splitting"`` or the slow reference ``"radau"`` (see :class:`Plant`).
        backend: the plant's arithmetic, ``"auto"``, ``"numba"`` or ``"numpy"``.
        torque_limit: clip torques to the robot's effort limits.
        max_speed: a joint faster than this [rad/s] counts as divergence.
        check_singularity: stop at a kinematic singularity of the task.
        out: if given, the trajectory is saved there (also when the run fails).

    Raises:
        SimulationError: the run stopped early (divergence, singularity, interruption);
            ``error.trajectory`` holds every sample computed until then, also saved to
            ``out`` if given.
    """
    duration = positive_scalar("duration", duration)
    if controller.robot is not robot and controller.robot.model.nv != robot.nv:
        raise ShapeError("controller", (controller.robot.nv,), f"a controller for nv = {robot.nv}")
    if controller.y_desired is None:
        raise InvalidInputError("the controller has no target: call controller.set_target(y_d)")
    plant = Plant(robot, friction, substeps=substeps, integrator=integrator, backend=backend)
    sensor = sensor if sensor is not None else IdealSensor()
    q = robot.check_q(q0, "q0")
    v = np.zeros(robot.nv) if v0 is None else robot.check_v(v0, "v0")
    z = friction.initial_state() if z0 is None else np.array(z0, dtype=float)
    if z.shape != (friction.state_dim,):
        raise ShapeError("z0", z.shape, f"({friction.state_dim},)")
    dt = controller.dt
    n_samples = math.floor(duration / dt + 1e-9) + 1
    task = controller.task
    limit = robot.effort_limit if torque_limit else np.full(robot.nv, np.inf)
    limit = np.where(limit > 0, limit, np.inf)  # a zero limit in a URDF means "none given"

    rows_t = np.empty(n_samples)
    rows_q = np.empty((n_samples, robot.nq))
    rows_v = np.empty((n_samples, robot.nv))
    rows_tau = np.empty((n_samples, robot.nv))
    rows_y = np.empty((n_samples, task.dim))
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
        "q0": q.tolist(),
        **controller.settings(),
    }
    y_desired = controller.y_desired

    def trajectory(count: int, status: str) -> Trajectory:
        traj = Trajectory(
            t=rows_t[:count].copy(),
            q=rows_q[:count].copy(),
            v=rows_v[:count].copy(),
            tau=rows_tau[:count].copy(),
            y=rows_y[:count].copy(),
            y_desired=np.tile(y_desired, (count, 1)),
            z=rows_z[:count].copy(),
            z_hat=rows_zh[:count].copy(),
            saturated=rows_sat[:count].copy(),
            settings=settings,
            status=status,
        )
        if out is not None:
            traj.save(out)
        return traj

    clip, speed_ok = _clip_torque, _within_speed
    if plant.backend == "numba":
        from ._kernel import clip_torque as clip
        from ._kernel import within_speed as speed_ok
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
        raise SimulationSingularityError(
            f"stopped at t = {k * dt:.4f} s: {exc}", trajectory(filled, f"singular: {exc}")
        ) from exc
    except DivergenceError as exc:
        raise DivergenceError(str(exc), trajectory(filled, f"diverged: {exc}")) from None
    except KeyboardInterrupt:
        raise SimulationInterruptedError(
            f"interrupted at t = {k * dt:.4f} s", trajectory(filled, "interrupted")
        ) from None
    except (FloatingPointError, np.linalg.LinAlgError) as exc:
        raise SimulationError(
            f"stopped at t = {k * dt:.4f} s: {exc}", trajectory(filled, f"failed: {exc}")
        ) from exc
    return trajectory(n_samples, "complete")
