"""The paper's experiment on the bundled Pelican, shared by the closed-loop tests."""

from __future__ import annotations

import numpy as np

import opfric
from opfric.robot import bundled_robot_data

DATA = bundled_robot_data("pelican")
EXP = DATA["experiment"]
FRICTION = DATA["friction"]
START, TARGET = EXP["start"], EXP["target"]


def plant(presliding: float | None = None) -> opfric.DahlFriction:
    """The assumed Dahl friction of docs/pelican.md (optionally another presliding length)."""
    fc = np.array(FRICTION["fc"])
    sigma0 = np.array(FRICTION["sigma0"]) if presliding is None else fc / presliding
    return opfric.DahlFriction(sigma0=sigma0, fc=fc, fv=FRICTION["fv"])


def controller(robot, compensation, *, dt=1e-3, max_condition=1e4, target=TARGET):
    task = opfric.PositionTask(robot, axes="xz", max_condition=max_condition)
    ctrl = opfric.ResolvedAccelerationController(
        task, kp=EXP["kp"], kv=EXP["kv"], compensation=compensation, dt=dt
    )
    q0 = task.inverse_kinematics(START, [0.5, 1.5])
    ctrl.set_target(target, q_guess=q0)
    return ctrl, q0


def observer(friction: opfric.DahlFriction, method: str = "exact") -> opfric.DahlObserver:
    return opfric.DahlObserver(friction, k0=EXP["k0"], method=method)
