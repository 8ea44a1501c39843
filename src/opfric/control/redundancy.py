"""Redundant arms: the dynamically consistent inverse, its damping, a null-space posture.

For a task of dimension ``m`` on an arm of ``n > m`` joints (docs/theory.md, "Redundant
arms"), with ``A = J M^-1 J'`` (m, m),

.. math::

    J^\\# = M^{-1} J' (A + \\lambda^2 I)^{-1}, \\qquad N = I - J^\\# J, \\qquad
    u = J^\\# (a - \\dot J \\dot q) + N u_0

where ``a`` is the task acceleration the law asks for and ``u_0`` the posture's joint
acceleration. Undamped (``lambda = 0``), ``J^#`` is the inverse of least kinetic
energy, ``J N = 0`` (the posture never moves the task) and ``M N M^-1 = N'`` (the
posture torque ``M N u_0 = N' M u_0`` gives no task acceleration: dynamic consistency).
The damping ``lambda^2`` is zero unless the weighted Jacobian ``J M^(-1/2)``, whose
singular values are the square roots of the eigenvalues of ``A``, is close to singular
(:func:`damping`). For a square, regular ``J``, ``J^# = J^-1`` and ``N = 0``.

The per-step functions (:func:`resolve_acceleration`, :func:`null_space_torque`) write
into preallocated outputs (their compiled forms, for a compiled control step, are in
:mod:`opfric.control._redundancy_kernel`); :func:`weighted_inverse` forms the matrices
themselves, for analysis and tests.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_vector, per_joint, positive_scalar
from ..exceptions import GainError, InvalidInputError, WrongTypeError
from ..robot import Robot

__all__ = [
    "DAMPING_THRESHOLD",
    "MAX_DAMPING",
    "BoundPosture",
    "Posture",
    "WeightedInverse",
    "damping",
    "damping_rule",
    "default_posture",
    "null_space_torque",
    "resolve_acceleration",
    "weighted_inverse",
    "weighted_singular_values",
]

#: ``sigma_min / sigma_max`` of ``J M^(-1/2)`` below which the inverse is damped
DAMPING_THRESHOLD = 1e-2
#: ``lambda / sigma_max`` at a singularity (``sigma_min = 0``)
MAX_DAMPING = 1e-2
#: the gains of :func:`default_posture`: ``K_q`` [1/s^2] and ``D_q`` [1/s] on every joint
POSTURE_KP = 10.0
POSTURE_KV = 6.0
#: its joint-limit spring ``k_lim`` [1/s^2], and the margin [rad] from each limit where it
#: engages, at most a quarter of the joint's range
POSTURE_LIMIT_GAIN = 100.0
POSTURE_LIMIT_MARGIN = 0.2


# numba compiles this function as it is (a mutmut trampoline would not compile): not mutated
def damping_rule(
    sigma_min: float, sigma_max: float, threshold: float, max_damping: float
) -> float:  # pragma: no mutate block
    """:func:`damping` with positional arguments and scalar arithmetic only (the compiled
    forms of :mod:`opfric.control._redundancy_kernel` compile this function as it is)."""
    if sigma_max <= 0.0:
        return 0.0
    rho = sigma_min / sigma_max
    if rho >= threshold:
        return 0.0
    scale = max_damping * sigma_max
    ratio = rho / threshold
    return scale * scale * (1.0 - ratio * ratio)


def damping(
    sigma_min: float,
    sigma_max: float,
    *,
    threshold: float = DAMPING_THRESHOLD,
    max_damping: float = MAX_DAMPING,
) -> float:
    """The damping ``lambda^2`` of the inverse for the singular values of ``J M^(-1/2)``.

    With the ratio ``rho = sigma_min / sigma_max`` (dimensionless, so the rule does not
    depend on the unit of the task),

    .. math::

        \\lambda^2 = \\begin{cases} 0 & \\rho \\ge \\epsilon \\\\
        (\\mu \\sigma_{max})^2 (1 - (\\rho / \\epsilon)^2) & \\rho < \\epsilon \\end{cases}

    (the rule of Nakamura and Hanafusa, 1986, with the threshold ``epsilon =
    threshold`` and ``mu = max_damping``): continuous, zero away from singularities,
    growing as the arm nears one, at most ``(mu sigma_max)^2``. Damped, the inverse
    stays bounded: its weighted gain ``sigma / (sigma^2 + lambda^2)`` is at most
    ``1 / (2 lambda)``.

    Args:
        sigma_min: the smallest singular value of ``J M^(-1/2)``.
        sigma_max: the largest.
        threshold: ``epsilon``, the ratio below which damping starts.
        max_damping: ``mu``, the damping ``lambda / sigma_max`` at ``sigma_min = 0``.
    """
    return float(damping_rule(float(sigma_min), float(sigma_max), threshold, max_damping))


def weighted_singular_values(J: FloatArray, M: FloatArray) -> FloatArray:
    """Singular values of ``J M^(-1/2)``, descending: ``sqrt(eig(J M^-1 J'))``.

    Raises:
        InvalidInputError: ``M`` is singular, or ``J M^-1 J'`` overflows float64 (``J``
            and ``M`` far outside the range of an arm's, e.g. ``J ~ 1e150``).
    """
    with np.errstate(all="ignore"):
        try:
            A = J @ np.linalg.solve(M, J.T)
        except np.linalg.LinAlgError:
            raise _unusable(J, M) from None
    if not np.all(np.isfinite(A)):
        raise _unusable(J, M)
    eig = np.linalg.eigvalsh(0.5 * (A + A.T))
    result: FloatArray = np.sqrt(np.clip(eig[::-1], 0.0, None))
    return result


class WeightedInverse(NamedTuple):
    """The generalised inverse at one configuration.

    Attributes:
        inverse: ``J^# = M^-1 J' (J M^-1 J' + lambda^2 I)^-1``, (n, m).
        projector: ``N = I - J^# J``, (n, n).
        sigma_min: smallest singular value of ``J M^(-1/2)``.
        sigma_max: largest singular value of ``J M^(-1/2)``.
        damping: ``lambda^2`` of :func:`damping`.
    """

    inverse: FloatArray
    projector: FloatArray
    sigma_min: float
    sigma_max: float
    damping: float


def weighted_inverse(
    J: FloatArray,
    M: FloatArray,
    *,
    threshold: float = DAMPING_THRESHOLD,
    max_damping: float = MAX_DAMPING,
    damped: bool = True,
) -> WeightedInverse:
    """``J^#`` and ``N`` as matrices (not for the control step: see the module doc).

    Args:
        J: the task's analytical Jacobian, (m, n), ``m <= n``.
        M: the inertia matrix, (n, n), symmetric positive definite.
        threshold: see :func:`damping`.
        max_damping: see :func:`damping`.
        damped: ``False`` gives the undamped inverse whatever the singular values.

    Raises:
        InvalidInputError: ``damped=False`` where ``J`` has rank below ``m`` (no undamped
            inverse exists); as :func:`weighted_singular_values`. A zero ``J`` (damped)
            gives ``J# = 0`` and ``N = I``.
    """
    sigma = weighted_singular_values(J, M)  # checks M and the range of J M^-1 J'
    X = np.linalg.solve(M, J.T)  # M^-1 J', (n, m)
    A = J @ X
    lam2 = damping(float(sigma[-1]), float(sigma[0]), threshold=threshold, max_damping=max_damping)
    if not damped:
        lam2 = 0.0
    if damped and sigma[0] == 0.0:  # J = 0: no task direction, J# = 0 (the damped limit)
        inverse = np.zeros((J.shape[1], J.shape[0]))
    else:
        try:
            inverse = np.linalg.solve(A + lam2 * np.eye(A.shape[0]), X.T).T  # A symmetric
        except np.linalg.LinAlgError:
            raise InvalidInputError(
                f"J M^-1 J' is singular (J of shape {J.shape} has rank below "
                f"{J.shape[0]}): the undamped inverse does not exist there; use damped=True"
            ) from None
    projector = np.eye(J.shape[1]) - inverse @ J
    return WeightedInverse(inverse, projector, float(sigma[-1]), float(sigma[0]), lam2)


def _unusable(J: FloatArray, M: FloatArray) -> InvalidInputError:
    """The error for a singular ``M`` or a ``J M^-1 J'`` past float64's range."""
    with np.errstate(all="ignore"):
        finite = bool(np.all(np.isfinite(np.linalg.cond(M)))) if M.size else False
    if not finite:
        return InvalidInputError(
            f"M of shape {M.shape} is singular: a mass matrix is positive definite"
        )
    return InvalidInputError(
        f"J M^-1 J' overflows float64 (|J| up to {np.abs(J).max():.3g}, |M| up to "
        f"{np.abs(M).max():.3g}): give the Jacobian and mass matrix of an arm, in SI units"
    )


def _factor(
    J: FloatArray, M: FloatArray, threshold: float, max_damping: float
) -> tuple[FloatArray, FloatArray, float]:
    """``X = M^-1 J'`` (n, m), ``A + lambda^2 I`` (m, m) and ``lambda^2``; a singular
    ``M`` or an ``A`` past float64's range fails in a LAPACK routine and is reported as
    an :class:`InvalidInputError` (nothing is checked on the way: the control step's path)."""
    try:
        X = np.asarray(np.linalg.solve(M, J.T), dtype=np.float64)
        A: FloatArray = J @ X
        eig = np.linalg.eigvalsh(A)
    except np.linalg.LinAlgError:
        raise _unusable(J, M) from None
    sigma_min = float(np.sqrt(max(eig[0], 0.0)))
    sigma_max = float(np.sqrt(max(eig[-1], 0.0)))
    if sigma_max == 0.0:  # J = 0: no task direction, J# = 0 (the damped limit); u = u_0
        return X, np.eye(A.shape[0]), 0.0
    lam2 = damping(sigma_min, sigma_max, threshold=threshold, max_damping=max_damping)
    if lam2:
        A[np.diag_indices_from(A)] += lam2
    return X, A, lam2


def resolve_acceleration(
    J: FloatArray,
    M: FloatArray,
    task_acceleration: FloatArray,
    posture_acceleration: FloatArray,
    out: FloatArray,
    *,
    threshold: float = DAMPING_THRESHOLD,
    max_damping: float = MAX_DAMPING,
) -> float:
    """``u = J^# r + N u_0`` into ``out`` (n,), with ``r = task_acceleration``; returns
    ``lambda^2``.

    Computed as ``u = u_0 + M^-1 J' (A + lambda^2 I)^-1 (r - J u_0)``: two linear solves
    and the eigenvalues of ``A`` (m, m); no inverse is formed.

    Args:
        J: the task's analytical Jacobian, (m, n).
        M: the inertia matrix, (n, n).
        task_acceleration: ``r = a - Jdot qd``, the joint-space part of the task's
            acceleration that ``J u`` must equal, (m,).
        posture_acceleration: ``u_0``, (n,).
        out: the result ``u`` [rad/s^2], (n,).
        threshold: see :func:`damping`.
        max_damping: see :func:`damping`.

    Raises:
        InvalidInputError: a singular ``M``, or ``J M^-1 J'`` past float64's range.
    """
    X, A, lam2 = _factor(J, M, threshold, max_damping)
    w = np.linalg.solve(A, task_acceleration - J @ posture_acceleration)
    np.add(posture_acceleration, X @ w, out=out)
    return lam2


def null_space_torque(
    J: FloatArray,
    M: FloatArray,
    torque: FloatArray,
    out: FloatArray,
    *,
    threshold: float = DAMPING_THRESHOLD,
    max_damping: float = MAX_DAMPING,
) -> float:
    """``N' tau_0`` into ``out`` (n,); returns ``lambda^2``.

    ``N' tau_0 = tau_0 - J' (A + lambda^2 I)^-1 J M^-1 tau_0``: undamped, a torque that
    gives no task acceleration (``J M^-1 N' = 0``). With ``tau_0 = M u_0`` it is the
    torque ``M N u_0`` of the posture in :func:`resolve_acceleration`.

    Args:
        J: the task's analytical Jacobian, (m, n).
        M: the inertia matrix, (n, n).
        torque: ``tau_0`` [N m], (n,).
        out: the result [N m], (n,).
        threshold: see :func:`damping`.
        max_damping: see :func:`damping`.

    Raises:
        InvalidInputError: a singular ``M``, or ``J M^-1 J'`` past float64's range.
    """
    X, A, lam2 = _factor(J, M, threshold, max_damping)
    w = np.linalg.solve(A, X.T @ torque)
    np.subtract(torque, J.T @ w, out=out)
    return lam2


# --- the posture --------------------------------------------------------------------------


class Posture:
    """A joint-space PD target for the joints the task leaves free (the null space).

    The posture's joint acceleration is

    .. math::

        u_0 = K_q (q_{rest} \\ominus q) - D_q \\dot q + u_{lim}(q), \\qquad
        u_{lim,i} = k_{lim} (\\operatorname{clip}(q_i, l_i + m, h_i - m) - q_i)

    with diagonal ``K_q`` [1/s^2] and ``D_q`` [1/s] (per-joint or one value for all), and
    the optional joint-limit term ``u_lim = -grad U``, ``U = k_lim / 2 sum_i (q_i -
    clip(q_i))^2``: a spring that engages ``limit_margin`` from each position limit
    ``[l_i, h_i]`` and is zero everywhere inside that band (joints without limits,
    continuous ones and those whose two limits are equal, never get it). A controller
    projects ``u_0`` with ``N`` (:func:`resolve_acceleration`), so that it acts only where
    the task allows.

    Args:
        q_rest: the rest configuration, (nq,) (checked against the robot by :meth:`bind`).
        kp: ``K_q`` [1/s^2], > 0: a scalar or one per joint.
        kv: ``D_q`` [1/s], > 0: a scalar or one per joint.
        limit_gain: ``k_lim`` [1/s^2], >= 0 (default 0: no limit term).
        limit_margin: ``m`` [rad, or m for a prismatic joint], > 0.
    """

    def __init__(
        self,
        q_rest: ArrayLike,
        *,
        kp: ArrayLike,
        kv: ArrayLike,
        limit_gain: float = 0.0,
        limit_margin: float = 0.1,
    ) -> None:
        self.q_rest = as_vector("q_rest", q_rest)
        self._kp = _positive_gains("kp", kp)
        self._kv = _positive_gains("kv", kv)
        self.limit_gain = positive_scalar("limit_gain", limit_gain, allow_zero=True)
        self.limit_margin = positive_scalar("limit_margin", limit_margin)

    @property
    def kp(self) -> FloatArray:
        """``K_q`` [1/s^2] as given (a scalar as a length-1 vector)."""
        return self._kp

    @property
    def kv(self) -> FloatArray:
        """``D_q`` [1/s] as given."""
        return self._kv

    def bind(self, robot: Robot) -> BoundPosture:
        """Check the posture against ``robot`` and prepare its per-step evaluation.

        Raises:
            WrongTypeError: ``robot`` is not a :class:`~opfric.robot.Robot`.
            ShapeError: ``q_rest``, ``kp`` or ``kv`` has the wrong size.
            InvalidInputError: ``q_rest`` is outside a joint's position limits.
            GainError: ``limit_margin`` is half a joint's range or more.
        """
        if not isinstance(robot, Robot):
            raise WrongTypeError("robot", robot, "Robot (from opfric.load_robot)")
        return BoundPosture(self, robot)

    def __repr__(self) -> str:
        def show(a: FloatArray) -> object:
            return float(a[0]) if a.shape == (1,) else a.tolist()

        text = f"Posture(q_rest={np.round(self.q_rest, 6).tolist()}, kp={show(self._kp)}, "
        text += f"kv={show(self._kv)}"
        if self.limit_gain:
            text += f", limit_gain={self.limit_gain:g}, limit_margin={self.limit_margin:g}"
        return text + ")"


class BoundPosture:
    """A :class:`Posture` checked against one robot, with its per-step arithmetic.

    Attributes:
        posture: the posture.
        robot: the arm.
        kp: ``K_q`` per joint [1/s^2], (nv,).
        kv: ``D_q`` per joint [1/s], (nv,).
        band: (2, nv): per joint, where the limit term engages below (row 0) and above
            (row 1), ``l_i + m`` and ``h_i - m``; infinite for a joint without limits.
        q_index: (nv,) int64: where each joint's coordinate is in ``q`` (for a continuous
            joint, its cosine; the sine follows).
        continuous: (nv,) bool: the joints whose coordinate is a (cos, sin) pair.
    """

    def __init__(self, posture: Posture, robot: Robot) -> None:
        self.posture = posture
        self.robot = robot
        nv = robot.nv
        self.q_rest = robot.check_q(posture.q_rest, "q_rest")
        self.kp = per_joint("kp", posture.kp, nv) if posture.kp.size > 1 else _full(posture.kp, nv)
        self.kv = per_joint("kv", posture.kv, nv) if posture.kv.size > 1 else _full(posture.kv, nv)
        lower_q, upper_q = robot.position_limits
        model = robot.model
        self._plain = robot.nq == nv and all(
            model.joints[j].nq == 1 and model.joints[j].idx_q == model.joints[j].idx_v
            for j in range(1, model.njoints)
        )
        # per velocity index: the limits of joints with nq == 1 and two different limits
        band = np.full((2, nv), np.inf)
        band[0] = -np.inf
        self.q_index = np.zeros(nv, dtype=np.int64)
        self.continuous = np.zeros(nv, dtype=bool)
        for j in range(1, model.njoints):
            joint = model.joints[j]
            iq, iv = joint.idx_q, joint.idx_v
            self.q_index[iv] = iq
            if joint.nq != 1:
                self.continuous[iv] = True
                continue
            lo, hi = float(lower_q[iq]), float(upper_q[iq])
            if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
                continue
            name = robot.joint_names[j - 1]
            value = float(self.q_rest[iq])
            if not lo <= value <= hi:
                raise InvalidInputError(
                    f"q_rest puts joint {name!r} at {value:.6g}, outside its limits "
                    f"[{lo:.6g}, {hi:.6g}]: give a rest configuration inside them"
                )
            if posture.limit_gain and 2.0 * posture.limit_margin >= hi - lo:
                raise GainError(
                    "limit_margin",
                    posture.limit_margin,
                    f"below half the range of joint {name!r} ({0.5 * (hi - lo):.6g})",
                )
            band[0, iv] = lo + posture.limit_margin
            band[1, iv] = hi - posture.limit_margin
        self.band = band
        self._scratch = np.zeros(nv)

    def error(self, q: FloatArray, out: FloatArray) -> None:
        """``q_rest (-) q`` per joint [rad or m] into ``out`` (nv,) (inputs not checked)."""
        if self._plain:
            np.subtract(self.q_rest, q, out=out)
        else:  # continuous joints: the shortest way round the circle
            out[:] = pin.difference(self.robot.model, q, self.q_rest)

    def limit_acceleration(self, q: FloatArray, out: FloatArray) -> None:
        """``u_lim(q)`` [rad/s^2] into ``out`` (nv,): zero inside the bands."""
        gain = self.posture.limit_gain
        if not gain:
            out[:] = 0.0
            return
        angles = q if self._plain else self._q_values(q)
        np.clip(angles, self.band[0], self.band[1], out=out)
        np.subtract(out, angles, out=out)
        out *= gain

    def acceleration(self, q: FloatArray, v: FloatArray, out: FloatArray) -> None:
        """``u_0 = K_q (q_rest (-) q) - D_q qd + u_lim(q)`` [rad/s^2] into ``out`` (nv,)."""
        tmp = self._scratch
        self.error(q, out)
        out *= self.kp
        self.limit_acceleration(q, tmp)
        out += tmp
        np.multiply(self.kv, v, out=tmp)
        out -= tmp

    def _q_values(self, q: FloatArray) -> FloatArray:
        values = np.zeros(self.robot.nv)
        single = ~self.continuous
        values[single] = q[self.q_index[single]]
        return values

    def __repr__(self) -> str:
        return f"BoundPosture({self.posture!r}, {self.robot!r})"


def default_posture(robot: Robot, q_rest: ArrayLike) -> Posture:
    """The posture opfric gives a redundant arm when none is given (the command line's):
    ``q_rest`` with ``K_q`` = :data:`POSTURE_KP`, ``D_q`` = :data:`POSTURE_KV` on every
    joint (the poles of ``s^2 + 6 s + 10``, -3 +- 1j per second, for the self-motion), and
    the joint-limit spring :data:`POSTURE_LIMIT_GAIN` engaging
    ``min(POSTURE_LIMIT_MARGIN, range / 4)`` from each limit.

    Raises:
        WrongTypeError: ``robot`` is not a :class:`~opfric.robot.Robot`.
        ShapeError, InvalidInputError: ``q_rest`` is not a configuration of ``robot``
            inside its limits.
    """
    if not isinstance(robot, Robot):
        raise WrongTypeError("robot", robot, "Robot (from opfric.load_robot)")
    lower, upper = robot.position_limits
    model = robot.model
    ranges = [
        float(upper[model.joints[j].idx_q] - lower[model.joints[j].idx_q])
        for j in range(1, model.njoints)
        if model.joints[j].nq == 1
    ]
    bounded = [r for r in ranges if np.isfinite(r) and r > 0]
    margin = min([POSTURE_LIMIT_MARGIN, *(0.25 * r for r in bounded)])
    posture = Posture(
        q_rest,
        kp=POSTURE_KP,
        kv=POSTURE_KV,
        limit_gain=POSTURE_LIMIT_GAIN,
        limit_margin=margin,
    )
    posture.bind(robot)  # q_rest checked against the arm now
    return posture


def _full(value: FloatArray, size: int) -> FloatArray:
    return np.full(size, float(value[0]))


def _positive_gains(name: str, value: ArrayLike) -> FloatArray:
    arr = per_joint(name, value)
    if arr.size == 0 or np.any(arr <= 0):
        raise GainError(name, arr.tolist(), "positive (a scalar or one value per joint)")
    return arr
