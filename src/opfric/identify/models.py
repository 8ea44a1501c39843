"""The one table of friction models a fit (and a friction file) knows, by name.

``"viscous-coulomb"`` (the static map of (17) in docs/theory.md), ``"dahl"`` ((2)-(3),
the observer's model) and ``"lugre"`` (with the Stribeck effect): their parameters in the
order files and tables list them, with units, and how to build the model from them.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType

from numpy.typing import ArrayLike

from ..exceptions import ChoiceError
from ..friction import DahlFriction, FrictionModel, LuGreFriction, ViscousCoulombFriction

__all__ = ["FIT_MODELS", "UNITS", "FitModel", "fit_model"]

#: unit of every parameter name
UNITS: Mapping[str, str] = MappingProxyType(
    {
        "sigma0": "N m/rad",
        "sigma1": "N m s/rad",
        "sigma2": "N m s/rad",
        "fc": "N m",
        "fs": "N m",
        "fv": "N m s/rad",
        "vs": "rad/s",
    }
)


@dataclass(frozen=True)
class FitModel:
    """One row of :data:`FIT_MODELS`.

    Attributes:
        name: the name fits, files and the command line use.
        short: its name in a sentence.
        label: what it is.
        parameters: its parameter names, in the order files and tables list them.
        build: ``build(params)`` -> the :class:`~opfric.friction.FrictionModel`.
    """

    name: str
    short: str
    label: str
    parameters: tuple[str, ...]
    build: Callable[[Mapping[str, ArrayLike]], FrictionModel]


def _lugre(p: Mapping[str, ArrayLike]) -> FrictionModel:
    return LuGreFriction(
        sigma0=p["sigma0"], sigma1=p["sigma1"], sigma2=p["sigma2"], fc=p["fc"], fs=p["fs"],
        vs=p["vs"],
    )  # fmt: skip


_ROWS = (
    FitModel(
        "viscous-coulomb",
        "viscous + Coulomb friction",
        "static viscous + Coulomb friction, the model of (17)",
        ("fc", "fv"),
        lambda p: ViscousCoulombFriction(fv=p["fv"], fc=p["fc"]),
    ),
    FitModel(
        "dahl",
        "Dahl friction",
        "Dahl friction (2)-(3), the observer's model",
        ("sigma0", "fc", "fv"),
        lambda p: DahlFriction(sigma0=p["sigma0"], fc=p["fc"], fv=p["fv"]),
    ),
    FitModel(
        "lugre",
        "LuGre friction",
        "LuGre friction (Stribeck effect, no bristle damping fitted)",
        ("sigma0", "sigma1", "sigma2", "fc", "fs", "vs"),
        _lugre,
    ),
)

#: every model by name
FIT_MODELS: Mapping[str, FitModel] = MappingProxyType({r.name: r for r in _ROWS})


def fit_model(name: str) -> FitModel:
    """The row of ``name``.

    Raises:
        ChoiceError: not in :data:`FIT_MODELS`.
    """
    if not isinstance(name, str) or name not in FIT_MODELS:
        raise ChoiceError("friction model", name, FIT_MODELS)
    return FIT_MODELS[name]
