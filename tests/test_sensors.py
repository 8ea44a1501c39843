"""Sensor options are checked when the sensor is built, not when a run first uses them."""

from __future__ import annotations

import numpy as np
import pytest

import opfric
from opfric.exceptions import ChoiceError, GainError


@pytest.mark.parametrize("seed", [-1, -(10**30), 2.5, "a", True, np.nan, [1, 2]])
def test_a_seed_that_numpy_would_refuse_later_is_refused_now(seed):
    with pytest.raises(GainError, match="seed must be an integer >= 0"):
        opfric.EncoderSensor(seed=seed)


@pytest.mark.parametrize("seed", [None, 0, 12345, 10**30, np.int64(7)])
def test_valid_seeds_run(pelican, seed):
    sensor = opfric.EncoderSensor(seed=seed, noise_counts=0.5)
    q, v = np.array([0.3, 1.0]), np.zeros(2)
    sensor.reset(pelican, q, v, 1e-3)
    q_meas, _ = sensor.measure(q, v)
    counts = q_meas / sensor.resolution
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)  # quantised to counts


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"counts_per_rev": 0.5}, "counts_per_rev must be at least 1 count per revolution"),
        ({"counts_per_rev": "4096"}, "counts_per_rev must be a positive number; got '4096'"),
        ({"counts_per_rev": 10**400}, "counts_per_rev must be a positive number"),
        ({"cutoff_hz": 0.0}, "cutoff_hz must be a positive number; got 0.0"),
        ({"noise_counts": -1.0}, "noise_counts must be a non-negative number; got -1.0"),
        ({"noise_counts": object()}, "noise_counts must be a non-negative number"),
        ({"noise_counts": np.inf}, "noise_counts must be a non-negative number; got inf"),
    ],
)
def test_numbers_out_of_range(options, message):
    with pytest.raises(GainError, match=message):
        opfric.EncoderSensor(**options)


def test_velocity_estimate_must_be_a_name():
    with pytest.raises(ChoiceError, match=r"unknown velocity estimate \['backward'\]"):
        opfric.EncoderSensor(velocity=["backward"])  # type: ignore[arg-type]
