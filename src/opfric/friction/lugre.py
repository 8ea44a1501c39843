"""LuGre friction (Canudas de Wit, Olsson, Astrom and Lischinsky, 1995)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray
from ..exceptions import GainError
from .base import FrictionModel, relax

__all__ = ["LuGreFriction"]


class LuGreFriction(FrictionModel):
    """LuGre friction, per joint (Canudas de Wit et al., IEEE TAC 40(3), 1995):

        dz/dt = v - sigma0 |v| / g(v) z
        g(v)  = fc + (fs - fc) exp(-(v / vs)^2)
        f     = sigma0 z + sigma1 dz/dt + sigma2 v

    It extends Dahl friction (2)-(3) of docs/theory.md (``fs = fc``, ``sigma1 = 0`` is
    Dahl) with the Stribeck effect: the breakaway level ``fs`` at low speed decays to the
    Coulomb level ``fc`` over a speed ``vs``. In steady sliding
    ``f -> g(v) sign(v) + sigma2 v``. The set ``|z| <= fs / sigma0`` is invariant.

    Args:
        sigma0: Bristle stiffnesses ``> 0`` [N m/rad], a scalar or shape (n,).
        sigma1: Bristle damping ``>= 0`` [N m s/rad], a scalar or shape (n,).
        sigma2: Viscous coefficients ``>= 0`` [N m s/rad], a scalar or shape (n,).
        fc: Coulomb levels ``> 0`` [N m], a scalar or shape (n,).
        fs: Stiction (breakaway) levels ``>= fc`` [N m], a scalar or shape (n,).
        vs: Stribeck velocities ``> 0`` [rad/s], a scalar or shape (n,).
        n_joints: Number of joints, to broadcast scalars (default: from the vectors).

    Raises:
        ShapeError: A parameter is not a scalar or a vector of the common length.
        NonFiniteError: A parameter holds NaN or infinity.
        GainError: A parameter has the wrong sign, or ``fs < fc``.
    """

    def __init__(
        self,
        sigma0: ArrayLike,
        sigma1: ArrayLike,
        sigma2: ArrayLike,
        fc: ArrayLike,
        fs: ArrayLike,
        vs: ArrayLike,
        *,
        n_joints: int | None = None,
    ) -> None:
        params = self._set_parameters(
            {"sigma0": sigma0, "sigma1": sigma1, "sigma2": sigma2, "fc": fc, "fs": fs, "vs": vs},
            allow_zero={"sigma1", "sigma2"},
            n_joints=n_joints,
        )
        self._sigma0 = params["sigma0"]  # (n,) [N m/rad]
        self._sigma1 = params["sigma1"]  # (n,) [N m s/rad]
        self._sigma2 = params["sigma2"]  # (n,) [N m s/rad]
        self._fc = params["fc"]  # (n,) [N m]
        self._fs = params["fs"]  # (n,) [N m]
        self._vs = params["vs"]  # (n,) [rad/s]
        if np.any(self._fs < self._fc):
            raise GainError(
                "fs", self._fs.tolist(), f"greater than or equal to fc = {self._fc.tolist()}"
            )
        self._stribeck_drop = self._fs - self._fc  # (n,) [N m]
        self._inv_vs2 = 1.0 / self._vs**2  # (n,) [s^2/rad^2]

    @property
    def sigma0(self) -> FloatArray:
        """Bristle stiffnesses [N m/rad], read-only, shape (n,)."""
        return self._sigma0

    @property
    def sigma1(self) -> FloatArray:
        """Bristle damping [N m s/rad], read-only, shape (n,)."""
        return self._sigma1

    @property
    def sigma2(self) -> FloatArray:
        """Viscous coefficients [N m s/rad], read-only, shape (n,)."""
        return self._sigma2

    @property
    def fc(self) -> FloatArray:
        """Coulomb levels [N m], read-only, shape (n,)."""
        return self._fc

    @property
    def fs(self) -> FloatArray:
        """Stiction levels [N m], read-only, shape (n,)."""
        return self._fs

    @property
    def vs(self) -> FloatArray:
        """Stribeck velocities [rad/s], read-only, shape (n,)."""
        return self._vs

    @property
    def presliding_length(self) -> FloatArray:
        """``fs / sigma0`` [rad]: the bound of the invariant set of ``|z|``, shape (n,)."""
        result: FloatArray = self._fs / self._sigma0
        return result

    @property
    def state_dim(self) -> int:
        """``n_joints``: one bristle deflection per joint."""
        return self._n_joints

    def stribeck(self, v: FloatArray) -> FloatArray:
        """``g(v) = fc + (fs - fc) exp(-(v / vs)^2)`` [N m], shape (n,)."""
        result: FloatArray = self._fc + self._stribeck_drop * np.exp(-(v * v) * self._inv_vs2)
        return result

    def decay_rate(self, v: FloatArray) -> FloatArray:
        """``a(v) = sigma0 |v| / g(v)`` [1/s], shape (n,)."""
        result: FloatArray = self._sigma0 * np.abs(v) / self.stribeck(v)
        return result

    def force(self, z: FloatArray, v: FloatArray) -> FloatArray:
        """Friction torque ``sigma0 z + sigma1 dz/dt + sigma2 v`` [N m], shape (n,)."""
        z_rate = v - self.decay_rate(v) * z  # (n,) [rad/s]
        result: FloatArray = self._sigma0 * z + self._sigma1 * z_rate + self._sigma2 * v
        return result

    def state_rate(self, z: FloatArray, v: FloatArray) -> FloatArray:
        """``dz/dt = v - sigma0 |v| / g(v) z`` [rad/s], shape (n,)."""
        result: FloatArray = v - self.decay_rate(v) * z
        return result

    def step(self, z: FloatArray, v: FloatArray, h: float) -> FloatArray:
        """Exact state after ``h`` [s] with ``v`` held, shape (n,):

            z+ = exp(-a h) z + (1 - exp(-a h)) / a * v,    a = sigma0 |v| / g(v)

        ``z+`` lies between ``z`` and ``sign(v) g(v) / sigma0``: unconditionally stable.
        """
        return relax(z, self.decay_rate(v), v, h)

    def steady_state(self, v: FloatArray) -> FloatArray:
        """Sliding torque ``g(v) sign(v) + sigma2 v`` [N m], shape (n,)."""
        result: FloatArray = self.stribeck(v) * np.sign(v) + self._sigma2 * v
        return result
