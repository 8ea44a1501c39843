"""The one table of friction compensations by name: ``none``, ``viscous``, ``coulomb``,
``dahl``, ``lugre``.

Scenarios, ``opfric bench``, the diagnosis, the design and the command line all take a
compensation by name from here: its label (with the paper's equation number) and its
factory, which builds the compensation from the controller's friction model and, for an
observer, its gain ``K0``. To add a compensation, write its class and add one row.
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

__all__ = ["COMPENSATIONS", "CompensationEntry", "build_compensation", "compensation_label"]


@dataclass(frozen=True)
class CompensationEntry:
    """One row of :data:`COMPENSATIONS`.

    Attributes:
        name: the name scenarios and the command line use.
        label: what it is, with the paper's equation number.
        observer: whether it estimates a friction state (and so needs ``k0``).
        build: ``build(friction, k0)`` -> a fresh :class:`Compensation`.
    """

    name: str
    label: str
    observer: bool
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


_ROWS = (
    CompensationEntry(
        "none", "plain law, no friction terms", False, lambda f, k0: NoCompensation()
    ),
    CompensationEntry(
        "viscous",
        "(18) viscous only",
        False,
        lambda f, k0: ViscousCompensation(_parameter(f, "fv", "viscous")),
    ),
    CompensationEntry(
        "coulomb",
        "(17) viscous + Coulomb",
        False,
        lambda f, k0: ViscousCoulombCompensation(
            _parameter(f, "fv", "coulomb"), _parameter(f, "fc", "coulomb")
        ),
    ),
    CompensationEntry("dahl", "(7)-(9) Dahl observer", True, _dahl),
    CompensationEntry("lugre", "LuGre observer (beyond the paper)", True, _lugre),
)

#: every compensation by name, in the order tables list them
COMPENSATIONS: Mapping[str, CompensationEntry] = MappingProxyType({r.name: r for r in _ROWS})


def _entry(name: str) -> CompensationEntry:
    if not isinstance(name, str) or name not in COMPENSATIONS:
        raise ChoiceError("compensation", name, COMPENSATIONS)
    return COMPENSATIONS[name]


def build_compensation(
    name: str, friction: FrictionModel, *, k0: ArrayLike | None = None
) -> Compensation:
    """A fresh compensation ``name`` built from the controller's ``friction`` model.

    Raises:
        ChoiceError: ``name`` is not in :data:`COMPENSATIONS`.
        InvalidInputError: an observer without ``k0``, or a model that lacks a parameter.
    """
    return _entry(name).build(friction, k0)


def compensation_label(name: str) -> str:
    """The label of compensation ``name`` (e.g. ``"(17) viscous + Coulomb"``)."""
    return _entry(name).label
