"""The shared input checks: anything that is not real numbers is an OpfricError."""

from __future__ import annotations

import numpy as np
import pytest

import opfric
from opfric._validation import gain_matrix, integer, per_joint, positive_scalar, real_array
from opfric.exceptions import GainError, NonFiniteError, OpfricError, ShapeError, WrongTypeError

NOT_NUMBERS = [
    ("ab", WrongTypeError),
    ("1.5", WrongTypeError),  # NumPy would read it as 1.5
    (True, WrongTypeError),  # and this as 1.0
    (None, WrongTypeError),
    (1 + 2j, WrongTypeError),
    ([1.0, 2j], WrongTypeError),
    ([[1.0], [1.0, 2.0]], ShapeError),
    ([[1.0, 2.0], 3.0], ShapeError),
    (10**400, NonFiniteError),
    ([10**400, 1.0], NonFiniteError),
    (np.datetime64("2020-01-01"), WrongTypeError),
    (object(), WrongTypeError),
    ({"a": 1}, WrongTypeError),
    (b"ab", WrongTypeError),
    ([None, 1.0], WrongTypeError),
    (np.array([1, None], dtype=object), WrongTypeError),
]


@pytest.mark.parametrize(
    ("value", "error"), NOT_NUMBERS, ids=[repr(v)[:20] for v, _ in NOT_NUMBERS]
)
def test_real_array_refuses_what_is_not_real_numbers(value, error):
    with pytest.raises(error) as info:
        real_array("x", value, "a vector of numbers")
    assert isinstance(info.value, OpfricError)
    assert str(info.value).startswith("x ")


def test_real_array_accepts_numbers():
    np.testing.assert_array_equal(real_array("x", [1, 2.5], "v"), [1.0, 2.5])
    np.testing.assert_array_equal(real_array("x", np.float32(2.0), "v"), 2.0)
    np.testing.assert_array_equal(real_array("x", np.array([1, 2], dtype=object), "v"), [1, 2])
    assert real_array("x", np.int64(3), "v").dtype == np.float64


def test_gains_that_are_ragged_or_strings(pelican):
    with pytest.raises(ShapeError, match="kp has a ragged nesting; expected a scalar, a"):
        gain_matrix("kp", [[1], [1, 2]], 2)
    with pytest.raises(WrongTypeError, match="kv must be a scalar, a \\(2,\\) diagonal"):
        gain_matrix("kv", "abc", 2)
    task = opfric.PositionTask(pelican, axes="xz")
    with pytest.raises(ShapeError, match="kp has a ragged nesting"):
        opfric.ResolvedAccelerationController(task, kp=[[1], [1, 2]], kv=1)


def test_per_joint_k0_that_is_a_string(pelican):
    plant = opfric.DahlFriction([1500.0, 500.0], [1.5, 0.5], [0.5, 0.1])
    with pytest.raises(WrongTypeError, match="k0 must be a number or a vector of numbers; got str"):
        opfric.DahlObserver(plant, k0="abc")
    with pytest.raises(NonFiniteError, match="k0 must be finite"):
        per_joint("k0", [np.nan, 1.0], 2)


def test_positive_scalar():
    assert positive_scalar("dt", np.array(1e-3)) == 1e-3
    assert positive_scalar("noise", 0, allow_zero=True) == 0.0
    for bad in ("1e-3", True, [1e-3], None, 1 + 0j, 10**400, np.nan, -1.0, 0.0):
        with pytest.raises(GainError, match="dt must be a positive number"):
            positive_scalar("dt", bad)


def test_integer():
    assert integer("n", np.int64(3), minimum=1) == 3
    for bad in (True, 2.0, "2", 0, None):
        with pytest.raises(GainError, match=r"n must be an integer >= 1"):
            integer("n", bad, minimum=1)
    with pytest.raises(GainError, match=r"n must be an integer in \[1, 5\]; got 6"):
        integer("n", 6, minimum=1, maximum=5)


def test_messages_stay_short_whatever_the_value():
    with pytest.raises(GainError) as info:
        positive_scalar("dt", "a" * 5000)
    assert "(5000 characters)" in str(info.value)
    assert len(str(info.value)) < 200
