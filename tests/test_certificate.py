"""The stability certificate against its formulas, computed independently."""

from __future__ import annotations

import numpy as np
import pytest

import opfric
from opfric.control.certificate import sharp_observer_rate
from opfric.exceptions import InvalidInputError

from . import pelican_closed_form as cf
from .pelican_setup import FRICTION, controller, observer, plant


def _jacobian(q):
    l1, l2 = cf.L1, cf.L2
    c1, c12, s1, s12 = np.cos(q[0]), np.cos(q[0] + q[1]), np.sin(q[0]), np.sin(q[0] + q[1])
    return np.array([[l1 * c1 + l2 * c12, l2 * c12], [l1 * s1 + l2 * s12, l2 * s12]])


@pytest.mark.parametrize("q", [[0.7254, 1.6908], [2.0679, 1.5908], [0.3, 0.9]])
def test_certificate_matches_its_formulas(pelican, q):
    friction = plant()
    ctrl, _ = controller(pelican, observer(friction))
    cert = opfric.certificate(ctrl, q)
    q = np.array(q)
    M, J = cf.mass(q), _jacobian(q)
    S = np.diag(FRICTION["sigma0"])
    K0 = np.diag([0.0075, 0.0025])
    Kv = np.diag([15.0, 30.0])
    m_inv = np.linalg.inv(M)
    l_s = np.linalg.eigvalsh(S @ m_inv @ S).min()
    l_v = np.linalg.eigvalsh(J.T @ Kv @ J).min()
    c = np.linalg.svd(J.T @ J @ m_inv @ S, compute_uv=False).max()
    assert cert.alpha_max == pytest.approx(2 * np.sqrt(l_s * l_v) / c, rel=1e-9)
    assert cert.alpha_min == pytest.approx(c**2 / (4 * l_v * l_s), rel=1e-9)
    assert cert.c2 == pytest.approx(l_s / np.max(np.diag(S) / np.diag(K0)), rel=1e-9)
    np.testing.assert_allclose(
        cert.observer_gain_per_sample, np.diag(K0) * np.diag(m_inv) * np.diag(S) * 1e-3
    )
    np.testing.assert_allclose(
        cert.presliding_mode_per_sample, np.sqrt(np.diag(S) * np.diag(m_inv)) * 1e-3
    )
    # Q > 0 exactly when alpha > alpha_min
    above = opfric.certificate(ctrl, q, alpha=1.01 * cert.alpha_min)
    below = opfric.certificate(ctrl, q, alpha=0.99 * cert.alpha_min)
    assert above.q_positive_definite
    assert not below.q_positive_definite


def test_lyapunov_derivative_bound_holds_on_random_states(pelican, rng):
    """dV/dt along (11)-(12) is <= -[|qd|, |ztilde|] Q [|qd|, |ztilde|]' (the certificate's Q)."""
    friction = plant()
    comp = observer(friction)
    ctrl, q0 = controller(pelican, comp)
    S, K0 = friction.sigma0, comp.k0
    for _ in range(200):
        q = q0 + rng.uniform(-0.3, 0.3, 2)
        qd, zt = rng.normal(size=2), 1e-3 * rng.normal(size=2)
        cert = opfric.certificate(ctrl, q)
        M, J = cf.mass(q), _jacobian(q)
        m_inv = np.linalg.inv(M)
        psi = S / friction.fc * np.abs(qd)
        a = cert.alpha
        vdot = (
            -qd @ J.T @ ctrl.kv @ J @ qd
            + qd @ J.T @ J @ m_inv @ (S * zt)
            - a * zt @ (S / K0 * psi * zt)
            - a * (S * zt) @ m_inv @ (S * zt)
        )
        x = np.array([np.linalg.norm(qd), np.linalg.norm(zt)])
        assert vdot <= -x @ cert.Q @ x + 1e-9 * (x @ x)


def test_certificate_needs_sigma0_and_k0(pelican):
    ctrl, q0 = controller(pelican, opfric.ViscousCompensation(FRICTION["fv"]))
    with pytest.raises(
        InvalidInputError, match=r"needs a DahlObserver or LuGreObserver.*ViscousCompensation"
    ):
        opfric.certificate(ctrl, q0)
    cert = opfric.certificate(ctrl, q0, friction=plant(), k0=[0.0075, 0.0025])
    assert cert.c2 > 0


def test_observer_gains_for_rate_give_that_rate_on_a_diagonal_mass(pelican):
    q = np.array([0.7254, 1.6908])
    k0 = opfric.control.observer_gains_for_rate(pelican, q, FRICTION["sigma0"], rate=50.0)
    m_inv = np.linalg.inv(cf.mass(q))
    np.testing.assert_allclose(k0 * np.diag(m_inv) * np.array(FRICTION["sigma0"]), 50.0)


def _unequal_observer(pelican):
    """sigma0 / k0 differs between the joints (0.4e6 and 0.05e6): the extremes differ."""
    friction = opfric.DahlFriction(sigma0=[2000.0, 250.0], fc=[1.5, 0.5], fv=[0.5, 0.1])
    return opfric.DahlObserver(friction, k0=[0.005, 0.005])


def test_c2_divides_by_the_largest_weight_and_c2_sharp_is_the_slowest_mode(pelican):
    comp = _unequal_observer(pelican)
    ctrl, _ = controller(pelican, comp)
    q = np.array([0.7254, 1.6908])
    cert = opfric.certificate(ctrl, q)
    S, K0 = np.diag(comp.dahl.sigma0), np.diag(comp.k0)
    m_inv = np.linalg.inv(cf.mass(q))
    weights = np.diag(S @ np.linalg.inv(K0))
    assert weights.max() > 5 * weights.min()
    l_s = np.linalg.eigvalsh(S @ m_inv @ S).min()
    assert cert.c2 == pytest.approx(l_s / weights.max(), rel=1e-9)
    # the slowest decay of (11) at rest, d/dt ztilde = -K0 M^-1 Sigma0 ztilde
    rates = np.linalg.eigvals(K0 @ m_inv @ S)
    assert cert.c2_sharp == pytest.approx(rates.real.min(), rel=1e-9)
    assert cert.c2 < cert.c2_sharp


def test_c2_sharp_is_a_decay_rate_the_observer_error_meets_exactly(pelican):
    """Along the slowest mode of (11) at rest the error decays at c2_sharp, no faster."""
    from scipy.linalg import expm

    comp = _unequal_observer(pelican)
    ctrl, _ = controller(pelican, comp)
    q = np.array([0.3, 0.9])
    cert = opfric.certificate(ctrl, q)
    A = -np.diag(comp.k0) @ np.linalg.inv(cf.mass(q)) @ np.diag(comp.dahl.sigma0)
    w, vecs = np.linalg.eig(A)
    slow = vecs[:, np.argmax(w.real)].real
    t = 0.05
    assert np.linalg.norm(expm(A * t) @ slow) == pytest.approx(
        np.exp(-cert.c2_sharp * t) * np.linalg.norm(slow), rel=1e-9
    )


def test_observer_gains_for_rate_bound_the_rates_the_certificate_proves(ur5):
    q = ur5.q_from_angles([0.2, -1.2, 1.4, -1.3, -1.4, 0.3])
    fc = np.array([3.0, 3.0, 2.0, 0.5, 0.5, 0.5])
    friction = opfric.DahlFriction(sigma0=fc / 2e-3, fc=fc, fv=0.2 * fc)
    k0 = opfric.control.observer_gains_for_rate(ur5, q, friction.sigma0, rate=60.0)
    ctrl = opfric.ResolvedAccelerationController(
        opfric.PoseTask(ur5), kp=60, kv=25, compensation=opfric.DahlObserver(friction, k0),
        check_margins=False,
    )  # fmt: skip
    cert = opfric.certificate(ctrl, q)
    assert cert.c2 <= cert.c2_sharp <= 60.0 * (1 + 1e-12)


def test_paper_gains_are_not_certified_and_the_certificate_says_why(pelican):
    """alpha_max (0.98) < alpha_min (1.04): no alpha meets both bounds, Q is not PD."""
    ctrl, q0 = controller(pelican, observer(plant()))
    cert = opfric.certificate(ctrl, q0)
    assert cert.alpha_max < cert.alpha_min
    assert not cert.holds
    assert "no alpha satisfies both bounds" in cert.reason
    assert f"{cert.alpha_min:.3g}" in cert.reason and f"{cert.alpha_max:.3g}" in cert.reason
    assert not cert.q_positive_definite
    assert cert.alpha == cert.alpha_max
    # an alpha outside the window is refused by name, on each side
    low = opfric.certificate(ctrl, q0, alpha=0.5 * cert.alpha_max)
    assert not low.holds and "Q is not positive definite" in low.reason
    high = opfric.certificate(ctrl, q0, alpha=2 * cert.alpha_min)
    assert high.q_positive_definite and not high.holds and "(14)" in high.reason


def test_a_loop_with_both_bounds_met_holds(pelican):
    """Ten times the damping: l_v grows, alpha_max > 1 > alpha_min."""
    task = opfric.PositionTask(pelican, axes="xz")
    ctrl = opfric.ResolvedAccelerationController(
        task, kp=[55, 55], kv=[150, 300], compensation=observer(plant())
    )
    q = np.array([0.7254, 1.6908])
    cert = opfric.certificate(ctrl, q)
    assert cert.alpha_min < 1 < cert.alpha_max
    assert cert.holds and cert.q_positive_definite and not cert.warnings
    assert "lies between" in cert.reason
    # the same loop sampled too slowly for the presliding mode: not certified, and why
    slow = opfric.ResolvedAccelerationController(
        task, kp=[55, 55], kv=[150, 300], compensation=observer(plant()), dt=0.05,
        check_margins=False,
    )  # fmt: skip
    cert = opfric.certificate(slow, q)
    assert not cert.holds and "discrete margins at dt = 0.05 s" in cert.reason


@pytest.mark.parametrize(
    ("kwargs", "error", "message"),
    [
        ({"k0": [-1, -1]}, opfric.exceptions.GainError, "k0 must be positive; got"),
        ({"k0": [1e-3]}, opfric.exceptions.ShapeError, r"k0 has shape \(1,\)"),
        ({"k0": [np.nan, 1e-3]}, opfric.exceptions.NonFiniteError, "k0 must be finite"),
        ({"alpha": -1.0, "k0": [1e-3, 1e-3]}, opfric.exceptions.GainError, "alpha must be"),
    ],
)
def test_certificate_refuses_bad_gains(pelican, kwargs, error, message):
    ctrl, q0 = controller(pelican, opfric.ViscousCompensation(FRICTION["fv"]))
    with pytest.raises(error, match=message):
        opfric.certificate(ctrl, q0, friction=plant(), **kwargs)
    with pytest.raises(opfric.exceptions.WrongTypeError, match="friction must be a Dahl"):
        opfric.certificate(ctrl, q0, friction=opfric.ViscousFriction([0.5, 0.1]), k0=[1, 1])


def test_observer_gains_come_from_one_place_only(pelican):
    ctrl, q0 = controller(pelican, observer(plant()))
    with pytest.raises(InvalidInputError, match="friction= and k0= are for a controller without"):
        opfric.certificate(ctrl, q0, k0=[1e-3, 1e-3])


def test_discrete_margins_check_their_arguments(pelican):
    from opfric.control import discrete_margins

    with pytest.raises(opfric.exceptions.WrongTypeError, match="controller must be a controller"):
        discrete_margins(None, [0.5, 1.0])
    ctrl, _ = controller(pelican, opfric.NoCompensation())
    with pytest.raises(opfric.exceptions.ShapeError, match="q has shape"):
        discrete_margins(ctrl, [0.5])  # refused even though there is no observer to check
    assert discrete_margins(ctrl, [0.5, 1.0]) is None


def test_no_certificate_at_a_singular_configuration(pelican):
    ctrl, _ = controller(pelican, observer(plant()))
    with pytest.raises(opfric.exceptions.KinematicSingularityError, match="kinematic"):
        opfric.certificate(ctrl, pelican.neutral())  # the arm stretched out: J singular


def test_on_a_redundant_arm_it_says_what_it_covers():
    """The joint-coordinate bound (14) does not apply (J'Kv J is singular); the
    task-coordinate form's bound is computed, the margins apply, and it does not hold."""
    panda = opfric.load_robot("panda", locked_joints=["panda_finger_joint1", "panda_finger_joint2"])
    q = panda.q_from_angles([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])
    task = opfric.PoseTask(panda)
    friction = opfric.DahlFriction(sigma0=np.full(7, 800.0), fc=np.full(7, 0.8), fv=0.1)
    k0 = opfric.control.observer_gains_for_rate(panda, q, friction.sigma0, rate=40.0)
    kv = np.diag([20.0, 20, 20, 25, 25, 25])
    ctrl = opfric.ResolvedAccelerationController(
        task, kp=100.0, kv=kv, compensation=opfric.DahlObserver(friction, k0=k0),
        posture=opfric.Posture(q, kp=10.0, kv=6.0),
    )  # fmt: skip
    cert = opfric.certificate(ctrl, q)
    assert not cert.holds
    assert "redundant (6 outputs, 7 joints)" in cert.reason
    assert "not the posture" in cert.reason
    # the task form: alpha > c_t^2 / (4 lambda_min(Kv) l_s), c_t = ||J M^-1 Sigma0||
    J, M, s = task.jacobian(q), panda.mass_matrix(q), np.diag(friction.sigma0)
    l_s = np.linalg.eigvalsh(s @ np.linalg.inv(M) @ s).min()
    c_t = np.linalg.norm(J @ np.linalg.solve(M, s), 2)
    assert cert.task_alpha_min == pytest.approx(c_t**2 / (4 * 20.0 * l_s), rel=1e-9)
    assert cert.alpha_min == cert.task_alpha_min and cert.alpha_max == np.inf
    assert cert.alpha == pytest.approx(2 * cert.task_alpha_min) and cert.q_positive_definite
    assert cert.damping == 0.0  # the ready pose is far from a singularity
    # the observer's part is joint space: its rate and margins as on any arm
    assert cert.c2_sharp == pytest.approx(sharp_observer_rate(M, friction.sigma0, k0), rel=1e-12)
    np.testing.assert_allclose(
        cert.observer_gain_per_sample, k0 * np.diag(np.linalg.inv(M)) * friction.sigma0 * 1e-3
    )
