"""``design_controller``: gains that come from the arm, its friction and the sample period.

The rules are those of :mod:`opfric.design.gains` (their reasons and formulas:
docs/theory.md, 'Design'), applied over the sampled workspace of
:mod:`opfric.design.workspace`.
The result, a :class:`Design`, carries the gains, what they achieve, the discrete margins
and the stability certificate over the sampled configurations (whatever the certificate
says: it may not hold), which constraint decided each number, a text :meth:`~Design.report`
and the controller itself (:meth:`~Design.controller`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from .._validation import FloatArray, positive_scalar
from ..control import (
    Certificate,
    DiscreteMargins,
    ResolvedAccelerationController,
    certificate,
    discrete_margins,
)
from ..control.redundancy import Posture, default_posture
from ..control.registry import build_compensation
from ..exceptions import DesignError, SamplePeriodError, ShapeError, WrongTypeError
from ..friction import FrictionModel
from ..robot import Robot
from ..tasks import Task
from . import gains as rules
from .gains_file import save_gains
from .workspace import Workspace, sample_workspace

__all__ = ["Design", "default_design", "design_controller"]


def _fmt(values: FloatArray, spec: str = ".4g") -> str:
    return "[" + ", ".join(format(float(v), spec) for v in values) + "]"


def certificate_holds(cert: Certificate) -> bool:
    """Whether the certificate holds (:attr:`~opfric.control.Certificate.holds`: an alpha
    meets both bounds and the discrete margins are within their limits)."""
    return cert.holds


@dataclass(frozen=True)
class Design:
    """Gains designed for a task, a friction model and a sample period.

    Attributes:
        task: the task the gains are for.
        friction: the controller's friction model (the design's).
        dt: the sample period [s].
        kp: the diagonal of Kp [1/s^2], one per output component, shape (dim,).
        kv: the diagonal of Kv [1/s], shape (dim,).
        k0: the diagonal of the observer gain K0 [s] (``zhat = x - K0 qd`` of (9)), (nv,).
        bandwidth: the closed-loop bandwidth w [rad/s] (``Kp = w^2``, ``Kv = 2 zeta w``).
        damping: the damping ratio zeta of the task error.
        move: the task-space move the effort rule covers [m].
        observer_rate: the slowest observer error decay ``K0_i (M^-1)_ii sigma0_i`` over
            joints and sampled configurations [1/s].
        joint_rates: that decay per joint at its slowest sampled configuration [1/s], (nv,).
        rest_rate: the slowest mode of the observer error at rest over the sampled
            configurations, ``lambda_min(K0 M^-1 Sigma0)`` [1/s] (at most
            ``observer_rate``; the inertia couples the joints).
        effort_bandwidth: the largest bandwidth the effort rule allows [rad/s].
        sample_rate_bandwidth: the largest bandwidth the sample-rate rule allows [rad/s].
        presliding_modes: the largest presliding mode per joint over the sampled
            configurations [rad/s], shape (nv,).
        tolerance: ``K0_i Kv`` per joint, shape (nv,): by this fraction the plant's Coulomb
            level may fall below the model's before the observer's over-compensation
            outruns the loop's damping (:func:`~opfric.design.gains.check_tolerance`).
        margins: the discrete margins of :func:`~opfric.control.discrete_margins`, their
            largest value per joint over the sampled configurations.
        certificate: the certificate of :func:`~opfric.control.certificate` at the
            sampled configuration where it is weakest (the smallest ``alpha_max``).
        certificate_sample: the index of that configuration in ``workspace``.
        certificate_holds: at how many sampled configurations the certificate holds.
        c2: the smallest proven observer rate ``c2`` of the certificate over the sampled
            configurations [1/s] (a worst-case bound, below ``observer_rate``).
        decided_by: the constraint behind each number (``"bandwidth"``, ``"kp"``,
            ``"kv"``, ``"k0"``).
        workspace: the sampled configurations.
    """

    task: Task
    friction: FrictionModel
    dt: float
    kp: FloatArray
    kv: FloatArray
    k0: FloatArray
    bandwidth: float
    damping: float
    move: float
    observer_rate: float
    joint_rates: FloatArray
    rest_rate: float
    effort_bandwidth: float
    sample_rate_bandwidth: float
    presliding_modes: FloatArray
    tolerance: FloatArray
    margins: DiscreteMargins
    certificate: Certificate
    certificate_sample: int
    certificate_holds: int
    c2: float
    decided_by: Mapping[str, str]
    workspace: Workspace = field(repr=False)

    @property
    def robot(self) -> Robot:
        """The arm."""
        return self.task.robot

    def controller(
        self,
        compensation: str = "dahl",
        *,
        backend: str = "auto",
        check_margins: bool = True,
        posture: Posture | None = None,
    ) -> ResolvedAccelerationController:
        """The resolved-acceleration controller (7) with these gains and the compensation
        ``compensation`` of :mod:`opfric.control.registry` built from the design's friction
        (observers with ``k0``), and ``posture`` (a redundant arm needs one). Set its
        target before running it.

        Raises:
            ChoiceError: ``compensation`` is not a registry name.
        """
        comp = build_compensation(compensation, self.friction, k0=self.k0)
        return ResolvedAccelerationController(
            self.task,
            kp=self.kp,
            kv=self.kv,
            compensation=comp,
            dt=self.dt,
            backend=backend,
            check_margins=check_margins,
            posture=posture,
        )

    def save(self, path: str | Path) -> Path:
        """Write the gains file of this design (:func:`~opfric.design.gains_file.save_gains`),
        atomically; read it back with :func:`~opfric.design.gains_file.load_gains`."""
        return save_gains(self, path)

    def as_dict(self) -> dict[str, Any]:
        """The design as plain data (lists, floats, strings), for JSON and gains files.

        A bound that does not exist is ``inf`` (``alpha_max`` of a redundant task,
        ``effort_bandwidth`` of an arm without effort limits): gains files keep it (TOML
        has ``inf``), ``opfric design --json`` writes it as ``null``
        (:func:`opfric._json.json_text`).
        """
        robot = self.robot
        cert = self.certificate
        return {
            "robot": robot.name,
            "task": repr(self.task),
            "joints": robot.joint_names,
            "dt": self.dt,
            "kp": self.kp.tolist(),
            "kv": self.kv.tolist(),
            "k0": self.k0.tolist(),
            "bandwidth": self.bandwidth,
            "damping": self.damping,
            "move": self.move,
            "reach": self.workspace.reach,
            "observer_rate": self.observer_rate,
            "joint_rates": self.joint_rates.tolist(),
            "rest_rate": self.rest_rate,
            "effort_bandwidth": self.effort_bandwidth,
            "sample_rate_bandwidth": self.sample_rate_bandwidth,
            "tolerance": self.tolerance.tolist(),
            "observer_gain_per_sample": self.margins.observer_gain_per_sample.tolist(),
            "presliding_mode_per_sample": self.margins.presliding_mode_per_sample.tolist(),
            "certificate": {
                "holds_at": self.certificate_holds,
                "of": self.workspace.size,
                "weakest_sample": self.certificate_sample,
                "alpha_min": cert.alpha_min,
                "alpha_max": cert.alpha_max,
                "c2": self.c2,
            },
            "samples": {
                "drawn": self.workspace.drawn,
                "regular": self.workspace.size,
                "seed": self.workspace.seed,
                "max_condition": self.workspace.max_condition,
            },
            "decided_by": dict(self.decided_by),
        }

    def report(self) -> str:
        """The design in words: each number, what decided it, and what it achieves."""
        robot, ws, cert = self.robot, self.workspace, self.certificate
        names = robot.joint_names
        slow = int(np.argmin(self.joint_rates))
        holds = certificate_holds(cert)
        verdict = (
            f"holds at all {ws.size} sampled configurations"
            if self.certificate_holds == ws.size
            else f"holds at {self.certificate_holds} of {ws.size} sampled configurations"
        )
        weakest = (
            f"weakest at sampled configuration {self.certificate_sample}: alpha_min = "
            f"{cert.alpha_min:.3g} {'<' if holds else '>='} alpha_max = {cert.alpha_max:.3g}"
            + ("" if holds else ": no alpha meets both bounds there")
        )
        lines = [
            f"Design for {robot.name!r}: {self.task!r}, {type(self.friction).__name__}, "
            f"dt = {self.dt:.4g} s",
            f"  workspace      {ws.drawn} configurations drawn within the joint limits (seed "
            f"{ws.seed}), {ws.size} regular (condition number < {ws.max_condition:g}); "
            f"reach {ws.reach:.3f} m",
            f"  move           {self.move:.4g} m in any direction (a rotation counts as its arc "
            "at the reach)",
            f"  bandwidth      {self.bandwidth:.4g} rad/s, decided by "
            f"{self.decided_by['bandwidth']}",
            f"                 (effort allows {self.effort_bandwidth:.4g} rad/s, sample rate "
            f"{self.sample_rate_bandwidth:.4g} rad/s)",
            f"  Kp             {_fmt(self.kp)} 1/s^2 ({self.decided_by['kp']})",
            f"  Kv             {_fmt(self.kv)} 1/s ({self.decided_by['kv']})",
            f"  K0             {_fmt(self.k0)} s",
            f"                 decided by {self.decided_by['k0']}",
            f"  observer rate  {self.observer_rate:.4g}/s at least per joint (joint "
            f"{names[slow]!r} at its slowest sampled configuration); per joint "
            f"{_fmt(self.joint_rates)}/s; slowest coupled mode at rest {self.rest_rate:.4g}/s",
            f"  tolerance      K0 Kv = {_fmt(self.tolerance, '.3g')}: the plant's Coulomb level "
            f"may be up to {float(self.tolerance.min()):.0%} below the model's",
            f"  margins        observer correction per sample at most "
            f"{_fmt(self.margins.observer_gain_per_sample, '.3g')}; presliding mode "
            f"{_fmt(self.margins.presliding_mode_per_sample, '.3g')} rad per sample",
            f"  certificate    {verdict}; {weakest}; proven observer rate c2 >= {self.c2:.3g}/s",
        ]
        if self.margins.warnings:
            lines.append("  warnings       " + "; ".join(self.margins.warnings))
        return "\n".join(lines)


def _optional_positive(name: str, value: float | None) -> float | None:
    return None if value is None else positive_scalar(name, value)


def _sampled_checks(
    design_ctrl: ResolvedAccelerationController, ws: Workspace
) -> tuple[DiscreteMargins, Certificate, int, int, float]:
    """The margins (largest per joint) and the certificate over the sampled configurations."""
    gains, modes = [], []
    messages: list[str] = []
    certs: list[Certificate] = []
    for q in ws.configurations:
        m = discrete_margins(design_ctrl, q)
        assert m is not None  # the Dahl observer has margins
        gains.append(m.observer_gain_per_sample)
        modes.append(m.presliding_mode_per_sample)
        messages.extend(w for w in m.warnings if w not in messages)
        certs.append(certificate(design_ctrl, q))
    margins = DiscreteMargins(np.max(gains, axis=0), np.max(modes, axis=0), messages)
    weakest = int(np.argmin([c.alpha_max for c in certs]))
    holds = sum(certificate_holds(c) for c in certs)
    c2 = min(c.c2 for c in certs)
    return margins, certs[weakest], weakest, holds, c2


def _checking_posture(task: Task, ws: Workspace) -> Posture | None:
    """A redundant arm's law needs a posture to be built; the margins and the certificate
    the design reads do not depend on it (the default posture at the first sample)."""
    if task.dim == task.robot.nv:
        return None
    return default_posture(task.robot, ws.configurations[0])


def design_controller(
    task: Task,
    friction: FrictionModel,
    *,
    dt: float = 1e-3,
    move: float | None = None,
    bandwidth: float | None = None,
    damping: float = 1.0,
    observer_rate: float | None = None,
) -> Design:
    """Gains for ``task`` on its arm with ``friction``, sampled every ``dt``.

    The bandwidth is the largest that keeps a step of ``move`` inside the effort limits at
    every sampled configuration and that the sample rate can follow (or ``bandwidth`` if
    given, checked against both); ``Kp = w^2``, ``Kv = 2 damping w``. ``K0`` is the
    fastest observer the discrete margins allow, or the one giving ``observer_rate`` at
    every sampled configuration. The rules: :mod:`opfric.design.gains` and
    docs/theory.md, 'Design'.

    Args:
        task: the output y = h(q) (a :class:`~opfric.PositionTask` or
            :class:`~opfric.PoseTask`).
        friction: the controller's friction model, :class:`~opfric.DahlFriction` (or
            :class:`~opfric.LuGreFriction`), one entry per joint.
        dt: sample period [s].
        move: the largest expected task error [m] (a rotation counts as its arc at the
            reach); default :data:`~opfric.design.gains.MOVE_FRACTION` of the arm's reach.
        bandwidth: the closed-loop bandwidth [rad/s], instead of the largest allowed.
        damping: the damping ratio of the task error (1: critically damped).
        observer_rate: the observer error decay [1/s] asked at every sampled
            configuration, instead of the fastest allowed.

    Raises:
        WrongTypeError: ``task`` is not a Task, or ``friction`` is not a Dahl/LuGre model.
        ShapeError: ``friction`` has another number of joints than the arm.
        GainError: ``dt``, ``move``, ``bandwidth``, ``damping`` or ``observer_rate`` is not
            a positive finite number.
        DesignError: a move larger than the workspace, a ``bandwidth`` past what the
            effort limits or the sample rate allow, an arm that cannot hold itself.
        SamplePeriodError: ``dt`` too long for the presliding mode or ``observer_rate``
            (the message names the ``dt`` that would work).
    """
    if not isinstance(task, Task):
        raise WrongTypeError("task", task, "Task (PositionTask, PoseTask)")
    if not isinstance(friction, FrictionModel):
        raise WrongTypeError("friction", friction, "DahlFriction")
    levels = rules.friction_levels(friction)
    robot = task.robot
    if friction.n_joints != robot.nv:
        raise ShapeError(
            f"friction {friction!r}", (friction.n_joints,), f"parameters for {robot.nv} joints"
        )
    dt = positive_scalar("dt", dt)
    damping = positive_scalar("damping", damping)
    move = _optional_positive("move", move)
    bandwidth = _optional_positive("bandwidth", bandwidth)
    observer_rate = _optional_positive("observer_rate", observer_rate)

    ws = sample_workspace(task)
    if move is None:
        move = rules.MOVE_FRACTION * ws.reach
        move_note = f"{rules.MOVE_FRACTION:.0%} of the reach {ws.reach:.3g} m"
    else:
        move_note = "the move asked"
        if move > 2.0 * ws.reach:
            raise DesignError(
                f"move = {move:.4g} m is more than the arm can make: its reach is "
                f"{ws.reach:.3g} m, so no two poses are more than {2 * ws.reach:.3g} m apart; "
                f"give a move of at most {2 * ws.reach:.3g} m"
            )
    effort = rules.EffortModel(ws, levels)
    by_effort = effort.bandwidth(move)
    if bandwidth is not None and bandwidth > by_effort.value:
        raise DesignError(
            f"bandwidth = {bandwidth:.4g} rad/s exceeds {by_effort.reason}: the largest for "
            f"this move is {by_effort.value:.4g} rad/s, or give a move of at most "
            f"{effort.largest_move(bandwidth):.3g} m at this bandwidth"
        )
    limits = rules.period_limits(
        ws,
        levels,
        damping=damping,
        bandwidth=by_effort.value if bandwidth is None else bandwidth,
        bandwidth_asked=bandwidth is not None,
        observer_rate=observer_rate,
    )
    too_short = [b.reason for b in limits if dt > b.value]
    if too_short:
        raise SamplePeriodError(dt, min(b.value for b in limits), "; ".join(too_short))
    by_rate = rules.sample_rate_bandwidth(dt, damping)
    if bandwidth is None:
        chosen = by_effort if by_effort.value <= by_rate.value else by_rate
        w, w_reason = chosen.value, f"{chosen.reason} ({move_note})"
    else:
        w, w_reason = bandwidth, "the bandwidth asked"
    observer = rules.observer_gains(ws, levels, dt, rate=observer_rate)
    n = task.dim
    kp = np.full(n, w * w)
    kv = np.full(n, 2.0 * damping * w)
    tolerance = rules.check_tolerance(ws, observer, kv=float(kv[0]))
    checker = ResolvedAccelerationController(
        task,
        kp=kp,
        kv=kv,
        compensation=build_compensation("dahl", friction, k0=observer.k0),
        dt=dt,
        backend="numpy",
        check_margins=False,
        posture=_checking_posture(task, ws),
    )
    margins, cert, weakest, holds, c2 = _sampled_checks(checker, ws)
    decided_by = {
        "bandwidth": w_reason,
        "kp": f"w^2 at the bandwidth w = {w:.4g} rad/s",
        "kv": f"2 zeta w: damping zeta = {damping:g} at the bandwidth",
        "k0": observer.decided_by,
    }
    return Design(
        task=task,
        friction=friction,
        dt=dt,
        kp=kp,
        kv=kv,
        k0=observer.k0,
        bandwidth=w,
        damping=damping,
        move=move,
        observer_rate=observer.rate,
        joint_rates=observer.joint_rates,
        rest_rate=rules.rest_rate(ws, levels, observer.k0),
        effort_bandwidth=by_effort.value,
        sample_rate_bandwidth=by_rate.value,
        presliding_modes=rules.presliding_modes(ws, levels),
        tolerance=tolerance,
        margins=margins,
        certificate=cert,
        certificate_sample=weakest,
        certificate_holds=holds,
        c2=c2,
        decided_by=MappingProxyType(decided_by),
        workspace=ws,
    )


def _round_down(dt: float) -> float:
    """``dt`` rounded down to two significant digits (4.376e-4 -> 4.3e-4)."""
    scale = 10.0 ** (math.floor(math.log10(dt)) - 1)
    return float(f"{math.floor(dt / scale * (1 + 1e-12)) * scale:.2g}")


def default_design(robot: Robot, task: Task, friction: FrictionModel, *, dt: float) -> Design:
    """The design an arm without a data file runs with (its scenario's defaults).

    :func:`design_controller` at ``dt`` with the default move and observer; if ``dt`` is
    too long for the arm (its presliding modes, or the friction tolerance), at the period
    the error names, rounded down to two significant digits, and ``decided_by["dt"]`` says
    so: run the loop at the design's ``dt``.

    Raises:
        WrongTypeError: ``robot`` is not a :class:`~opfric.Robot`.
        DesignError: ``task`` is not a task of ``robot``; as :func:`design_controller`.
    """
    if not isinstance(robot, Robot):
        raise WrongTypeError("robot", robot, "Robot (from opfric.load_robot)")
    if not isinstance(task, Task):
        raise WrongTypeError("task", task, "Task (PositionTask, PoseTask)")
    if task.robot is not robot:
        raise DesignError(f"the task {task!r} is not a task of robot {robot.name!r}")
    asked, reasons = dt, []
    for _ in range(4):  # each shorter period relaxes every rule that depends on dt
        try:
            design = design_controller(task, friction, dt=dt)
        except SamplePeriodError as exc:
            reasons.append(str(exc))
            dt = _round_down(exc.dt_ok)
            continue
        if reasons:
            note = f"{'; then '.join(reasons)} (dt = {asked:.3g} s was asked)"
            design = replace(design, decided_by=MappingProxyType({**design.decided_by, "dt": note}))
        return design
    raise DesignError(f"no sample period found for {robot.name!r}: {'; '.join(reasons)}")
