"""The one table of friction compensations by name: ``none``, ``viscous``, ``coulomb``,
``dahl``, ``lugre``.

Scenarios, ``opfric bench``, the diagnosis, the design and the command line all take a
compensation by name from here: its label (with the paper's equation number), what the
diagnosis says of it, and its factory, which builds the compensation from the
controller's friction model and, for an observer, its gain ``K0``. To add a compensation,
write its class and add one row to ``_ROWS``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import ChoiceError, InvalidInputError, WrongTypeError
from ..friction import DahlFriction, FrictionModel, LuGreFriction
from .compensation import (
    Compensation,
    NoCompensation,
    ViscousCompensation,
    ViscousCoulombCompensation,
)
from .dahl_observer import DahlObserver
from .lugre_observer import LuGreObserver

__all__ = [
    "COMPENSATIONS",
    "OBSERVERS",
    "PAPER_COMPENSATIONS",
    "CompensationEntry",
    "build_compensation",
    "compensation_entry",
    "compensation_label",
]


@dataclass(frozen=True)
class CompensationEntry:
    """One row of :data:`COMPENSATIONS`.

    Attributes:
        name: the name scenarios and the command line use.
        label: what it is, with the paper's equation number.
        observer: whether it estimates a friction state (and so needs ``k0``).
        paper: whether it is one of the four laws the paper compares.
        model: the friction model class its factory reads parameters from
            (:class:`~opfric.friction.FrictionModel` when any model with them will do).
        switching: whether its torque switches with ``sign(qd)`` (the diagnosis explains
            chattering by it).
        at_rest: for a static law, why its friction term cannot cancel a hold at rest (a
            phrase the diagnosis quotes); ``None`` for an observer.
        build: ``build(friction, k0)`` -> a fresh :class:`Compensation`.
    """

    name: str
    label: str
    observer: bool
    paper: bool
    model: type
    switching: bool
    at_rest: str | None
    build: Callable[[FrictionModel, ArrayLike | None], Compensation]


def _parameter(friction: FrictionModel, name: str, law: str) -> np.ndarray:
    params = friction.parameters
    key = "sigma2" if name == "fv" and "fv" not in params else name
    if key not in params:
        raise InvalidInputError(
            f"the {law} compensation needs {name} from the friction model; {friction!r} has "
            f"only {sorted(params)}"
        )
    return params[key]


def _needs_k0(k0: ArrayLike | None, law: str) -> ArrayLike:
    if k0 is None:
        raise InvalidInputError(f"the {law} observer needs its gain k0 (one per joint)")
    return k0


def _dahl(friction: FrictionModel, k0: ArrayLike | None) -> Compensation:
    if isinstance(friction, DahlFriction):
        model = friction
    else:
        model = DahlFriction(
            sigma0=_parameter(friction, "sigma0", "dahl"),
            fc=_parameter(friction, "fc", "dahl"),
            fv=_parameter(friction, "fv", "dahl"),
        )
    return DahlObserver(model, k0=_needs_k0(k0, "dahl"))


def _lugre(friction: FrictionModel, k0: ArrayLike | None) -> Compensation:
    if not isinstance(friction, LuGreFriction):
        raise WrongTypeError("friction of the lugre observer", friction, "LuGreFriction")
    return LuGreObserver(friction, k0=_needs_k0(k0, "lugre"))


def _none(friction: FrictionModel, k0: ArrayLike | None) -> Compensation:
    return NoCompensation()


def _viscous(friction: FrictionModel, k0: ArrayLike | None) -> Compensation:
    return ViscousCompensation(_parameter(friction, "fv", "viscous"))


def _coulomb(friction: FrictionModel, k0: ArrayLike | None) -> Compensation:
    return ViscousCoulombCompensation(
        _parameter(friction, "fv", "coulomb"), _parameter(friction, "fc", "coulomb")
    )


_ROWS = (
    CompensationEntry(
        "none", "plain law, no friction terms", observer=False, paper=True,
        model=FrictionModel, switching=False,
        at_rest="the law has no friction term to cancel it", build=_none,
    ),
    CompensationEntry(
        "viscous", "(18) viscous only", observer=False, paper=True, model=FrictionModel,
        switching=False, at_rest="the law's only friction term, Fv qd, vanishes at rest",
        build=_viscous,
    ),
    CompensationEntry(
        "coulomb", "(17) viscous + Coulomb", observer=False, paper=True, model=FrictionModel,
        switching=True, at_rest="Fc sign(qd) is 0 at rest, sign(0) = 0", build=_coulomb,
    ),
    CompensationEntry(
        "dahl", "(7)-(9) Dahl observer", observer=True, paper=True, model=DahlFriction,
        switching=False, at_rest=None, build=_dahl,
    ),
    CompensationEntry(
        "lugre", "LuGre observer (beyond the paper)", observer=True, paper=False,
        model=LuGreFriction, switching=False, at_rest=None, build=_lugre,
    ),
)  # fmt: skip

#: every compensation by name, in the order tables list them
COMPENSATIONS: Mapping[str, CompensationEntry] = MappingProxyType({r.name: r for r in _ROWS})
#: the four laws of the paper's comparison: the plain law, (18), (17) and (7)-(9)
PAPER_COMPENSATIONS: tuple[str, ...] = tuple(r.name for r in _ROWS if r.paper)
#: the laws with a friction state observer
OBSERVERS: tuple[str, ...] = tuple(r.name for r in _ROWS if r.observer)


def compensation_entry(name: str) -> CompensationEntry:
    """The row of compensation ``name``.

    Raises:
        ChoiceError: ``name`` is not in :data:`COMPENSATIONS`.
    """
    if not isinstance(name, str) or name not in COMPENSATIONS:
        raise ChoiceError("compensation", name, COMPENSATIONS)
    return COMPENSATIONS[name]


def build_compensation(
    name: str, friction: FrictionModel, *, k0: ArrayLike | None = None
) -> Compensation:
    """A fresh compensation ``name`` built from the controller's ``friction`` model.

    Raises:
        ChoiceError: ``name`` is not in :data:`COMPENSATIONS`.
        WrongTypeError: ``friction`` is not a friction model (or not the one the law
            needs).
        InvalidInputError: an observer without ``k0``, or a model that lacks a parameter.
    """
    entry = compensation_entry(name)
    if not isinstance(friction, FrictionModel):
        raise WrongTypeError("friction", friction, "FrictionModel (e.g. opfric.DahlFriction)")
    return entry.build(friction, k0)


def compensation_label(name: str) -> str:
    """The label of compensation ``name`` (e.g. ``"(17) viscous + Coulomb"``)."""
    return compensation_entry(name).label
