"""The designed friction experiment: a joint reference that excites what the fit needs.

Every joint moves at once (so gravity and the coupling of the arm are in the data, and
the rigid-body model must account for them), each on its own program of two phases:

1. **Velocity sweeps** at each speed ``s`` of :attr:`ExcitationDesign.speeds`: from
   rest at the centre angle, up to ``centre + d``, down to ``centre - d``, back to the
   centre and rest, at constant speed ``s`` between *smooth reversals*. The half-range is
   ``d = clip(s * leg_time, min_sweep, max_sweep)``. A reversal blends the velocity
   from ``v_a`` to ``v_b`` as ``v_a + (v_b - v_a) (1 - cos(pi tau)) / 2``,
   ``tau in [0, 1]``, over ``max(min_blend, pi |v_b - v_a| / (2 max_acceleration))``
   seconds (so the acceleration never exceeds ``max_acceleration``). Constant speeds
   give the static map (sliding friction at that speed); each reversal crosses the
   presliding range both ways, slowly for the slow speeds.
2. **Small oscillations** ``theta = c + A/2 (1 - cos(2 pi f t))`` of peak-to-peak
   amplitudes :attr:`ExcitationDesign.oscillations` (a ladder from inside the presliding
   range of a typical joint, fractions of a milliradian, to beyond it), ``cycles``
   periods each at ``oscillation_hz``: the presliding stiffness ``sigma0``.

Joint ``j`` takes the speeds in an order rotated by ``j`` and starts its sweeps
downward for odd ``j``, so that joints are not all slow (or fast) at once; programs
that end early rest at the centre. The reference starts and ends at rest at the centre.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_vector, positive_scalar
from ..control.joint_space import MAX_REFERENCE_SAMPLES, JointReference
from ..exceptions import InvalidInputError
from ..robot import Robot

__all__ = ["ExcitationDesign", "excitation_reference"]

_LIMIT_MARGIN = 0.05  # [rad] kept from each joint limit


@dataclass(frozen=True)
class ExcitationDesign:
    """The experiment's shape (see the module docstring); the defaults are documented
    choices for arms whose friction is unknown, not values tuned to a plant.

    Attributes:
        speeds: sweep speeds [rad/s]: the static map is measured at these.
        leg_time: time of a sweep leg at full speed, sets the half-range [s].
        min_sweep: smallest half-range [rad]: several presliding lengths, so that slow
            sweeps reach steady sliding.
        max_sweep: largest half-range [rad].
        max_acceleration: bound on the reference's acceleration in the blends [rad/s^2].
        min_blend: shortest blend (reversal, start, stop) [s].
        dwell: rest between two sweeps [s].
        oscillations: peak-to-peak amplitudes of the small oscillations [rad].
        oscillation_hz: their frequency [Hz].
        cycles: periods per amplitude.
    """

    speeds: tuple[float, ...] = (0.005, 0.02, 0.08, 0.3, 1.0)
    leg_time: float = 0.5
    min_sweep: float = 5e-3
    max_sweep: float = 0.4
    max_acceleration: float = 10.0
    min_blend: float = 0.1
    dwell: float = 0.3
    oscillations: tuple[float, ...] = (2.5e-4, 5e-4, 1e-3, 2e-3, 4e-3)
    oscillation_hz: float = 2.0
    cycles: int = 3

    def __post_init__(self) -> None:
        if not self.speeds or any(not (np.isfinite(s) and s > 0) for s in self.speeds):
            raise InvalidInputError(f"speeds must be positive numbers [rad/s]; got {self.speeds}")
        if any(not (np.isfinite(a) and a > 0) for a in self.oscillations):
            raise InvalidInputError(
                f"oscillations must be positive amplitudes [rad]; got {self.oscillations}"
            )
        for name in ("leg_time", "min_sweep", "max_sweep", "max_acceleration", "min_blend",
                     "oscillation_hz"):  # fmt: skip
            positive_scalar(name, getattr(self, name))
        if self.min_sweep > self.max_sweep:
            raise InvalidInputError(
                f"min_sweep = {self.min_sweep} exceeds max_sweep = {self.max_sweep}"
            )
        if not (np.isfinite(self.dwell) and self.dwell >= 0):
            raise InvalidInputError(f"dwell must be >= 0 [s]; got {self.dwell}")
        if isinstance(self.cycles, bool) or not isinstance(self.cycles, int) or self.cycles < 1:
            raise InvalidInputError(f"cycles must be a positive integer; got {self.cycles!r}")


# --- one joint's program as pieces of velocity ---------------------------------------
# A piece is (kind, duration, a, b): "blend" from rate a to rate b, "hold" at rate a, or
# "wave": A/2 (1 - cos(2 pi f t)) with A = a, f = b.


def _blend_time(design: ExcitationDesign, dv: float) -> float:
    return max(design.min_blend, np.pi * abs(dv) / (2.0 * design.max_acceleration))


def _sweep(
    design: ExcitationDesign, speed: float, sign: float
) -> list[tuple[str, float, float, float]]:
    """Centre -> centre + sign d -> centre - sign d -> centre, at ``speed`` [rad/s]."""
    s = sign * speed
    t_start = _blend_time(design, speed)  # 0 -> s, and s -> 0 at the end
    t_rev = _blend_time(design, 2 * speed)  # s -> -s
    d = float(np.clip(speed * design.leg_time, design.min_sweep, design.max_sweep))
    # displacements: start blend s t_start / 2, half a reversal s t_rev / pi
    edge = speed * (t_start / 2 + t_rev / np.pi)
    if edge > 0.9 * d:  # the blends alone would overshoot the half-range: lengthen it
        d = edge / 0.9
    p_out = (d - edge) / speed  # hold times of the outer legs [s]
    p_mid = (2 * d - 2 * speed * t_rev / np.pi) / speed
    return [
        ("blend", t_start, 0.0, s),
        ("hold", p_out, s, s),
        ("blend", t_rev, s, -s),
        ("hold", p_mid, -s, -s),
        ("blend", t_rev, -s, s),
        ("hold", p_out, s, s),
        ("blend", t_start, s, 0.0),
        ("hold", design.dwell, 0.0, 0.0),
    ]


def _program(design: ExcitationDesign, joint: int) -> list[tuple[str, float, float, float]]:
    k = joint % len(design.speeds)
    speeds = design.speeds[k:] + design.speeds[:k]
    sign = -1.0 if joint % 2 else 1.0
    pieces: list[tuple[str, float, float, float]] = []
    for s in speeds:
        pieces += _sweep(design, s, sign)
    period = 1.0 / design.oscillation_hz
    for amplitude in design.oscillations:
        pieces.append(("wave", design.cycles * period, amplitude, design.oscillation_hz))
        pieces.append(("hold", design.dwell, 0.0, 0.0))
    return pieces


def _evaluate(
    pieces: Sequence[tuple[str, float, float, float]], t: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Displacement from the centre, rate and acceleration of a program at times ``t``."""
    x, v, a = np.zeros_like(t), np.zeros_like(t), np.zeros_like(t)
    t0, x0 = 0.0, 0.0
    for kind, duration, pa, pb in pieces:
        inside = (t >= t0) & (t < t0 + duration)
        s = t[inside] - t0
        if kind == "blend":
            tau = s / duration
            dv = pb - pa
            v[inside] = pa + dv * (1 - np.cos(np.pi * tau)) / 2
            a[inside] = dv * np.pi / (2 * duration) * np.sin(np.pi * tau)
            x[inside] = x0 + pa * s + dv * duration * (tau - np.sin(np.pi * tau) / np.pi) / 2
            x0 += (pa + pb) / 2 * duration
        elif kind == "hold":
            v[inside] = pa
            x[inside] = x0 + pa * s
            x0 += pa * duration
        else:  # wave, back at x0 at the end
            w = 2 * np.pi * pb
            x[inside] = x0 + pa / 2 * (1 - np.cos(w * s))
            v[inside] = pa / 2 * w * np.sin(w * s)
            a[inside] = pa / 2 * w * w * np.cos(w * s)
        t0 += duration
    after = t >= t0
    x[after] = x0
    return x, v, a


def program_duration(design: ExcitationDesign, joint: int) -> float:
    """Length of joint ``joint``'s program [s]."""
    return float(sum(p[1] for p in _program(design, joint)))


def excitation_reference(
    robot: Robot,
    design: ExcitationDesign | None = None,
    *,
    centre: ArrayLike | None = None,
    dt: float = 1e-3,
) -> JointReference:
    """The joint reference of the experiment (module docstring), sampled every ``dt``.

    Args:
        robot: the arm.
        design: the experiment's shape (default :class:`ExcitationDesign`).
        centre: the joint angles [rad] the programs move around (default: zero).
        dt: sample period of the reference [s] (the controller's).

    Raises:
        InvalidInputError: a joint's range would leave its limits: give another centre
            or a smaller ``max_sweep``; the experiment would take more than
            :data:`~opfric.control.joint_space.MAX_REFERENCE_SAMPLES` samples (speeds or
            amplitudes far outside the defaults).
    """
    design = design if design is not None else ExcitationDesign()
    dt = positive_scalar("dt", dt)
    c = np.zeros(robot.nv) if centre is None else as_vector("centre", centre, robot.nv)
    programs = [_program(design, j) for j in range(robot.nv)]
    duration = max(sum(p[1] for p in prog) for prog in programs) + design.dwell
    if not duration / dt < MAX_REFERENCE_SAMPLES:
        raise InvalidInputError(
            f"the excitation {design} lasts {duration:.3g} s: more than the "
            f"{MAX_REFERENCE_SAMPLES} samples of dt = {dt:g} s a joint reference may hold; "
            "give speeds, amplitudes and times near the defaults of ExcitationDesign()"
        )
    t: FloatArray = np.arange(int(np.ceil(duration / dt)) + 1, dtype=float) * dt
    angles = np.empty((t.shape[0], robot.nv))
    rates = np.empty_like(angles)
    accelerations = np.empty_like(angles)
    lower, upper = robot.position_limits
    for j, prog in enumerate(programs):
        x, v, a = _evaluate(prog, t)
        angles[:, j] = c[j] + x
        rates[:, j], accelerations[:, j] = v, a
        joint = robot.model.joints[j + 1]
        if joint.nq == 1 and lower[joint.idx_q] < upper[joint.idx_q]:
            lo, hi = lower[joint.idx_q] + _LIMIT_MARGIN, upper[joint.idx_q] - _LIMIT_MARGIN
            if angles[:, j].min() < lo or angles[:, j].max() > hi:
                raise InvalidInputError(
                    f"the excitation of joint {robot.joint_names[j]!r} spans "
                    f"[{angles[:, j].min():.3f}, {angles[:, j].max():.3f}] rad, outside its "
                    f"limits [{lo:.3f}, {hi:.3f}] (less {_LIMIT_MARGIN} rad): choose another "
                    "centre or a smaller max_sweep"
                )
    return JointReference(t, angles, rates, accelerations, joint_names=robot.joint_names)
