"""The observer (8)-(9) carried over to LuGre friction (beyond the paper).

With LuGre friction ``dz/dt = v - a(v) z``, ``a(v) = sigma0 |v| / g(v)``,
``f = sigma0 z + sigma1 dz/dt + sigma2 v``, the same structure as (8)-(9),

    zhat  = x - K0 v
    dx/dt = K0 u - a(v) zhat + v
    tau_f = sigma0 zhat + sigma1 (v - a(v) zhat) + sigma2 v

(the bristle rate in ``tau_f`` is the model's, from ``zhat``: ``dz/dt`` is not measured)
gives ``M qdd = M u + (Sigma0 - Sigma1 A(v)) ztilde`` and the error dynamics

    d/dt ztilde = -(A(v) + K0 M^-1 (Sigma0 - Sigma1 A(v))) ztilde,   A = diag(a(v)).

At rest and for ``sigma1 = 0`` this is (11) with ``Psi`` replaced by ``A``: the same
exponential convergence. With bristle damping the injected term stays a contraction
while ``sigma1 a(v) < sigma0``, i.e. below the speed ``g(v) / sigma1``. For
``sigma1 = 0`` and ``fs = fc`` the observer is the Dahl observer (tested).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_vector, positive_per_joint
from ..exceptions import WrongTypeError
from ..friction.base import relax
from ..friction.lugre import LuGreFriction
from .compensation import Compensation, ObserverGains


class LuGreObserver(Compensation):
    """Friction compensation with an observer of the LuGre bristle state.

    Args:
        lugre: the controller's LuGre model (sigma0, sigma1, sigma2, fc, fs, vs).
        k0: diagonal of the observer gain K0 [s], positive, shape (n,).

    Raises:
        WrongTypeError: ``lugre`` is not a :class:`~opfric.friction.LuGreFriction`.
        ShapeError, GainError: ``k0`` has the wrong length or sign.
    """

    def __init__(self, lugre: LuGreFriction, k0: ArrayLike) -> None:
        if not isinstance(lugre, LuGreFriction):
            raise WrongTypeError("lugre", lugre, "LuGreFriction")
        self._lugre = lugre
        n = lugre.n_joints
        self._k0 = positive_per_joint("k0", k0, n)  # (n,) [s]
        self._x = np.zeros(n)  # (n,) observer state [rad]
        self._v_last = np.zeros(n)  # (n,) [rad/s]

    @property
    def n_joints(self) -> int:
        return self._lugre.n_joints

    @property
    def state_dim(self) -> int:
        return self._lugre.n_joints

    @property
    def lugre(self) -> LuGreFriction:
        """The controller's LuGre model."""
        return self._lugre

    @property
    def k0(self) -> FloatArray:
        """Diagonal of K0 [s], shape (n,)."""
        return self._k0

    @property
    def z_hat(self) -> FloatArray:
        """``zhat = x - K0 v_last`` [rad], shape (n,)."""
        result: FloatArray = self._x - self._k0 * self._v_last
        return result

    def reset(self, v: ArrayLike, z_hat0: ArrayLike | None = None) -> None:
        """Start at velocity ``v`` with estimate ``z_hat0`` (default 0): ``x = z_hat0 + K0 v``."""
        n = self.n_joints
        vv = as_vector("v", v, n)
        z0 = np.zeros(n) if z_hat0 is None else as_vector("z_hat0", z_hat0, n)
        self._x[:] = z0 + self._k0 * vv
        self._v_last[:] = vv

    def torque(self, v: FloatArray) -> FloatArray:
        """``sigma0 zhat + sigma1 (v - a(v) zhat) + sigma2 v`` [N m], shape (n,)."""
        self._v_last[:] = v
        f = self._lugre
        z_hat = self._x - self._k0 * v
        result: FloatArray = (
            f.sigma0 * z_hat + f.sigma1 * (v - f.decay_rate(v) * z_hat) + (f.sigma2 * v)
        )
        return result

    def advance(self, v: FloatArray, u: FloatArray, dt: float) -> None:
        """Exact update of ``dx/dt = -a x + (K0 u + a K0 v_m + v_m)`` over ``dt``, ``u``
        held and the velocity at its mean over the sample, ``v_m = v + u dt / 2``,
        ``a = a(v_m)``: the Dahl observer's update (docs/theory.md, "The sampled
        observer")."""
        v_mean = v + 0.5 * dt * u
        a = self._lugre.decay_rate(v_mean)
        k0 = self._k0
        self._x[:] = relax(self._x, a, k0 * u + (1.0 + a * k0) * v_mean, dt)

    def observer_gains(self) -> ObserverGains:
        """``(Sigma0, K0)``: at rest (``a(v) = 0``) its error dynamics are (11)'s."""
        return ObserverGains(self._lugre.sigma0, self._k0)

    def __repr__(self) -> str:
        return f"LuGreObserver({self._lugre!r}, k0={self._k0.tolist()})"
