"""Robots are loaded once per session, from files on disk (no network)."""

from __future__ import annotations

import numpy as np
import pytest

import opfric
from opfric import Robot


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
