"""Transpose-Jacobian regulation with the Dahl observer, against theory."""

from __future__ import annotations

import numpy as np
import pytest

import opfric
from opfric.control.certificate import observer_rate
from opfric.exceptions import GainError, InvalidInputError, SimulationSingularityError

from .pelican_setup import FRICTION, START, TARGET, controller, observer, plant

KP = 400.0  # [N/m], task-space stiffness (not the paper's Kp, which is an acceleration gain)
KV = [6.0, 1.0]  # [N m s/rad], joint damping


def _tj(robot, compensation, *, target=TARGET, max_condition=1e4):
    task = opfric.PositionTask(robot, axes="xz", max_condition=max_condition)
    ctrl = opfric.TransposeJacobianController(task, kp=KP, kv=KV, compensation=compensation)
    q0 = task.inverse_kinematics(START, [0.5, 1.5])
    ctrl.set_target(target, q_guess=[-q0[0], q0[1]] if target[0] < 0 else q0)
    return ctrl, q0


def test_with_the_observer_it_reaches_the_target_where_viscous_is_held(pelican):
    friction = plant()
    errors = {}
    for name, comp in (
        ("dahl", observer(friction)),
        ("viscous", opfric.ViscousCompensation(FRICTION["fv"])),
    ):
        ctrl, q0 = _tj(pelican, comp)
        traj = opfric.simulate(pelican, ctrl, friction=friction, q0=q0, duration=5.0)
        errors[name] = traj.metrics().final_error
        if name == "viscous":  # held: at rest, bristles inside their presliding range
            assert np.abs(traj.v[-1]).max() < 1e-6
            assert np.all(np.abs(traj.z[-1]) <= friction.presliding_length * (1 + 1e-9))
    assert errors["dahl"] < 1e-6
    assert errors["viscous"] > 1e-2


def test_observer_error_keeps_its_exponential_decay(pelican):
    """Fed the acceleration the law commands, the observer keeps (11): rate >= c2."""
    friction = plant()
    comp = observer(friction)
    ctrl, q0 = _tj(pelican, comp, target=START)
    z0 = 0.8 * friction.presliding_length * np.array([-1.0, 1.0])
    traj = opfric.simulate(pelican, ctrl, friction=friction, q0=q0, duration=0.3, z0=z0)
    err = np.linalg.norm(traj.z_hat - traj.z, axis=1)
    c2 = observer_rate(pelican.mass_matrix(q0), friction.sigma0, comp.k0)
    floor = err[len(err) // 2 :].max()
    decaying = np.arange(np.flatnonzero(err < 10 * floor)[0])
    slope = np.polyfit(traj.t[decaying], np.log(err[decaying]), 1)[0]
    assert -slope >= c2


def test_energy_does_not_increase_with_a_right_estimate(pelican):
    """With ztilde = 0, V = 1/2 qd'M qd + 1/2 ytilde'Kp ytilde has dV/dt = -qd'Kv qd."""
    friction = plant()
    ctrl, q0 = _tj(pelican, observer(friction))
    ctrl.dt = 2e-4
    traj = opfric.simulate(pelican, ctrl, friction=friction, q0=q0, duration=1.0, substeps=1)
    V = np.array(
        [
            0.5 * v @ pelican.mass_matrix(q) @ v + 0.5 * e @ ctrl.kp @ e
            for q, v, e in zip(traj.q, traj.v, traj.error, strict=True)
        ]
    )
    assert np.diff(V).max() <= 1e-6 * V[0]
    assert V[-1] < 1e-3 * V[0]


def test_it_reaches_a_target_that_resolved_acceleration_cannot(pelican):
    """From (0.345, 0) to (-0.345, 0): the resolved-acceleration law decouples the axes,
    keeps y2 = 0 and drives the tip through the shoulder, where det J = 0; the
    transpose-Jacobian law follows the gradient of ytilde'Kp ytilde in joint space and
    swings the arm round, well clear of the singularity."""
    friction = plant()
    target = [-START[0], START[1]]
    ra, q0 = controller(pelican, observer(friction), target=target, max_condition=100)
    ra.set_target(target, q_guess=[-q0[0], q0[1]])
    with pytest.raises(SimulationSingularityError):
        opfric.simulate(pelican, ra, friction=friction, q0=q0, duration=5.0)
    tj, _ = _tj(pelican, observer(friction), target=target, max_condition=100)
    # it ends on the other elbow branch: the elbow turns through pi, past the URDF's limit
    with pytest.warns(opfric.exceptions.JointLimitWarning, match="joint 'elbow' reached"):
        traj = opfric.simulate(pelican, tj, friction=friction, q0=q0, duration=5.0)
    assert abs(traj.q[-1, 1]) > np.pi
    assert traj.status == "complete"
    assert traj.metrics().final_error < 1e-6
    cond = [tj.task.condition_number(tj.task.state(q)) for q in traj.q[::10]]
    assert max(cond) < 100


def test_gains_are_checked(pelican):
    task = opfric.PositionTask(pelican, axes="xz")
    with pytest.raises(GainError, match="kv must be positive definite"):
        opfric.TransposeJacobianController(task, kp=100, kv=[1.0, -1.0])
    ctrl = opfric.TransposeJacobianController(task, kp=100, kv=1)
    with pytest.raises(InvalidInputError, match=r"set_target\(y_desired\) or set_reference"):
        ctrl.step(np.zeros(2), np.zeros(2))
    with pytest.raises(InvalidInputError, match="resolved-acceleration law"):
        opfric.certificate(ctrl, [0.5, 1.0])
