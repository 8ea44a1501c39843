"""Stability certificate of the Dahl-observer loop at a configuration (EQUATIONS.md).

Continuous time: the bound (14) on alpha, the matrix Q of the Lyapunov derivative and
the observer's proven decay rate

    c2 = lambda_min(Sigma0 M^-1 Sigma0) / lambda_max(Sigma0 K0^-1).

Discrete time (what decides whether a digital loop at ``dt`` can work at all), per joint:

- the observer's correction per sample ``K0_i (M^-1)_ii sigma0_i dt``: at rest the
  sampled error dynamics (11) contract by about ``1 - K0 M^-1 Sigma0 dt`` per sample, so
  this must stay below :data:`OBSERVER_GAIN_LIMIT` (1: no sign flip from one sample to
  the next; 2 is the stability edge);
- the presliding mode ``sqrt(sigma0_i (M^-1)_ii) dt`` [rad per sample]: the bristle
  stiffness on the joint's inertia rings at ``sqrt(sigma0 / m)``; a loop that samples it
  fewer than about six times per period, i.e. past :data:`PRESLIDING_MODE_LIMIT` (1 rad
  per sample), cannot follow it.

A note on (14). Along (11)-(12) the function V of EQUATIONS.md has

    dV/dt = -qd'J'Kv J qd + qd'J'J M^-1 Sigma0 ztilde
            - alpha ztilde'Sigma0 K0^-1 Psi ztilde - alpha ztilde'Sigma0 M^-1 Sigma0 ztilde

(the cross term carries no alpha), so with ``l_v = lambda_min(J'Kv J)``,
``l_s = lambda_min(Sigma0 M^-1 Sigma0)`` and ``c = ||J'J M^-1 Sigma0||``,

    dV/dt <= -[|qd|, |ztilde|] Q [|qd|, |ztilde|]',  Q = [[l_v, -c/2], [-c/2, alpha l_s]],

and Q > 0 if and only if ``alpha > c^2 / (4 l_v l_s)`` (:attr:`Certificate.alpha_min`): a
lower bound, where the paper prints the upper bound (14),
``alpha < 2 sqrt(l_s l_v) / c`` (:attr:`Certificate.alpha_max`), obtained with alpha on
the cross term and not on ``l_s``. Both hold together exactly when ``alpha_max > 1``;
the certificate reports both and computes Q as derived here.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, positive_per_joint, positive_scalar
from ..exceptions import InvalidInputError
from ..friction.dahl import DahlFriction
from ..robot import Robot
from .base import TaskSpaceController
from .compensation import Compensation
from .controller import ResolvedAccelerationController
from .dahl_observer import DahlObserver
from .lugre_observer import LuGreObserver

#: limit of K0_i (M^-1)_ii sigma0_i dt
OBSERVER_GAIN_LIMIT = 1.0
#: limit of sqrt(sigma0_i (M^-1)_ii) dt [rad per sample]
PRESLIDING_MODE_LIMIT = 1.0


@dataclass(frozen=True)
class Certificate:
    """What theory says about the loop at one configuration.

    Attributes:
        alpha_max: the bound (14) on alpha, as printed in the paper.
        alpha_min: the bound above which Q is positive definite (see the module's note).
        alpha: the alpha used for ``Q`` (default: the geometric mean of ``alpha_min`` and
            ``alpha_max`` when ``alpha_min < alpha_max``, else ``2 alpha_min``).
        Q: the 2x2 matrix with ``dV/dt <= -[|qd|, |ztilde|] Q [|qd|, |ztilde|]'``.
        q_positive_definite: whether ``Q`` is positive definite.
        c2: the observer's proven exponential rate [1/s] (``|ztilde| <= c1 exp(-c2 t)``).
        observer_gain_per_sample: ``K0_i (M^-1)_ii sigma0_i dt`` per joint.
        presliding_mode_per_sample: ``sqrt(sigma0_i (M^-1)_ii) dt`` per joint [rad].
        warnings: one sentence per margin past its limit, naming the joint and a value
            that would work.
    """

    alpha_max: float
    alpha_min: float
    alpha: float
    Q: FloatArray
    q_positive_definite: bool
    c2: float
    observer_gain_per_sample: FloatArray
    presliding_mode_per_sample: FloatArray
    warnings: list[str] = field(default_factory=list)


def observer_rate(mass_matrix: FloatArray, sigma0: FloatArray, k0: FloatArray) -> float:
    """c2 = lambda_min(Sigma0 M^-1 Sigma0) / lambda_max(Sigma0 K0^-1) [1/s]."""
    s = np.diag(sigma0)
    lam_min = float(np.linalg.eigvalsh(s @ np.linalg.solve(mass_matrix, s)).min())
    return lam_min / float(np.max(sigma0 / k0))


def observer_parameters(comp: Compensation) -> tuple[FloatArray, FloatArray] | None:
    """``(sigma0, k0)`` of an observer compensation, or ``None`` for another one."""
    if isinstance(comp, DahlObserver):
        return comp.dahl.sigma0, comp.k0
    if isinstance(comp, LuGreObserver):
        return comp.lugre.sigma0, comp.k0
    return None


def observer_gains_for_rate(
    robot: Robot, q: ArrayLike, sigma0: ArrayLike, *, rate: float
) -> FloatArray:
    """Observer gains K0 giving each joint the error decay ``rate`` [1/s] at ``q``.

    At rest (11) is ``d/dt ztilde = -K0 M^-1 Sigma0 ztilde``; taking only the diagonal
    of ``M^-1``, ``K0_i = rate / ((M^-1)_ii sigma0_i)`` [s rad/(kg m^2)]. A starting
    point for arms without identified gains; check it with :func:`certificate`.
    """
    rate = positive_scalar("rate", rate)
    s0 = positive_per_joint("sigma0", sigma0, robot.nv)
    m_inv_diag = np.diag(np.linalg.inv(robot.mass_matrix(q)))
    gains: FloatArray = rate / (m_inv_diag * s0)
    return gains


@dataclass(frozen=True)
class DiscreteMargins:
    """The discrete-time margins of an observer sampled every ``dt`` (module docstring).

    Attributes:
        observer_gain_per_sample: ``K0_i (M^-1)_ii sigma0_i dt`` per joint.
        presliding_mode_per_sample: ``sqrt(sigma0_i (M^-1)_ii) dt`` per joint [rad].
        warnings: one sentence per margin past its limit, naming the joint and a value
            that would work.
    """

    observer_gain_per_sample: FloatArray
    presliding_mode_per_sample: FloatArray
    warnings: list[str]


def _margins(
    robot: Robot, m_inv_diag: FloatArray, sigma0: FloatArray, gains: FloatArray, dt: float
) -> tuple[FloatArray, FloatArray, list[str]]:
    gain = gains * m_inv_diag * sigma0 * dt
    mode = np.sqrt(sigma0 * m_inv_diag) * dt
    messages = []
    names = robot.joint_names
    for i in np.flatnonzero(gain > OBSERVER_GAIN_LIMIT):
        k_ok = 0.5 * OBSERVER_GAIN_LIMIT / (m_inv_diag[i] * sigma0[i] * dt)
        messages.append(
            f"joint {names[i]!r}: observer correction per sample K0 (M^-1)_ii sigma0 dt = "
            f"{gain[i]:.3g} > {OBSERVER_GAIN_LIMIT}; k0[{i}] = {k_ok:.3g} would work"
        )
    for i in np.flatnonzero(mode > PRESLIDING_MODE_LIMIT):
        dt_ok = 0.5 * PRESLIDING_MODE_LIMIT / np.sqrt(sigma0[i] * m_inv_diag[i])
        messages.append(
            f"joint {names[i]!r}: presliding mode sqrt(sigma0 (M^-1)_ii) dt = {mode[i]:.3g} rad "
            f"per sample > {PRESLIDING_MODE_LIMIT}; dt = {dt_ok:.3g} s would work"
        )
    return gain, mode, messages


def discrete_margins(controller: TaskSpaceController, q: ArrayLike) -> DiscreteMargins | None:
    """The discrete-time margins of ``controller``'s observer at ``q`` (``None`` without an
    observer). They hold for any law that feeds the observer the acceleration it commands."""
    known = observer_parameters(controller.compensation)
    if known is None:
        return None
    sigma0, gains = known
    robot = controller.robot
    m_inv_diag = np.diag(np.linalg.inv(robot.mass_matrix(robot.check_q(q))))
    return DiscreteMargins(*_margins(robot, m_inv_diag, sigma0, gains, controller.dt))


def certificate(
    controller: ResolvedAccelerationController,
    q: ArrayLike,
    *,
    alpha: float | None = None,
    friction: DahlFriction | None = None,
    k0: ArrayLike | None = None,
) -> Certificate:
    """The stability certificate of ``controller`` at configuration ``q``.

    Sigma0 and K0 come from the controller's :class:`DahlObserver`; for another
    compensation, pass the plant's ``friction`` and the ``k0`` an observer would use.
    The Lyapunov part (14) is that of the resolved-acceleration law (7).

    Raises:
        InvalidInputError: no Sigma0/K0 to certify with, or not a resolved-acceleration
            controller.
    """
    if not isinstance(controller, ResolvedAccelerationController):
        raise InvalidInputError(
            f"certificate() is that of the resolved-acceleration law (7); got "
            f"{type(controller).__name__} (use discrete_margins() for its observer)"
        )
    comp = controller.compensation
    known = observer_parameters(comp)
    if known is not None:
        sigma0, gains = known
    elif friction is not None and k0 is not None:
        sigma0, gains = friction.sigma0, np.asarray(k0, dtype=float)
    else:
        raise InvalidInputError(
            f"certificate() needs a DahlObserver or LuGreObserver compensation, or friction= "
            f"and k0=; "
            f"got compensation {comp!r}"
        )
    robot, task = controller.robot, controller.task
    qq = robot.check_q(q)
    M = robot.mass_matrix(qq)
    J = task.jacobian(qq)
    m_inv = np.linalg.inv(M)  # (n, n), small and once: not in the control loop
    s = np.diag(sigma0)
    lam_s = float(np.linalg.eigvalsh(s @ m_inv @ s).min())
    jkj = J.T @ controller.kv @ J
    lam_kv = float(np.linalg.eigvalsh(0.5 * (jkj + jkj.T)).min())
    coupling = float(np.linalg.norm(J.T @ J @ m_inv @ s, 2))
    alpha_max = 2.0 * np.sqrt(lam_s * lam_kv) / coupling
    alpha_min = coupling**2 / (4.0 * lam_kv * lam_s)
    if alpha is not None:
        a = float(alpha)
    elif alpha_min < alpha_max:
        a = float(np.sqrt(alpha_min * alpha_max))
    else:
        a = 2.0 * alpha_min
    Q = np.array([[lam_kv, -0.5 * coupling], [-0.5 * coupling, a * lam_s]])
    pd = bool(np.linalg.eigvalsh(Q).min() > 0)
    c2 = observer_rate(M, sigma0, gains)
    gain, mode, messages = _margins(robot, np.diag(m_inv), sigma0, gains, controller.dt)
    return Certificate(
        alpha_max=float(alpha_max),
        alpha_min=float(alpha_min),
        alpha=a,
        Q=Q,
        q_positive_definite=pd,
        c2=c2,
        observer_gain_per_sample=gain,
        presliding_mode_per_sample=mode,
        warnings=messages,
    )
