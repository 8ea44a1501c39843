"""End to end (issue 13): on every arm of the suite, the designed Dahl-observer loop reaches
a target 0.3 rad per joint away in 5 s, on the design's friction (1e-4) and on a plant whose
friction is drawn +-20 % around it (1e-3), with no margin warning and under 2 % of samples
clipped."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

import opfric
from opfric.control import MarginWarning
from opfric.design import default_design

from .design_setup import ARMS, arm, mismatched, move_case

DURATION = 5.0  # [s]


@pytest.fixture(scope="module")
def urdf_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("design_arms")


def _errors(task: opfric.Task, traj: opfric.Trajectory) -> tuple[float, float]:
    """Final position error [m] and orientation error [rad] (0 for a position task)."""
    e = traj.error[-1]
    if isinstance(task, opfric.PoseTask):
        return float(np.linalg.norm(e[:3])), float(np.linalg.norm(e[3:]))
    return float(np.linalg.norm(e)), 0.0


@pytest.mark.parametrize("name", list(ARMS))
def test_designed_loop_reaches_the_target(name: str, urdf_dir: Path) -> None:
    robot, task, friction = arm(name, urdf_dir)
    design = default_design(robot, task, friction, dt=1e-3)
    q0, goal = move_case(robot, task)
    for plant, tol in ((friction, 1e-4), (mismatched(friction, seed=1), 1e-3)):
        ctrl = design.controller("dahl")
        ctrl.set_target(task.output(goal), q_guess=goal)
        with warnings.catch_warnings():
            warnings.simplefilter("error", MarginWarning)
            traj = opfric.simulate(robot, ctrl, friction=plant, q0=q0, duration=DURATION)
        position, orientation = _errors(task, traj)
        assert traj.status == "complete"
        assert position < tol, (name, plant, position)
        assert orientation < tol, (name, plant, orientation)
        assert traj.metrics().saturated_fraction < 0.02
