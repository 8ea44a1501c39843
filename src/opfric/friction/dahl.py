"""Dahl friction, equations (2)-(3) of docs/theory.md: the plant's friction."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .._kernel_spec import FrictionKind, FrictionSpec
from .._overrides import overrides
from .._validation import FloatArray
from .base import FrictionModel, relax

__all__ = ["DahlFriction"]


class DahlFriction(FrictionModel):
    """Dahl friction with a viscous term, per joint, equations (2)-(3):

        dz/dt = -Psi(v) z + v,    Psi(v) = diag(sigma0_i / fc_i * |v_i|)     (2)
        f     = Sigma0 z + Fv v                                              (3)

    ``z`` [rad] is the bristle deflection. In steady sliding ``z -> sign(v) fc / sigma0``
    and ``f -> fc sign(v) + fv v``; from rest, a small displacement ``d`` gives
    ``f ~ sigma0 d`` (presliding, a stiff spring of range ``fc / sigma0``). At rest ``z``
    is frozen. The map ``v -> f`` is passive: with ``V = sigma0 z^2 / 2``,
    ``dV/dt = sigma0 z v - sigma0 Psi z^2 <= sigma0 z v``.

    Args:
        sigma0: Bristle stiffnesses ``sigma0_i > 0`` [N m/rad], a scalar or shape (n,).
        fc: Coulomb levels ``fc_i > 0`` [N m], a scalar or shape (n,).
        fv: Viscous coefficients ``fv_i >= 0`` [N m s/rad], a scalar or shape (n,).
        n_joints: Number of joints, to broadcast scalars (default: from the vectors).

    Raises:
        ShapeError: A parameter is not a scalar or a vector of the common length.
        NonFiniteError: A parameter holds NaN or infinity.
        GainError: ``sigma0`` or ``fc`` is not positive, or ``fv`` is negative.
    """

    def __init__(
        self,
        sigma0: ArrayLike,
        fc: ArrayLike,
        fv: ArrayLike,
        *,
        n_joints: int | None = None,
    ) -> None:
        params = self._set_parameters(
            {"sigma0": sigma0, "fc": fc, "fv": fv}, allow_zero={"fv"}, n_joints=n_joints
        )
        self._sigma0 = params["sigma0"]  # (n,) [N m/rad]
        self._fc = params["fc"]  # (n,) [N m]
        self._fv = params["fv"]  # (n,) [N m s/rad]
        self._psi_per_speed = self._sigma0 / self._fc  # (n,) [1/rad]: Psi = this * |v|

    @property
    def sigma0(self) -> FloatArray:
        """Bristle stiffnesses [N m/rad], read-only, shape (n,)."""
        return self._sigma0

    @property
    def fc(self) -> FloatArray:
        """Coulomb levels [N m], read-only, shape (n,)."""
        return self._fc

    @property
    def fv(self) -> FloatArray:
        """Viscous coefficients [N m s/rad], read-only, shape (n,)."""
        return self._fv

    @property
    def presliding_length(self) -> FloatArray:
        """``fc / sigma0`` [rad]: the deflection in steady sliding, shape (n,)."""
        result: FloatArray = self._fc / self._sigma0
        return result

    @property
    def state_dim(self) -> int:
        """``n_joints``: one bristle deflection per joint."""
        return self._n_joints

    def psi(self, v: FloatArray) -> FloatArray:
        """The diagonal of ``Psi(v) = diag(sigma0_i / fc_i * |v_i|)`` [1/s], shape (n,)."""
        result: FloatArray = self._psi_per_speed * np.abs(v)
        return result

    def force(self, z: FloatArray, v: FloatArray) -> FloatArray:
        """Friction torque (3), ``f = Sigma0 z + Fv v`` [N m], shape (n,)."""
        result: FloatArray = self._sigma0 * z + self._fv * v
        return result

    def state_rate(self, z: FloatArray, v: FloatArray) -> FloatArray:
        """The state rate (2), ``dz/dt = -Psi(v) z + v`` [rad/s], shape (n,)."""
        result: FloatArray = v - self._psi_per_speed * np.abs(v) * z
        return result

    def step(self, z: FloatArray, v: FloatArray, h: float) -> FloatArray:
        """Exact solution of (2) after ``h`` [s] with ``v`` held, shape (n,):

            z+ = exp(-a h) z + (1 - exp(-a h)) / a * v,    a = sigma0 |v| / fc

        (``(1 - exp(-a h)) / a -> h`` at rest). ``z+`` lies between ``z`` and
        ``sign(v) fc / sigma0``, so ``|z|`` never exceeds ``max(|z|, fc / sigma0)``.
        """
        return relax(z, self._psi_per_speed * np.abs(v), v, h)

    def kernel_spec(self) -> FrictionSpec | None:
        """The compiled plant's ``DAHL`` kind (``None`` for a subclass with its own maths)."""
        if overrides(self, DahlFriction, "force", "step"):
            return None  # a subclass with its own maths runs the NumPy path
        return FrictionSpec(
            FrictionKind.DAHL,
            fv=self._fv,
            fc=self._fc,
            sigma0=self._sigma0,
            psi_per_speed=self._psi_per_speed,
        )

    def steady_state(self, v: FloatArray) -> FloatArray:
        """Sliding torque ``fc sign(v) + fv v`` [N m], the limit of (3), shape (n,)."""
        result: FloatArray = self._fc * np.sign(v) + self._fv * v
        return result
