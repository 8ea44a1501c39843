"""Friction compensations: the friction torque a controller adds, and its state.

The controllers of EQUATIONS.md differ only in the friction term they add to
``M u + C qd + g``:

    (7)-(9)  Fv qd + Sigma0 zhat       (:class:`~opfric.control.DahlObserver`)
    (17)     Fv qd + Fc sign(qd)       (:class:`ViscousCoulombCompensation`)
    (18)     Fv qd                     (:class:`ViscousCompensation`)
    none     0                         (:class:`NoCompensation`)

A :class:`Compensation` gives that term with :meth:`~Compensation.torque`, and the
controller, which alone owns it, advances its state once per sample with
:meth:`~Compensation.advance`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from .._overrides import overrides
from .._validation import FloatArray, as_vector
from ..friction.base import EMPTY_STATE, joint_parameters

__all__ = [
    "Compensation",
    "KernelSpec",
    "NoCompensation",
    "ViscousCompensation",
    "ViscousCoulombCompensation",
]


#: kinds of compensation the compiled control step knows (opfric.control._kernel)
COMP_NONE, COMP_VISCOUS, COMP_COULOMB, COMP_DAHL_EXACT, COMP_DAHL_EULER = range(5)
_NO_PARAMETERS: FloatArray = np.zeros(0)


class KernelSpec(NamedTuple):
    """What the compiled control step needs of a compensation.

    ``state`` is the compensation's live state, rows ``x`` and ``v_last`` of shape
    (2, n), updated in place by the compiled step (``None`` for static ones); unused
    parameters are empty arrays.
    """

    kind: int
    fv: FloatArray = _NO_PARAMETERS
    fc: FloatArray = _NO_PARAMETERS
    sigma0: FloatArray = _NO_PARAMETERS
    k0: FloatArray = _NO_PARAMETERS
    psi_per_speed: FloatArray = _NO_PARAMETERS
    state: FloatArray | None = None


class Compensation(ABC):
    """The friction knowledge of a controller: a torque per sample, and maybe a state.

    The controller calls, in this order: :meth:`reset` once, then at every sample
    :meth:`torque` with the measured joint velocity and :meth:`advance` with the same
    velocity and the resolved joint acceleration command ``u``. ``torque`` and
    ``advance`` do not validate their inputs: they are called every sample.
    """

    @property
    @abstractmethod
    def n_joints(self) -> int | None:
        """Number of joints it is built for, or ``None`` if it fits any robot."""

    @property
    def state_dim(self) -> int:
        """Size of the internal state: 0 for static compensations."""
        return 0

    @property
    def z_hat(self) -> FloatArray:
        """The friction state estimate [rad], shape (``state_dim``,): empty if static."""
        return EMPTY_STATE

    def reset(self, v: ArrayLike, z_hat0: ArrayLike | None = None) -> None:
        """Start at joint velocity ``v`` [rad/s] with the state estimate ``z_hat0``.

        Static compensations only check the arguments: ``v`` must have
        ``n_joints`` entries and ``z_hat0`` must be ``None`` or empty.

        Raises:
            ShapeError: ``v`` or ``z_hat0`` has the wrong shape.
            NonFiniteError: ``v`` or ``z_hat0`` holds NaN or infinity.
        """
        as_vector("v", v, self.n_joints)
        if z_hat0 is not None:
            as_vector("z_hat0", z_hat0, 0)

    @abstractmethod
    def torque(self, v: FloatArray) -> FloatArray:
        """The friction torque [N m] to add at this sample, shape (n,).

        Args:
            v: Measured joint velocity [rad/s], shape (n,).
        """

    def advance(self, v: FloatArray, u: FloatArray, dt: float) -> None:
        """Advance the state over one sample of ``dt`` [s] with ``v`` and ``u`` held.

        A no-op for static compensations.

        Args:
            v: Measured joint velocity [rad/s], shape (n,).
            u: Resolved joint acceleration command [rad/s^2], shape (n,).
            dt: Sample period [s], ``>= 0``.
        """
        return None

    def kernel_spec(self) -> KernelSpec | None:
        """What the compiled control step needs, or ``None`` if it does not know this
        compensation (the controller then runs its NumPy path)."""
        return None

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


class NoCompensation(Compensation):
    """No friction term: the plain resolved-acceleration baseline. Fits any robot."""

    @property
    def n_joints(self) -> None:
        """``None``: the zero torque fits any number of joints."""
        return None

    def torque(self, v: FloatArray) -> FloatArray:
        """Zeros of the shape of ``v`` [N m]."""
        return np.zeros(np.shape(v))

    def kernel_spec(self) -> KernelSpec | None:
        if overrides(self, NoCompensation, "torque", "advance"):
            return None  # a subclass with its own maths runs the NumPy path
        return KernelSpec(kind=COMP_NONE)


class ViscousCompensation(Compensation):
    """Viscous compensation (18): ``tau_f = Fv qd``.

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
        self._n, params = joint_parameters({"fv": fv}, allow_zero={"fv"}, n_joints=n_joints)
        self._fv = params["fv"]  # (n,) [N m s/rad]

    @property
    def n_joints(self) -> int:
        """Number of joints."""
        return self._n

    @property
    def fv(self) -> FloatArray:
        """Viscous coefficients [N m s/rad], read-only, shape (n,)."""
        return self._fv

    def torque(self, v: FloatArray) -> FloatArray:
        """``Fv v`` [N m], shape (n,): the friction term of (18)."""
        result: FloatArray = self._fv * v
        return result

    def kernel_spec(self) -> KernelSpec | None:
        if overrides(self, ViscousCompensation, "torque", "advance"):
            return None
        return KernelSpec(kind=COMP_VISCOUS, fv=self._fv)

    def __repr__(self) -> str:
        return f"ViscousCompensation(fv={self._fv.tolist()})"


class ViscousCoulombCompensation(Compensation):
    """Viscous + Coulomb compensation (17): ``tau_f = Fv qd + Fc sign(qd)``.

    ``sign(0) = 0``: at rest it adds no torque, so presliding friction can hold the arm.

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
        self._n, params = joint_parameters(
            {"fv": fv, "fc": fc}, allow_zero={"fv"}, n_joints=n_joints
        )
        self._fv = params["fv"]  # (n,) [N m s/rad]
        self._fc = params["fc"]  # (n,) [N m]

    @property
    def n_joints(self) -> int:
        """Number of joints."""
        return self._n

    @property
    def fv(self) -> FloatArray:
        """Viscous coefficients [N m s/rad], read-only, shape (n,)."""
        return self._fv

    @property
    def fc(self) -> FloatArray:
        """Coulomb levels [N m], read-only, shape (n,)."""
        return self._fc

    def torque(self, v: FloatArray) -> FloatArray:
        """``Fv v + Fc sign(v)`` [N m], shape (n,): the friction term of (17)."""
        result: FloatArray = self._fv * v + self._fc * np.sign(v)
        return result

    def kernel_spec(self) -> KernelSpec | None:
        if overrides(self, ViscousCoulombCompensation, "torque", "advance"):
            return None
        return KernelSpec(kind=COMP_COULOMB, fv=self._fv, fc=self._fc)

    def __repr__(self) -> str:
        return f"ViscousCoulombCompensation(fv={self._fv.tolist()}, fc={self._fc.tolist()})"
