"""Controllers and their friction compensations.

The compensations are the friction terms of the control laws of EQUATIONS.md:
:class:`DahlObserver` (7)-(9), :class:`ViscousCoulombCompensation` (17),
:class:`ViscousCompensation` (18) and :class:`NoCompensation`, and the
:class:`ResolvedAccelerationController` (7) that adds them, with its stability
:func:`certificate`.
"""

from __future__ import annotations

from .certificate import Certificate, certificate, observer_gains_for_rate
from .compensation import (
    Compensation,
    NoCompensation,
    ViscousCompensation,
    ViscousCoulombCompensation,
)

# the controller and its certificate use the compensations above: import them last
from .controller import MarginWarning, ResolvedAccelerationController
from .dahl_observer import DahlObserver
from .lugre_observer import LuGreObserver

__all__ = [
    "Certificate",
    "Compensation",
    "DahlObserver",
    "LuGreObserver",
    "MarginWarning",
    "NoCompensation",
    "ResolvedAccelerationController",
    "ViscousCompensation",
    "ViscousCoulombCompensation",
    "certificate",
    "observer_gains_for_rate",
]
