"""Inverse kinematics that converges on its last iteration onto a singular configuration
still refuses it (a survivor of the sampled mutation run, docs/mutation.md)."""

from __future__ import annotations

import numpy as np
import pytest

import opfric
from opfric.exceptions import KinematicSingularityError


def test_converging_on_the_last_iteration_onto_a_singularity_is_refused(pelican):
    """Elbow straight: the shoulder's offset of 1e-7 rad is one Newton step from the
    stretched target, taken as the only iteration allowed."""
    task = opfric.PositionTask(pelican, axes="xz")
    stretched = task.state(np.array([0.4, 0.0])).y
    with pytest.raises(KinematicSingularityError, match=r"\[0\.4"):
        task.inverse_kinematics(stretched, [0.4 + 1e-7, 0.0], max_iterations=1)
