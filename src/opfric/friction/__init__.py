"""Joint friction models: the plant's truth.

Static: :class:`ViscousFriction` and :class:`ViscousCoulombFriction`. Dynamic, with a
bristle state integrated exactly by ``step``: :class:`DahlFriction` (equations (2)-(3)
of docs/theory.md) and :class:`LuGreFriction`.
"""

from __future__ import annotations

from .base import FrictionModel
from .coulomb import ViscousCoulombFriction
from .dahl import DahlFriction
from .lugre import LuGreFriction
from .viscous import ViscousFriction

__all__ = [
    "DahlFriction",
    "FrictionModel",
    "LuGreFriction",
    "ViscousCoulombFriction",
    "ViscousFriction",
]
