"""The designed excitation, and the experiment's log."""

from __future__ import annotations

import numpy as np
import pytest

from opfric.exceptions import InvalidInputError
from opfric.identify import ExcitationDesign, excitation_reference
from opfric.identify.excitation import program_duration

from .identify_setup import COUNTS, STEP, pelican_recording, robot


def test_the_reference_is_smooth_at_rest_at_both_ends_and_reaches_every_speed():
    design = ExcitationDesign()
    ref = excitation_reference(robot("ur5"), design, centre=np.full(6, 0.3))
    assert np.all(ref.rates[0] == 0) and np.all(ref.rates[-1] == 0)
    np.testing.assert_allclose(ref.angles[-1], 0.3, atol=1e-12)
    dt = ref.t[1] - ref.t[0]
    # the rates are the angles' derivative and the accelerations the rates' (no jumps)
    np.testing.assert_allclose(np.gradient(ref.angles, dt, axis=0)[1:-1], ref.rates[1:-1],
                               atol=2e-3)  # fmt: skip
    wave = max(design.oscillations) / 2 * (2 * np.pi * design.oscillation_hz) ** 2
    assert np.abs(ref.accelerations).max() <= max(design.max_acceleration, wave) * (1 + 1e-9)
    for j in range(6):
        for s in design.speeds:  # held for a while at each speed, both ways
            for sign in (1, -1):
                held = np.abs(ref.rates[:, j] - sign * s) < 1e-12
                assert held.sum() * dt > 0.2 * design.leg_time, (j, s, sign)
    assert ref.duration == pytest.approx(max(program_duration(design, j) for j in range(6))
                                         + design.dwell, abs=dt)  # fmt: skip


def test_a_range_beyond_the_joint_limits_is_refused():
    with pytest.raises(InvalidInputError, match=r"joint 'elbow_joint' spans .* outside its limits"):
        excitation_reference(robot("ur5"), centre=[0, 0, 3.0, 0, 0, 0])


def test_the_design_checks_its_numbers():
    with pytest.raises(InvalidInputError, match="speeds must be positive"):
        ExcitationDesign(speeds=(0.1, -1.0))
    with pytest.raises(InvalidInputError, match=r"min_sweep = 1\.0 exceeds max_sweep = 0\.4"):
        ExcitationDesign(min_sweep=1.0)


def test_the_log_is_quantised_like_the_encoder_with_noisy_torques():
    rec = pelican_recording()
    counts = rec.log.q / STEP
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)
    assert np.abs(rec.log.q - rec.trajectory.q).max() <= STEP / 2 * (1 + 1e-9)
    noise = rec.log.tau - rec.trajectory.tau
    np.testing.assert_allclose(noise.std(axis=0), rec.torque_noise, rtol=0.05)
    assert COUNTS == 655_360
