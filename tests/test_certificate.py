"""The stability certificate against its formulas, computed independently."""

from __future__ import annotations

import numpy as np
import pytest

import opfric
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
