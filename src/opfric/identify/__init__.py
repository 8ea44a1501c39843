"""Friction identification from a logged experiment, and the experiment to log.

:class:`FrictionLog` (a CSV log or an ``.npz`` trajectory), :func:`identify_friction`
(a model per joint with standard errors and residuals, :class:`FrictionFit`),
:func:`load_friction` (a friction file back to the model), and the designed excitation
(:class:`ExcitationDesign`, :func:`excitation_reference`, :func:`record_excitation`).
The method: docs/theory.md, "Identification".
"""

from __future__ import annotations

from .excitation import ExcitationDesign, excitation_reference
from .experiment import Recording, record_excitation
from .fit import FrictionFit, identify_friction
from .friction_file import load_friction, save_friction
from .log import FrictionLog
from .models import FIT_MODELS

__all__ = [
    "FIT_MODELS",
    "ExcitationDesign",
    "FrictionFit",
    "FrictionLog",
    "Recording",
    "excitation_reference",
    "identify_friction",
    "load_friction",
    "record_excitation",
    "save_friction",
]
