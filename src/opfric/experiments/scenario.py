"""A regulation experiment as data: robot, task, friction, gains, start, target, sensor.

:func:`build_scenario` reads a robot's data file (``robot.info``, the bundled
``robots/NAME/NAME.toml``: ``[robot]``, ``[friction]``, ``[control]``, ``[sensor]``,
``[experiment]``), fills what is missing from :mod:`opfric.experiments.defaults`, and
applies the caller's overrides. The resulting :class:`Scenario` builds the four
controllers of docs/theory.md, the two sensors, and runs the closed loop.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_vector, gain_matrix, positive_per_joint, positive_scalar
from ..control import Compensation, ResolvedAccelerationController
from ..control.redundancy import Posture, default_posture
from ..control.registry import COMPENSATIONS as _REGISTRY
from ..control.registry import OBSERVERS as OBSERVERS  # the laws with an observer
from ..control.registry import (
    PAPER_COMPENSATIONS,
    build_compensation,
    compensation_entry,
)
from ..exceptions import ChoiceError, InvalidInputError, ShapeError
from ..friction import DahlFriction, FrictionModel, LuGreFriction, ViscousCoulombFriction
from ..references import MinimumJerk
from ..robot import Robot
from ..sim import EncoderSensor, IdealSensor, Sensor, Trajectory, simulate
from ..tasks import PoseTask, PositionTask, Task
from . import defaults

# The names below are views of the one table, opfric.control.registry, kept for callers.
#: controller names of the paper's comparison: the plain law, (18), (17), and (7)-(9)
COMPENSATIONS = PAPER_COMPENSATIONS
#: every law ``opfric simulate`` knows
ALL_COMPENSATIONS = tuple(_REGISTRY)
#: what each name stands for, with the paper's equation numbers
COMPENSATION_LABELS = {name: entry.label for name, entry in _REGISTRY.items()}
#: the plant's friction (the truth)
PLANT_FRICTIONS = ("dahl", "lugre", "viscous-coulomb")
SENSORS = ("ideal", "encoder")
#: velocity estimates of the encoder sensor (see :class:`~opfric.EncoderSensor`)
VELOCITY_ESTIMATES = ("backward", "filtered")
#: default cut-off of the filtered velocity estimate [Hz]
CUTOFF_HZ = 50.0

_ELBOW = re.compile(r"^\s*q(\d+)\s*([<>])\s*0\s*$")


@dataclass(frozen=True)
class Scenario:
    """Everything a run needs, resolved to arrays.

    Attributes:
        robot: the arm.
        task: the output y = h(q).
        q0: the start configuration, at rest.
        target: the target output y_d.
        friction: the friction data (sigma0, fc, fv): the controllers' knowledge, and the
            plant's truth when ``plant_name == "dahl"``.
        plant: the plant's friction model.
        plant_name: one of :data:`PLANT_FRICTIONS`.
        kp: Kp [1/s^2], shape (dim, dim).
        kv: Kv [1/s], shape (dim, dim).
        k0: diagonal of the observer gain K0 [s], shape (nv,).
        dt: sampling period [s].
        duration: simulated time [s].
        counts_per_rev: encoder resolution [counts per revolution].
        defaulted: which parts came from :mod:`~opfric.experiments.defaults` (empty when
            the data file supplied everything).
    """

    robot: Robot
    task: Task
    q0: FloatArray
    target: FloatArray
    friction: DahlFriction
    plant: FrictionModel
    plant_name: str
    kp: FloatArray
    kv: FloatArray
    k0: FloatArray
    dt: float
    duration: float
    counts_per_rev: float
    defaulted: tuple[str, ...] = ()

    def knowledge(self, model: type) -> FrictionModel:
        """The controllers' friction model of class ``model``: the friction data itself,
        or for :class:`~opfric.friction.LuGreFriction` the LuGre model of
        :func:`~opfric.experiments.defaults.lugre_from_dahl` (which knows the Stribeck
        bump of the ``"lugre"`` plant)."""
        if isinstance(self.friction, model):
            return self.friction
        if model is LuGreFriction:
            return defaults.lugre_from_dahl(self.friction)
        raise InvalidInputError(
            f"the scenario's friction data {self.friction!r} gives no {model.__name__}"
        )

    def compensation(self, name: str) -> Compensation:
        """A fresh compensation of :data:`opfric.control.registry.COMPENSATIONS`
        (``"none"``, ``"viscous"`` (18), ``"coulomb"`` (17), ``"dahl"`` (7)-(9),
        ``"lugre"``, ...), built from this scenario's friction data (:meth:`knowledge`)
        and K0.

        Raises:
            ChoiceError: ``name`` is not one of :data:`ALL_COMPENSATIONS`.
        """
        entry = compensation_entry(name)
        return build_compensation(name, self.knowledge(entry.model), k0=self.k0)

    def posture(self) -> Posture | None:
        """The posture of a redundant arm (``task.dim < robot.nv``): the start
        configuration, with :func:`~opfric.control.redundancy.default_posture`'s gains;
        ``None`` for a square task."""
        if self.task.dim >= self.robot.nv:
            return None
        return default_posture(self.robot, self.q0)

    def controller(
        self,
        compensation: str,
        *,
        backend: str = "auto",
        check_margins: bool = True,
        move_time: float | None = None,
    ) -> ResolvedAccelerationController:
        """The resolved-acceleration controller (7) with that compensation (``backend`` and
        ``check_margins``: see the controller), with :meth:`posture` on a redundant arm.

        Its reference is the target, constant, or with ``move_time`` [s] the minimum-jerk
        move from the start's output to the target in that time (from ``t = 0``).

        Raises:
            GainError: ``move_time`` is not a positive number.
        """
        ctrl = ResolvedAccelerationController(
            self.task,
            kp=self.kp,
            kv=self.kv,
            compensation=self.compensation(compensation),
            dt=self.dt,
            backend=backend,
            check_margins=check_margins,
            posture=self.posture(),
        )
        if move_time is None:
            ctrl.set_target(self.target, q_guess=self.q0)
        else:
            length = positive_scalar("move_time", move_time)
            move = MinimumJerk(self.task.output(self.q0), self.target, length)
            ctrl.set_reference(move, q_guess=self.q0)
        return ctrl

    def sensor(
        self, name: str, *, velocity: str = "backward", cutoff_hz: float = CUTOFF_HZ
    ) -> Sensor:
        """A fresh sensor: ``"ideal"``, or ``"encoder"`` (quantised at ``counts_per_rev``,
        velocity by ``velocity``: ``"backward"`` difference or ``"filtered"`` at
        ``cutoff_hz``).

        Raises:
            ChoiceError: unknown sensor or velocity estimate.
        """
        if name == "ideal":
            return IdealSensor()
        if name == "encoder":
            if velocity not in VELOCITY_ESTIMATES:
                raise ChoiceError("velocity estimate", velocity, VELOCITY_ESTIMATES)
            return EncoderSensor(self.counts_per_rev, velocity=velocity, cutoff_hz=cutoff_hz)
        raise ChoiceError("sensor", name, SENSORS)

    def run(
        self,
        compensation: str,
        *,
        sensor: str = "ideal",
        velocity: str = "backward",
        cutoff_hz: float = CUTOFF_HZ,
        duration: float | None = None,
        z0: ArrayLike | None = None,
        out: str | Path | None = None,
        move_time: float | None = None,
    ) -> Trajectory:
        """Simulate the closed loop from ``q0`` at rest (plant friction state ``z0``,
        default relaxed) for ``duration`` (default: the scenario's) seconds, to the
        target, or along the minimum-jerk move of ``move_time`` [s] to it
        (:meth:`controller`).

        Raises:
            GainError: ``move_time`` is not a positive number.
            SimulationError: the run stopped early; ``error.trajectory`` has its samples
                (also written to ``out`` if given).
        """
        ctrl = self.controller(compensation, move_time=move_time)
        return simulate(
            self.robot,
            ctrl,
            friction=self.plant,
            q0=self.q0,
            duration=self.duration if duration is None else duration,
            sensor=self.sensor(sensor, velocity=velocity, cutoff_hz=cutoff_hz),
            z0=z0,
            out=out,
        )


def describe_output(task: Task) -> str:
    """The components of a task's output, with units, e.g. ``"x, z [m]"``."""
    if isinstance(task, PositionTask):
        return f"{', '.join(task.axes)} [m]"
    if isinstance(task, PoseTask):
        return "x, y, z [m], roll, pitch, yaw [rad]"
    return f"{task.dim} numbers"


def _output_vector(name: str, value: ArrayLike, task: Task) -> FloatArray:
    try:
        return as_vector(name, value, task.dim)
    except ShapeError as exc:
        raise ShapeError(
            name, exc.shape, f"({task.dim},): {describe_output(task)}, the output of {task!r}"
        ) from None


def _elbow_guess(robot: Robot, elbow: str) -> FloatArray:
    """Inverse-kinematics guess for a branch ``"qI > 0"`` / ``"qI < 0"``: 0.5 rad on every
    joint, and +-1.5 rad on joint I (1-based)."""
    match = _ELBOW.match(elbow)
    if match is None or not 1 <= int(match.group(1)) <= robot.nv:
        raise InvalidInputError(
            f"elbow {elbow!r} in the data file of {robot.name!r}: expected 'qI > 0' or "
            f"'qI < 0' with I in 1..{robot.nv}"
        )
    angles = np.full(robot.nv, 0.5)
    angles[int(match.group(1)) - 1] = 1.5 if match.group(2) == ">" else -1.5
    return angles


def _on_branch(robot: Robot, q: FloatArray, elbow: str) -> bool:
    match = _ELBOW.match(elbow)
    assert match is not None  # checked by _elbow_guess
    angle = float(robot.angles_from_q(q)[int(match.group(1)) - 1])
    return angle > 0 if match.group(2) == ">" else angle < 0


def _data_task(robot: Robot, spec: dict[str, Any]) -> Task | None:
    kind = spec.get("task")
    if kind is None:
        return None
    if kind == "position":
        return PositionTask(robot, axes=str(spec.get("axes", "xyz")))
    if kind == "pose":
        return PoseTask(robot, orientation=str(spec.get("orientation", "rpy")))
    raise ChoiceError(f"task in the data file of {robot.name!r}", kind, ["pose", "position"])


def _gain(name: str, value: ArrayLike, size: int) -> FloatArray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 1 and arr.shape[0] == 1:
        arr = arr.reshape(())
    return gain_matrix(name, arr, size)


def build_scenario(
    robot: Robot,
    *,
    target: ArrayLike | None = None,
    start: ArrayLike | None = None,
    q0: ArrayLike | None = None,
    plant: str | None = None,
    kp: ArrayLike | None = None,
    kv: ArrayLike | None = None,
    k0: ArrayLike | None = None,
    dt: float | None = None,
    duration: float | None = None,
) -> Scenario:
    """The scenario of ``robot``: its data file's values, defaults, then these overrides.

    Args:
        robot: the arm; ``robot.info`` is its data file (empty for unbundled arms).
        target: target output y_d (default: the data file's, else
            :func:`~opfric.experiments.defaults.default_target`).
        start: start given as an output y(0), solved by inverse kinematics (on the data
            file's elbow branch if it names one).
        q0: start given as joint angles [rad], one per joint (not with ``start``).
        plant: the plant's friction, one of :data:`PLANT_FRICTIONS` (default: the data
            file's model, else Dahl).
        kp: gain Kp [1/s^2]: a scalar, a diagonal or a matrix.
        kv: gain Kv [1/s]: a scalar, a diagonal or a matrix.
        k0: diagonal of the observer gain [s], a scalar or one per joint.
        dt: sampling period [s].
        duration: simulated time [s].

    Raises:
        InvalidInputError: both ``start`` and ``q0``; a bad shape or value (the message
            names it); no default for this arm.
        InverseKinematicsError: the start or target cannot be reached.
        SingularityError: the start or target is singular.
    """
    if start is not None and q0 is not None:
        raise InvalidInputError("give the start either as an output (start) or as angles (q0)")
    info = robot.info
    exp: dict[str, Any] = dict(info.get("experiment", {}))
    fdata: dict[str, Any] = dict(info.get("friction", {}))
    defaulted: list[str] = []

    # task (its choice for 2-DOF arms may depend on the start given as angles)
    q_angles = None if q0 is None else robot.q_from_angles(as_vector("q0", q0, robot.nv))
    task = _data_task(robot, dict(info.get("robot", {})))
    if task is None:
        task = defaults.default_task(robot, q=q_angles)
        defaulted.append(f"task {task!r}")

    # start
    elbow = str(exp["elbow"]) if "elbow" in exp else None
    if q_angles is not None:
        q_start = q_angles
    else:
        y_start = start if start is not None else exp.get("start")
        if y_start is None:
            q_start = defaults.default_start(robot, task)
            defaulted.append(f"start angles {np.round(robot.angles_from_q(q_start), 4).tolist()}")
        else:
            y0 = _output_vector("start", y_start, task)
            guess = _elbow_guess(robot, elbow) if elbow else defaults.default_start(robot, task)
            q_start = task.inverse_kinematics(y0, robot.q_from_angles(guess) if elbow else guess)
            if elbow and not _on_branch(robot, q_start, elbow):
                raise InvalidInputError(
                    f"the start {y0.tolist()} was solved off the branch {elbow!r}: "
                    f"q = {q_start.tolist()}"
                )
    task.check(q_start)

    # target
    if target is not None:
        y_d = _output_vector("target", target, task)
    elif "target" in exp:
        y_d = _output_vector("target", exp["target"], task)
    else:
        y_d = defaults.default_target(robot, task, q_start)
        defaulted.append(f"target {np.round(y_d, 4).tolist()}")
    task.inverse_kinematics(y_d, q_start)  # unreachable or singular targets fail here

    # friction: the controllers' knowledge, and the plant
    if {"sigma0", "fc", "fv"} <= fdata.keys():
        friction = DahlFriction(sigma0=fdata["sigma0"], fc=fdata["fc"], fv=fdata["fv"])
        if friction.n_joints != robot.nv:
            raise ShapeError(
                f"friction data of {robot.name!r}", (friction.n_joints,), f"({robot.nv},)"
            )
    else:
        friction = defaults.default_friction(robot)
        defaulted.append(
            f"Dahl friction fc = {np.round(friction.fc, 3).tolist()} N m "
            f"({defaults.COULOMB_FRACTION:.0%} of the effort limit), presliding "
            f"{defaults.PRESLIDING_LENGTH * 1e3:g} mrad, fv = {defaults.VISCOUS_PER_COULOMB:g} fc"
        )
    plant_name = plant if plant is not None else str(fdata.get("model", "dahl"))
    plant_model: FrictionModel
    if plant_name == "dahl":
        plant_model = friction
    elif plant_name == "lugre":
        plant_model = defaults.lugre_from_dahl(friction)
    elif plant_name == "viscous-coulomb":
        plant_model = ViscousCoulombFriction(friction.fv, friction.fc)
    else:
        raise ChoiceError("plant friction", plant_name, PLANT_FRICTIONS)

    # gains, timing, sensor
    n = task.dim
    if kp is None and "kp" not in exp:
        defaulted.append(f"Kp = {defaults.KP:g}")
    if kv is None and "kv" not in exp:
        defaulted.append(f"Kv = {defaults.KV:g}")
    kp_m = _gain("kp", kp if kp is not None else exp.get("kp", defaults.KP), n)
    kv_m = _gain("kv", kv if kv is not None else exp.get("kv", defaults.KV), n)
    if k0 is not None:
        k0_v = positive_per_joint("k0", np.asarray(k0, dtype=float).squeeze(), robot.nv)
    elif "k0" in exp:
        k0_v = positive_per_joint("k0", exp["k0"], robot.nv)
    else:
        k0_v = defaults.default_observer_gains(robot, q_start, friction)
        defaulted.append(f"K0 for an observer rate of {defaults.OBSERVER_RATE:g}/s")
    control: dict[str, Any] = dict(info.get("control", {}))
    dt_s = positive_scalar("dt", dt if dt is not None else control.get("dt", defaults.DT))
    dur = positive_scalar(
        "duration", duration if duration is not None else exp.get("duration", defaults.DURATION)
    )
    counts = positive_scalar(
        "counts_per_rev",
        dict(info.get("sensor", {})).get("counts_per_rev", defaults.COUNTS_PER_REV),
    )
    return Scenario(
        robot=robot,
        task=task,
        q0=q_start,
        target=y_d,
        friction=friction,
        plant=plant_model,
        plant_name=plant_name,
        kp=kp_m,
        kv=kv_m,
        k0=k0_v,
        dt=dt_s,
        duration=dur,
        counts_per_rev=counts,
        defaulted=tuple(defaulted),
    )
