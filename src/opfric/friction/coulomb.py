"""Viscous + Coulomb friction: ``f = Fv v + Fc sign(v)``, the model of the law (17)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .._kernel_spec import FrictionKind, FrictionSpec
from .._overrides import overrides
from .._validation import FloatArray
from .base import EMPTY_STATE, FrictionModel

__all__ = ["ViscousCoulombFriction"]


class ViscousCoulombFriction(FrictionModel):
    """Static viscous + Coulomb friction, per joint: ``f = Fv v + Fc sign(v)``.

    This is the friction that the compensation (17) of docs/theory.md assumes, and the
    sliding curve that Dahl friction (2)-(3) tends to at constant speed. ``sign(0) = 0``:
    at rest the model gives no torque (it cannot hold the arm, unlike Dahl friction).
    It has no state (``state_dim == 0``); ``z`` is a shape-(0,) array and is ignored.

    Args:
        fv: Viscous coefficients ``fv_i >= 0`` [N m s/rad], a scalar or shape (n,).
        fc: Coulomb levels ``fc_i > 0`` [N m], a scalar or shape (n,).
        n_joints: Number of joints, to broadcast scalars (default: from the vectors).

    Raises:
        ShapeError: A parameter is not a scalar or a vector of the common length.
        NonFiniteError: A parameter holds NaN or infinity.
        GainError: ``fv`` is negative or ``fc`` is not positive.
    """

    def __init__(self, fv: ArrayLike, fc: ArrayLike, *, n_joints: int | None = None) -> None:
        params = self._set_parameters({"fv": fv, "fc": fc}, allow_zero={"fv"}, n_joints=n_joints)
        self._fv = params["fv"]  # (n,) [N m s/rad]
        self._fc = params["fc"]  # (n,) [N m]

    @property
    def fv(self) -> FloatArray:
        """Viscous coefficients [N m s/rad], read-only, shape (n,)."""
        return self._fv

    @property
    def fc(self) -> FloatArray:
        """Coulomb levels [N m], read-only, shape (n,)."""
        return self._fc

    @property
    def state_dim(self) -> int:
        """0: viscous + Coulomb friction is static."""
        return 0

    def force(self, z: FloatArray, v: FloatArray) -> FloatArray:
        """Friction torque ``Fv v + Fc sign(v)`` [N m], shape (n,); ``z`` is ignored."""
        result: FloatArray = self._fv * v + self._fc * np.sign(v)
        return result

    def state_rate(self, z: FloatArray, v: FloatArray) -> FloatArray:
        """The empty state rate, shape (0,)."""
        return EMPTY_STATE

    def step(self, z: FloatArray, v: FloatArray, h: float) -> FloatArray:
        """The empty state, shape (0,)."""
        return EMPTY_STATE

    def kernel_spec(self) -> FrictionSpec | None:
        """The compiled plant's ``COULOMB`` kind (``None`` for a subclass with its own maths)."""
        if overrides(self, ViscousCoulombFriction, "force", "step"):
            return None  # a subclass with its own maths runs the NumPy path
        return FrictionSpec(FrictionKind.COULOMB, fv=self._fv, fc=self._fc)

    def steady_state(self, v: FloatArray) -> FloatArray:
        """Sliding torque ``Fv v + Fc sign(v)`` [N m], shape (n,)."""
        return self.force(EMPTY_STATE, v)
