"""A posture's bad inputs are named in its errors (q_rest, kp, kv), each with what works."""

from __future__ import annotations

import pytest

import opfric
from opfric.exceptions import GainError, NonFiniteError, ShapeError, WrongTypeError


@pytest.mark.parametrize(
    ("q_rest", "error", "message"),
    [
        ([float("nan"), 0.0], NonFiniteError, r"q_rest must be finite; got \[nan, 0\.0\]"),
        ([[1.0, 2.0], [3.0]], ShapeError, r"q_rest has a ragged nesting; expected a 1-D vector"),
        ("ab", WrongTypeError, r"q_rest must be a 1-D vector of numbers; got str 'ab'"),
        ([[1.0, 2.0]], ShapeError, r"q_rest .*\(1, 2\).*a 1-D vector"),
    ],
)
def test_a_bad_rest_configuration_is_named(q_rest, error, message):
    with pytest.raises(error, match=message):
        opfric.Posture(q_rest, kp=1.0, kv=1.0)


@pytest.mark.parametrize("gain", ["kp", "kv"])
def test_a_negative_posture_gain_is_named(gain):
    gains = {"kp": 1.0, "kv": 1.0, gain: -1.0}
    with pytest.raises(GainError, match=rf"^{gain} must be positive .*; got \[-1\.0\]"):
        opfric.Posture([0.0, 0.0], **gains)
