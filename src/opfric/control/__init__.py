"""Controllers and their friction compensations.

The compensations are the friction terms of the control laws of EQUATIONS.md:
:class:`DahlObserver` (7)-(9), :class:`ViscousCoulombCompensation` (17),
:class:`ViscousCompensation` (18) and :class:`NoCompensation` (and, beyond the paper,
:class:`LuGreObserver`). The :class:`ResolvedAccelerationController` (7) adds them, with
its stability :func:`certificate`; the :class:`TransposeJacobianController` is the
paper's suggested alternative.
"""

from __future__ import annotations

from .base import MarginWarning, TaskSpaceController
from .certificate import (
    Certificate,
    DiscreteMargins,
    certificate,
    discrete_margins,
    observer_gains_for_rate,
)
from .compensation import (
    Compensation,
    NoCompensation,
    ViscousCompensation,
    ViscousCoulombCompensation,
)
from .controller import ResolvedAccelerationController
from .dahl_observer import DahlObserver
from .lugre_observer import LuGreObserver
from .transpose_jacobian import TransposeJacobianController

__all__ = [
    "Certificate",
    "Compensation",
    "DahlObserver",
    "DiscreteMargins",
    "LuGreObserver",
    "MarginWarning",
    "NoCompensation",
    "ResolvedAccelerationController",
    "TaskSpaceController",
    "TransposeJacobianController",
    "ViscousCompensation",
    "ViscousCoulombCompensation",
    "certificate",
    "discrete_margins",
    "observer_gains_for_rate",
]
