"""Viscous friction: ``f = Fv v``, the static model of the comparison law (18)."""

from __future__ import annotations

from numpy.typing import ArrayLike

from .._kernel_spec import FrictionKind, FrictionSpec
from .._overrides import overrides
from .._validation import FloatArray
from .base import EMPTY_STATE, FrictionModel

__all__ = ["ViscousFriction"]


class ViscousFriction(FrictionModel):
    """Linear viscous friction, per joint: ``f = Fv v``.

    This is the friction that the compensation (18) of docs/theory.md assumes. It has no
    state (``state_dim == 0``); ``z`` is a shape-(0,) array and is ignored.

    Args:
        fv: Viscous coefficients ``fv_i >= 0`` [N m s/rad], a scalar or shape (n,).
        n_joints: Number of joints, to broadcast a scalar ``fv`` (default: from ``fv``,
            1 if it is a scalar).

    Raises:
        ShapeError: ``fv`` is not a scalar or a vector of length ``n_joints``.
        NonFiniteError: ``fv`` holds NaN or infinity.
        GainError: ``fv`` is negative.
    """

    def __init__(self, fv: ArrayLike, *, n_joints: int | None = None) -> None:
        params = self._set_parameters({"fv": fv}, allow_zero={"fv"}, n_joints=n_joints)
        self._fv = params["fv"]  # (n,) [N m s/rad]

    @property
    def fv(self) -> FloatArray:
        """Viscous coefficients [N m s/rad], read-only, shape (n,)."""
        return self._fv

    @property
    def state_dim(self) -> int:
        """0: viscous friction is static."""
        return 0

    def force(self, z: FloatArray, v: FloatArray) -> FloatArray:
        """Friction torque ``Fv v`` [N m], shape (n,); ``z`` is ignored."""
        result: FloatArray = self._fv * v
        return result

    def state_rate(self, z: FloatArray, v: FloatArray) -> FloatArray:
        """The empty state rate, shape (0,)."""
        return EMPTY_STATE

    def step(self, z: FloatArray, v: FloatArray, h: float) -> FloatArray:
        """The empty state, shape (0,)."""
        return EMPTY_STATE

    def kernel_spec(self) -> FrictionSpec | None:
        """The compiled plant's ``VISCOUS`` kind (``None`` for a subclass with its own maths)."""
        if overrides(self, ViscousFriction, "force", "step"):
            return None  # a subclass with its own maths runs the NumPy path
        return FrictionSpec(FrictionKind.VISCOUS, fv=self._fv)

    def steady_state(self, v: FloatArray) -> FloatArray:
        """Sliding torque ``Fv v`` [N m], shape (n,)."""
        return self.force(EMPTY_STATE, v)
