"""Closed-loop behaviour against theory: the paper's experiment, observer decay, V."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import opfric
from opfric.control.certificate import certificate, observer_rate
from opfric.exceptions import SimulationError

from .pelican_setup import FRICTION, START, TARGET, controller, observer, plant
from .ur5_setup import ur5_case


@pytest.fixture(scope="module")
def dahl_run(pelican):
    friction = plant()
    ctrl, q0 = controller(pelican, observer(friction))
    return opfric.simulate(pelican, ctrl, friction=friction, q0=q0, duration=6.0)


def test_dahl_observer_reaches_the_target(dahl_run):
    assert dahl_run.status == "complete"
    assert dahl_run.metrics().final_error < 1e-4
    # the observer really estimated a non-trivial friction state, and it is right
    assert np.abs(dahl_run.z).max() > 0.5e-3
    assert np.abs(dahl_run.z_hat[-1] - dahl_run.z[-1]).max() < 1e-8


def test_viscous_compensation_is_held_off_target_by_presliding(pelican):
    friction = plant()
    ctrl, q0 = controller(pelican, opfric.ViscousCompensation(FRICTION["fv"]))
    traj = opfric.simulate(pelican, ctrl, friction=friction, q0=q0, duration=6.0)
    m = traj.metrics()
    assert m.rel_err[0] > 0.05  # held off the target by more than 5 % on y1
    assert m.final_error > 1e-2
    # at rest, and held by bristles inside their presliding bound |z| <= fc / sigma0
    assert np.abs(traj.v[-1]).max() < 1e-6
    bound = np.array(FRICTION["fc"]) / np.array(FRICTION["sigma0"])
    assert np.all(np.abs(traj.z[-1]) <= bound * (1 + 1e-9))
    # the hold is the balance Kp ytilde = J M^-1 Sigma0 z (docs/theory.md,
    # 'Static laws (17) and (18)'): check it
    task = ctrl.task
    q_end = traj.q[-1]
    J = task.jacobian(q_end)
    rhs = J @ np.linalg.solve(pelican.mass_matrix(q_end), friction.sigma0 * traj.z[-1])
    np.testing.assert_allclose(ctrl.kp @ traj.error[-1], rhs, rtol=1e-3, atol=1e-6)


@pytest.mark.parametrize(("dt", "where"), [(1e-3, "start"), (1e-4, "start"), (1e-4, "target")])
def test_observer_error_decays_at_least_at_the_proven_rate(pelican, dt, where):
    """|z_hat - z| decays at >= c2 until it meets the sampling floor (which is O(dt)).

    ``where = "start"`` regulates at the start pose with a wrong initial estimate;
    ``"target"`` makes the paper's move at the same time.
    """
    friction = plant()
    comp = observer(friction)
    ctrl, q0 = controller(pelican, comp, dt=dt, target=START if where == "start" else TARGET)
    # simulate() starts z_hat at 0: start the plant's z away from it instead
    z0 = 0.8 * friction.presliding_length * np.array([-1.0, 1.0])
    traj = opfric.simulate(pelican, ctrl, friction=friction, q0=q0, duration=0.3, z0=z0)
    err = np.linalg.norm(traj.z_hat - traj.z, axis=1)
    c2 = min(observer_rate(pelican.mass_matrix(q), friction.sigma0, comp.k0) for q in traj.q[::10])
    assert c2 == pytest.approx(certificate(ctrl, traj.q[0]).c2, rel=0.05)
    floor = err[len(err) // 2 :].max()
    assert floor < 0.02 * err[0]  # the error did decay, to a floor far below the start
    decaying = np.arange(np.flatnonzero(err < 10 * floor)[0])
    t = traj.t[decaying]
    slope = np.polyfit(t, np.log(err[decaying]), 1)[0]
    assert -slope >= c2, (slope, c2)
    # and pointwise: |ztilde(t)| <= sqrt(kappa) |ztilde(0)| exp(-c2 t), kappa of Sigma0 K0^-1
    ratio = friction.sigma0 / comp.k0
    c1 = np.sqrt(ratio.max() / ratio.min()) * err[0]
    assert np.all(err[decaying] <= c1 * np.exp(-c2 * t))


@pytest.mark.parametrize("presliding", [1e-3, 1e-4])
def test_exact_observer_update_is_stable_at_1ms(pelican, presliding):
    friction = plant(presliding)
    ctrl, q0 = controller(pelican, observer(friction))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        traj = opfric.simulate(pelican, ctrl, friction=friction, q0=q0, duration=4.0)
    margin = [w for w in caught if issubclass(w.category, opfric.control.MarginWarning)]
    # 0.1 mrad: the elbow's observer correction per sample passes its limit, and says so
    assert len(margin) == (1 if presliding == 1e-4 else 0)
    assert traj.status == "complete"
    assert traj.metrics().final_error < 3e-3
    assert np.abs(traj.v).max() > 2.0  # fast enough that forward Euler would diverge


def test_forward_euler_observer_diverges_at_1ms(pelican):
    """Forward Euler of (8) is unstable once Ts Psi_i > 2, i.e. |qd_i| > 2 fc/(sigma0 Ts).

    The estimate then grows without bound (the true |z| never exceeds fc / sigma0);
    whether the arm survives it, held by the torque limits, or the run stops, is chance.
    """
    friction = plant(1e-3)
    ctrl, q0 = controller(pelican, observer(friction, method="euler"))
    try:
        # the blown-up estimate saturates the torque and throws the arm about: both said
        with (
            np.errstate(over="ignore", invalid="ignore"),
            pytest.warns(opfric.exceptions.SaturationWarning),
            pytest.warns(opfric.exceptions.JointLimitWarning),
        ):
            traj = opfric.simulate(pelican, ctrl, friction=friction, q0=q0, duration=4.0)
    except SimulationError as exc:
        traj = exc.trajectory
    bound = friction.presliding_length
    z_hat = np.abs(np.nan_to_num(traj.z_hat, nan=np.inf))
    assert np.all(np.abs(traj.z) <= bound * (1 + 1e-9))
    blown = np.flatnonzero((z_hat > 1e6 * bound).any(axis=1))
    assert blown.size, z_hat.max()
    # it blew up after the arm moved faster than 2 fc / (sigma0 Ts) = 2 rad/s
    speed_limit = ctrl.compensation.euler_speed_limit(ctrl.dt)
    np.testing.assert_allclose(speed_limit, 2.0)
    assert (np.abs(traj.v[: blown[0]]) > speed_limit).any()
    # the exact update, same loop: the estimate stays within the physical bound
    exact, _ = controller(pelican, observer(friction))
    ok = opfric.simulate(pelican, exact, friction=friction, q0=q0, duration=4.0)
    assert np.abs(ok.z_hat).max() < 1.1 * bound.max()


def test_lyapunov_function_does_not_increase(pelican):
    """V = 1/2 |J qd|^2 + 1/2 ytilde' Kp ytilde + alpha/2 ztilde' Sigma0 K0^-1 ztilde."""
    friction = plant()
    comp = observer(friction)
    ctrl, q0 = controller(pelican, comp, dt=1e-4)
    z_off = 0.5 * friction.presliding_length * np.array([1.0, -1.0])
    traj = opfric.simulate(
        pelican, ctrl, friction=friction, q0=q0, duration=1.0, z0=z_off, substeps=1
    )
    sample = traj.q[::50]
    certs = [certificate(ctrl, q) for q in sample]
    alpha = 1.5 * max(c.alpha_min for c in certs)
    assert all(c.q_positive_definite for c in (certificate(ctrl, q, alpha=alpha) for q in sample))
    task = ctrl.task
    V = np.empty(len(traj))
    weights = friction.sigma0 / comp.k0
    for k in range(len(traj)):
        ydot = task.jacobian(traj.q[k]) @ traj.v[k]
        e = traj.error[k]
        zt = traj.z_hat[k] - traj.z[k]
        V[k] = 0.5 * ydot @ ydot + 0.5 * e @ ctrl.kp @ e + 0.5 * alpha * zt @ (weights * zt)
    increase = np.diff(V).max()
    assert V[-1] < 0.05 * V[0]
    assert increase <= 1e-6 * V[0], increase


def test_ur5_pose_regulation_with_dahl_friction(ur5):
    ctrl, friction, q0, _ = ur5_case(ur5)
    traj = opfric.simulate(ur5, ctrl, friction=friction, q0=q0, duration=4.0)
    e = traj.error[-1]
    assert np.abs(e[:3]).max() < 1e-4
    assert np.abs(e[3:]).max() < 1e-3
