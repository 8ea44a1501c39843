"""Closed-loop simulation: the rigid arm (1) with friction at the joints, a sampled controller.

Between two control samples the torque is held and the plant

    M(q) qdd + C(q, qd) qd + g(q) + f(z, qd) = tau,     dz/dt = state_rate(z, qd)

is integrated over ``substeps`` steps of ``h = dt / substeps``, each a symmetric
(Strang) splitting:

1. the friction state over ``h/2`` with the velocity held, by the model's exact,
   unconditionally stable :meth:`~opfric.friction.base.FrictionModel.step`;
2. the mechanics ``(q, qd)`` over ``h`` by classical Runge-Kutta 4 with ``z`` held,
   the joint accelerations from Pinocchio's ABA;
3. the friction state over ``h/2`` again, with the new velocity.

The splitting is second order in ``h`` and never unstable in the stiff bristle state,
whatever the speed; its accuracy against a tight ``solve_ivp`` Radau reference is a
tested property (``tests/test_simulator.py``).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, positive_scalar
from ..control.controller import ResolvedAccelerationController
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
from .sensors import IdealSensor, Sensor
from .trajectory import Trajectory

INTEGRATORS = ("splitting", "radau")


class Plant:
    """The rigid arm (1) with a friction model at its joints, advanced over held torque.

    Args:
        robot: the rigid-body model.
        friction: the joint friction model.
        substeps: splitting steps per control period.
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
        h = dt / self.substeps
        half = 0.5 * h
        step, acc, integrate = self.friction.step, self.acceleration, self.robot.integrate
        for _ in range(self.substeps):
            z = step(z, v, half)
            a1 = acc(q, v, z, tau)
            v2 = v + half * a1
            a2 = acc(integrate(q, half * v), v2, z, tau)
            v3 = v + half * a2
            a3 = acc(integrate(q, half * v2), v3, z, tau)
            v4 = v + h * a3
            a4 = acc(integrate(q, h * v3), v4, z, tau)
            q = integrate(q, (h / 6.0) * (v + 2.0 * v2 + 2.0 * v3 + v4))
            v = v + (h / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
            z = step(z, v, half)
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


def simulate(
    robot: Robot,
    controller: ResolvedAccelerationController,
    *,
    friction: FrictionModel,
    q0: ArrayLike,
    duration: float,
    v0: ArrayLike | None = None,
    z0: ArrayLike | None = None,
    sensor: Sensor | None = None,
    substeps: int = 2,
    integrator: str = "splitting",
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
        q0, v0, z0: initial configuration, velocity (default rest) and friction state
            (default zero).
        duration: simulated time [s].
        sensor: :class:`IdealSensor` (default) or :class:`EncoderSensor`.
        substeps: plant steps per control period.
        integrator: ``"splitting"`` or the slow reference ``"radau"`` (see :class:`Plant`).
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
    plant = Plant(robot, friction, substeps=substeps, integrator=integrator)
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
        "task": repr(task),
        "angular": list(task.angular),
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

    sensor.reset(robot, q, v, dt)
    q_meas, v_meas = sensor.measure(q, v)
    controller.reset(q_meas, v_meas)
    k = 0
    try:
        for k in range(n_samples):
            if k:
                q_meas, v_meas = sensor.measure(q, v)
            tau = controller.step(q_meas, v_meas)
            state = controller.last_state
            assert state is not None
            y = state.y if sensor.ideal else task.output(q)
            rows_t[k] = k * dt
            rows_q[k], rows_v[k], rows_y[k], rows_z[k] = q, v, y, z
            rows_zh[k] = controller.last_z_hat
            sat = np.abs(tau) > limit
            if sat.any():
                tau = np.clip(tau, -limit, limit)
                rows_sat[k] = sat
            rows_tau[k] = tau
            if check_singularity:
                task.check_singularity(state, q_meas)
            if not np.all(np.isfinite(tau)):
                raise DivergenceError(f"non-finite torque {tau.tolist()} at t = {k * dt:.4f} s")
            if k == n_samples - 1:
                break
            q, v, z = plant.advance(q, v, z, tau, dt)
            if not (np.all(np.isfinite(v)) and np.abs(v).max() <= max_speed):
                raise DivergenceError(
                    f"joint velocity {v.tolist()} [rad/s] beyond max_speed = {max_speed} at "
                    f"t = {(k + 1) * dt:.4f} s"
                )
    except SingularityError as exc:
        raise SimulationSingularityError(
            f"stopped at t = {k * dt:.4f} s: {exc}", trajectory(k + 1, f"singular: {exc}")
        ) from exc
    except DivergenceError as exc:
        raise DivergenceError(str(exc), trajectory(k + 1, f"diverged: {exc}")) from None
    except KeyboardInterrupt:
        raise SimulationInterruptedError(
            f"interrupted at t = {k * dt:.4f} s", trajectory(k, "interrupted")
        ) from None
    except (FloatingPointError, np.linalg.LinAlgError) as exc:
        raise SimulationError(
            f"stopped at t = {k * dt:.4f} s: {exc}", trajectory(k, f"failed: {exc}")
        ) from exc
    return trajectory(n_samples, "complete")
