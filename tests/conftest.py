"""Robots are loaded once per session, from files on disk (no network)."""

from __future__ import annotations

import os

import numpy as np
import pytest

import opfric
import opfric._warnings
from opfric import Robot

# `make mutation` (docs/mutation.md): mutmut calls each mutated function through a
# trampoline in its own package, a frame outside opfric that opfric's warn() would take for
# the user's line. Under mutmut those frames count as opfric's, so that the tests of where a
# warning points still hold.
if "MUTANT_UNDER_TEST" in os.environ:
    _TRAMPOLINE = os.path.join("mutmut", "mutation", "trampoline.py")
    _inside_opfric = opfric._warnings._inside_package

    def _inside_opfric_or_trampoline(filename: str) -> bool:
        return _inside_opfric(filename) or filename.endswith(_TRAMPOLINE)

    opfric._warnings._inside_package = _inside_opfric_or_trampoline


@pytest.fixture(scope="session")
def pelican() -> Robot:
    return opfric.load_robot("pelican")


@pytest.fixture(scope="session")
def ur5() -> Robot:
    return opfric.load_robot("ur5")


@pytest.fixture(scope="session")
def kinova() -> Robot:
    """A 6-DOF arm whose joints 1, 4 and 6 are continuous (nq = 9 > nv = 6)."""
    return opfric.load_robot("kinova", tip="j2s6s200_end_effector")


@pytest.fixture(scope="session")
def z1_3dof() -> Robot:
    """Unitree Z1 with its wrist and gripper locked: a 3-DOF arm for a position task."""
    return opfric.load_robot(
        "z1",
        tip="link06",
        locked_joints={"joint4": 0.3, "joint5": -0.2, "joint6": 0.1, "jointGripper": 0.0},
    )


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261214)
