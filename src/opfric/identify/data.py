"""From a log to the measured friction torque: alignment, smoothing, the rigid-body part.

:func:`prepare` checks that each joint moved enough for a fit, aligns the torque with
the angles, smooths and differentiates (:mod:`opfric.identify.differentiate`), removes
the rigid-body part (:mod:`opfric.identify.rigid_body`) and finds the *rests*: where a
joint stays within :data:`REST_BAND_COUNTS` encoder steps for :data:`REST_TIME`, a drive
dithers below the encoder's resolution and moves the bristles where the encoder cannot
see, so the friction state with which motion resumes is a free parameter of the fit
(an *episode* starts there).

Torque timing. ``"held"`` (default): row ``k``'s torque is the one applied from ``t_k``
until the next sample, the zero-order hold of a digital controller (opfric's own logs,
and most logs of commanded torque). ``"sampled"``: the torque was measured at ``t_k``
(a torque sensor). The two see the sampling's hat differently
(:mod:`opfric.identify.differentiate`); taking held torques as sampled shifts them by
half a sample.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import maximum_filter1d, minimum_filter1d

from .._validation import FloatArray
from ..exceptions import ChoiceError, FrictionLogError
from ..robot import Robot
from .differentiate import (
    HELD,
    MAX_WINDOW,
    MIN_WINDOW,
    SAMPLED,
    SmoothingFilter,
    choose_window,
    noise_level,
    resolution,
)
from .log import FrictionLog
from .rigid_body import inverse_dynamics

__all__ = ["REST_BAND_COUNTS", "REST_TIME", "TORQUE_TIMINGS", "FrictionData", "prepare", "rests"]

TORQUE_TIMINGS = ("held", "sampled")
#: a rest: the angle stays within this many encoder steps ...
REST_BAND_COUNTS = 2.5
#: ... for at least this long [s]
REST_TIME = 0.05
#: a joint "moves" when its angle spans more than this many steps (and 1e-4 rad)
_MIN_TRAVEL_COUNTS = 50
_MIN_TRAVEL = 1e-4  # [rad]
#: the fit compares samples ``window // DECIMATION`` apart
DECIMATION = 5


@dataclass(frozen=True)
class FrictionData:
    """The measured friction of a log, per joint, in the robot's joint order.

    Attributes:
        joint_names: the joints (the robot's order).
        t: sample times [s], uniform, shape (N,).
        angles: measured joint angles [rad] (continuous joints unwrapped), (N, n).
        rates: smoothed joint rates [rad/s] (the local cubic's slope), (N, n).
        viscous: the rates through the filter, the regressor of viscous friction
            [rad/s], (N, n).
        friction: measured friction torque through the filter [N m], (N, n).
        used: samples the fit uses (the filter's edges left out), (N,) bool.
        index: the samples the fit compares: every :data:`DECIMATION`-th of a window
            among ``used`` (the filtered signals hold nothing faster), (M,).
        filter: the smoothing filter.
        step: encoder step per joint [rad] (0 if the angles are not quantised), (n,).
        sigma_q: angle noise per joint [rad], (n,).
        sigma_tau: noise of the logged torque per joint [N m], (n,).
        noise_floor: the noise expected in ``friction`` from ``sigma_q`` and
            ``sigma_tau`` through the filter [N m], (n,).
        episodes: per joint, the samples where motion resumes after a rest.
        at_rest: where each joint rests, (N, n) bool.
        source: the log's name, for messages.
    """

    joint_names: list[str]
    t: FloatArray
    angles: FloatArray
    rates: FloatArray
    viscous: FloatArray
    friction: FloatArray
    used: np.ndarray
    index: np.ndarray
    filter: SmoothingFilter
    step: FloatArray
    sigma_q: FloatArray
    sigma_tau: FloatArray
    noise_floor: FloatArray
    episodes: list[np.ndarray]
    at_rest: np.ndarray
    source: str

    @property
    def period(self) -> float:
        """The sample period [s]."""
        return self.filter.period


def _unwrap_continuous(robot: Robot, angles: FloatArray) -> FloatArray:
    out = angles.copy()
    model = robot.model
    for i in range(1, model.njoints):
        if model.joints[i].nq == 2:
            j = model.joints[i].idx_v
            out[:, j] = np.unwrap(out[:, j])
    return out


def _check_motion(name: str, x: FloatArray, rate: FloatArray, step: float, source: str) -> None:
    span = float(x.max() - x.min())
    travel = max(_MIN_TRAVEL_COUNTS * step, _MIN_TRAVEL)
    if span < travel:
        raise FrictionLogError(
            source,
            f"joint {name!r} never moves (its angle spans {span:.3g} rad): the fit needs "
            "each joint to slide both ways over a range of speeds",
        )
    up = float(np.clip(np.diff(x), 0, None).sum())
    down = float(np.clip(-np.diff(x), 0, None).sum())
    if min(up, down) < travel or rate.max() <= 0 or rate.min() >= 0:
        way = "up" if up > down else "down"
        raise FrictionLogError(
            source,
            f"joint {name!r} never reverses (it moves only {way}: {max(up, down):.3g} rad "
            f"against {min(up, down):.3g} rad): the fit needs motion both ways, with "
            "reversals, to separate Coulomb friction from the bristles' presliding",
        )


def rests(x: FloatArray, band: float, samples: int) -> np.ndarray:
    """Where ``x`` stays within ``band`` for at least ``samples`` samples, (N,) bool."""
    n = x.shape[0]
    still = np.zeros(n, dtype=bool)
    if samples < 2 or n <= samples:
        return still
    origin = -(samples // 2)  # the window [k, k + samples)
    span = maximum_filter1d(x, samples, origin=origin) - minimum_filter1d(x, samples, origin=origin)
    starts = np.zeros(n + 1)
    starts[: n - samples + 1] = span[: n - samples + 1] <= band
    covered = np.convolve(starts[:n], np.ones(samples))[:n]  # windows covering each sample
    still[:] = covered > 0.5
    return still


def prepare(
    robot: Robot,
    log: FrictionLog,
    *,
    torque_timing: str = "held",
    window: int | None = None,
) -> FrictionData:
    """The measured friction of ``log`` on ``robot`` (module docstring).

    Args:
        robot: the arm whose URDF gives the rigid-body part.
        log: the log (its joints may be a superset of the robot's).
        torque_timing: ``"held"`` or ``"sampled"`` (module docstring).
        window: the smoothing window [samples, odd]; default :func:`choose_window`.

    Raises:
        FrictionLogError: a joint of the robot is missing, never moves or never reverses;
            the log is too short for the filter.
        ChoiceError: unknown ``torque_timing``.
    """
    if not isinstance(torque_timing, str) or torque_timing not in TORQUE_TIMINGS:
        raise ChoiceError("torque timing", torque_timing, TORQUE_TIMINGS)
    cols = log.columns(robot.joint_names)
    uniform = log.uniform()
    t = uniform.t
    angles = _unwrap_continuous(robot, uniform.q[:, cols])
    tau = uniform.tau[:, cols]
    hat = HELD if torque_timing == "held" else SAMPLED
    n_samples = t.shape[0]
    period = uniform.period
    longest = min(MAX_WINDOW, (n_samples // 10) | 1)
    if longest < MIN_WINDOW:
        raise FrictionLogError(
            log.source, f"{n_samples} samples are too few: the fit needs at least "
            f"{10 * MIN_WINDOW}, and thousands to be accurate"
        )  # fmt: skip
    step = np.array([resolution(angles[:, j]) for j in range(robot.nv)])
    sigma_q = np.maximum(step / np.sqrt(12.0), noise_level(angles))
    sigma_tau = noise_level(tau)
    mass = robot.mass_matrix(robot.q_from_angles(np.median(angles, axis=0)))
    if window is None:
        window = choose_window(sigma_q, sigma_tau, mass, period, max_window=longest, torque_hat=hat)
    elif window % 2 == 0 or not MIN_WINDOW <= window <= longest:
        raise FrictionLogError(
            log.source, f"window {window} must be odd and within [{MIN_WINDOW}, {longest}]"
        )
    filt = SmoothingFilter(int(window), period)
    rates = filt.derivative(angles, 1)
    for j, name in enumerate(robot.joint_names):
        _check_motion(name, angles[:, j], rates[:, j], float(step[j]), log.source)
    # the rigid body: inertia with the filter's acceleration, the rest through g * B
    central = np.gradient(angles, period, axis=0)  # [rad/s], noisy; the filter smooths it
    smooth_angles = filt.derivative(angles, 0)
    inertia = inverse_dynamics(robot, smooth_angles, 0 * rates, filt.derivative(angles, 2))
    inertia -= inverse_dynamics(robot, smooth_angles, 0 * rates, 0 * rates)  # M(q) a
    bias = inverse_dynamics(robot, angles, central, 0 * rates)  # C(q, qd) qd + g(q)
    friction = filt.smooth(tau, hat=hat) - inertia - filt.smooth(bias)
    used = np.zeros(n_samples, dtype=bool)
    used[filt.half : n_samples - filt.half] = True
    angle_torque = np.sqrt((mass**2) @ (sigma_q**2))
    noise_floor = np.hypot(
        filt.torque_gain(hat) * sigma_tau, filt.acceleration_gain() * angle_torque
    )
    rest_samples = max(2, round(REST_TIME / period))
    at_rest = np.column_stack(
        [
            rests(angles[:, j], REST_BAND_COUNTS * max(step[j], sigma_q[j]), rest_samples)
            for j in range(robot.nv)
        ]
    )
    episodes = [
        (np.flatnonzero(at_rest[:-1, j] & ~at_rest[1:, j]) + 1).astype(np.int64)
        for j in range(robot.nv)
    ]
    return FrictionData(
        joint_names=list(robot.joint_names),
        t=t,
        angles=angles,
        rates=rates,
        viscous=filt.smooth(central),
        friction=friction,
        used=used,
        index=np.arange(filt.half, n_samples - filt.half, max(1, filt.window // DECIMATION)),
        filter=filt,
        step=step,
        sigma_q=sigma_q,
        sigma_tau=sigma_tau,
        noise_floor=noise_floor,
        episodes=episodes,
        at_rest=at_rest,
        source=log.source,
    )
