"""Friction-model behaviour that mutation testing (docs/mutation.md) found unchecked.

Every expected value is written from the models' equations (docs/theory.md, (2)-(3), and
LuGre), with parameters whose joints differ, so that a mix-up of joints or of a ratio
shows.
"""

from __future__ import annotations

import numpy as np
import pytest

from opfric.exceptions import GainError, ShapeError
from opfric.friction import (
    DahlFriction,
    FrictionModel,
    LuGreFriction,
    ViscousCoulombFriction,
    ViscousFriction,
)
from opfric.friction.base import MAX_JOINTS, PARAMETER_MAX, PARAMETER_MIN

SIGMA0 = np.array([1500.0, 200.0])  # [N m/rad]
FC = np.array([1.5, 0.8])  # [N m]
FV = np.array([0.5, 0.1])  # [N m s/rad]

STEADY_MODELS = {
    "viscous": ViscousFriction(FV),
    "viscous_coulomb": ViscousCoulombFriction(FV, FC),
    "dahl": DahlFriction(SIGMA0, FC, FV),
    "lugre": LuGreFriction(SIGMA0, [2.0, 1.0], FV, FC, [2.0, 1.2], [0.05, 0.1]),
}


def test_dahl_psi_is_sigma0_over_fc_times_the_speed() -> None:
    """``Psi(v) = diag(sigma0_i / fc_i |v_i|)`` of (2), both signs of v."""
    model = DahlFriction(SIGMA0, FC, FV)
    v = np.array([-0.3, 2.0])  # [rad/s]
    np.testing.assert_allclose(model.psi(v), SIGMA0 / FC * np.abs(v), rtol=1e-15)
    z = np.array([4e-4, -1e-3])  # [rad]
    np.testing.assert_allclose(model.state_rate(z, v), v - model.psi(v) * z, rtol=1e-15)


@pytest.mark.parametrize("kind", sorted(STEADY_MODELS))
def test_no_sliding_torque_at_rest(kind: str) -> None:
    """At ``v = 0`` nothing slides: the steady sliding torque is 0 (``sign(0) = 0``), on
    each joint, and it is odd in ``v``."""
    model: FrictionModel = STEADY_MODELS[kind]
    np.testing.assert_array_equal(model.steady_state(np.zeros(2)), np.zeros(2))
    v = np.array([0.7, -0.02])  # [rad/s]
    np.testing.assert_allclose(model.steady_state(-v), -model.steady_state(v), rtol=1e-15)


def test_viscous_coulomb_friction_takes_no_viscous_term():
    model = ViscousCoulombFriction(0.0, FC)
    np.testing.assert_array_equal(model.fv, [0.0, 0.0])
    np.testing.assert_allclose(model.force(np.zeros(0), np.array([0.2, -1.0])), [1.5, -0.8])


def test_lugre_scalars_broadcast_to_n_joints():
    model = LuGreFriction(1000.0, 1.0, 0.1, 1.0, 1.5, 0.05, n_joints=3)
    assert model.n_joints == model.state_dim == 3
    np.testing.assert_array_equal(model.fs, [1.5, 1.5, 1.5])


@pytest.mark.parametrize("method", ["force", "step"])
@pytest.mark.parametrize(
    "base", [ViscousFriction, ViscousCoulombFriction, DahlFriction], ids=lambda c: c.__name__
)
def test_a_subclass_with_its_own_force_or_step_is_not_compiled(base, method):
    """The compiled plant step knows the maths of the built-in models only: a subclass that
    replaces either ``force`` or ``step`` must run the NumPy path (no kernel spec)."""

    def replaced(self, *args):
        return getattr(base, method)(self, *args)

    sub = type(f"Own{method.title()}", (base,), {method: replaced})
    args = {ViscousFriction: (FV,), ViscousCoulombFriction: (FV, FC)}.get(base, (SIGMA0, FC, FV))
    assert base(*args).kernel_spec() is not None
    assert sub(*args).kernel_spec() is None


def test_a_vector_of_another_length_is_named_against_n_joints():
    with pytest.raises(ShapeError, match=r"a scalar or \(3,\) as n_joints"):
        ViscousFriction([0.1, 0.2], n_joints=3)
    with pytest.raises(ShapeError, match=r"a scalar or \(2,\) as sigma0"):
        DahlFriction([1.0, 2.0], [1.0, 1.0, 1.0], 0.0)


@pytest.mark.parametrize(
    "bad", [[], [[1.0, 2.0], [3.0, 4.0]], [[1.0]]], ids=["empty", "2x2", "1x1"]
)
def test_a_parameter_is_a_scalar_or_a_non_empty_vector(bad):
    with pytest.raises(ShapeError, match="a scalar or a non-empty 1-D vector"):
        DahlFriction(bad, 1.0, 0.0)


def test_the_parameter_range_includes_its_ends():
    model = DahlFriction(PARAMETER_MAX, PARAMETER_MIN, PARAMETER_MAX)
    assert model.sigma0[0] == PARAMETER_MAX
    assert model.fc[0] == PARAMETER_MIN
    with pytest.raises(GainError, match="at most"):
        DahlFriction(PARAMETER_MAX * (1 + 1e-15), 1.0, 0.0)
    with pytest.raises(GainError, match="at least"):
        DahlFriction(1.0, PARAMETER_MIN * (1 - 1e-15), 0.0)


def test_at_most_max_joints_joints():
    assert ViscousFriction(np.ones(MAX_JOINTS)).n_joints == MAX_JOINTS
    with pytest.raises(ShapeError, match=f"at most {MAX_JOINTS} joints"):
        ViscousFriction(np.ones(MAX_JOINTS + 1))


@pytest.mark.parametrize("kind", sorted(STEADY_MODELS))
def test_a_friction_models_repr_rebuilds_it(kind):
    model = STEADY_MODELS[kind]
    names = {type(m).__name__: type(m) for m in STEADY_MODELS.values()}
    rebuilt = eval(repr(model), names)
    assert type(rebuilt) is type(model)
    assert rebuilt.parameters.keys() == model.parameters.keys()
    for name, value in model.parameters.items():
        np.testing.assert_array_equal(rebuilt.parameters[name], value)
