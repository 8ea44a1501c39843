"""The certificate's parts that the partial mutation run (docs/mutation.md) found
unchecked: Q against its closed form, a given alpha and a damped inverse on a redundant
arm, the discrete margins in its reason, and friction= given without k0=."""

from __future__ import annotations

import numpy as np
import pytest

import opfric
from opfric.control.redundancy import weighted_inverse
from opfric.exceptions import InvalidInputError

from .pelican_setup import FRICTION, controller, observer, plant


def test_q_is_its_closed_form_on_a_square_task(pelican):
    """Q = [[l_v, -c/2], [-c/2, alpha l_s]] (module docstring of control/certificate.py)."""
    ctrl, q0 = controller(pelican, observer(plant()))
    cert = opfric.certificate(ctrl, q0)
    J = ctrl.task.state(q0).jacobian
    M = pelican.mass_matrix(q0)
    S = np.diag(FRICTION["sigma0"])
    m_inv = np.linalg.inv(M)
    l_s = np.linalg.eigvalsh(S @ m_inv @ S).min()
    l_v = np.linalg.eigvalsh(J.T @ ctrl.kv @ J).min()
    c = np.linalg.norm(J.T @ J @ m_inv @ S, 2)
    closed = np.array([[l_v, -c / 2], [-c / 2, cert.alpha * l_s]])
    np.testing.assert_allclose(cert.Q, closed, rtol=1e-9)
    assert cert.alpha_max < cert.alpha_min and cert.alpha == cert.alpha_max  # the paper's gains
    assert cert.q_positive_definite == (np.linalg.eigvalsh(closed).min() > 0)


def panda_case(q4: float):
    panda = opfric.load_robot("panda", locked_joints=["panda_finger_joint1", "panda_finger_joint2"])
    q = panda.q_from_angles([0.0, 0.3, 0.0, q4, 0.0, 0.5, 0.0])
    task = opfric.PoseTask(panda)
    friction = opfric.DahlFriction(sigma0=np.full(7, 800.0), fc=np.full(7, 0.8), fv=0.1)
    k0 = opfric.control.observer_gains_for_rate(panda, q, friction.sigma0, rate=40.0)
    ctrl = opfric.ResolvedAccelerationController(
        task, kp=100.0, kv=20.0, compensation=opfric.DahlObserver(friction, k0=k0),
        posture=opfric.Posture(q, kp=10.0, kv=6.0),
    )  # fmt: skip
    return panda, task, friction, ctrl, q


def test_a_redundant_arm_takes_the_alpha_given_and_names_a_damped_inverse():
    """Near a singularity (joint 4 at -0.3 rad here) the inverse is damped: the reason says
    so, with the damping the inverse uses."""
    panda, task, friction, ctrl, q = panda_case(-0.3)
    damping = weighted_inverse(task.jacobian(q), panda.mass_matrix(q)).damping
    assert damping > 0.0
    cert = opfric.certificate(ctrl, q, alpha=5.0)
    assert cert.damping == pytest.approx(damping, rel=1e-12)
    assert f"the inverse is damped at q (lambda^2 = {damping:.3g})" in cert.reason
    assert cert.reason.startswith("the arm is redundant (6 outputs, 7 joints): J'Kv J is")
    s = np.diag(friction.sigma0)
    l_s = np.linalg.eigvalsh(s @ np.linalg.inv(panda.mass_matrix(q)) @ s).min()
    c_t = np.linalg.norm(task.jacobian(q) @ np.linalg.solve(panda.mass_matrix(q), s), 2)
    assert cert.alpha == 5.0
    np.testing.assert_allclose(cert.Q, [[20.0, -c_t / 2], [-c_t / 2, 5.0 * l_s]], rtol=1e-9)


def test_the_discrete_margins_appear_in_the_reason(pelican):
    stiff = plant(1e-4)  # the elbow's observer correction per sample passes its limit
    ctrl, q0 = controller(pelican, observer(stiff))
    cert = opfric.certificate(ctrl, q0)
    assert cert.warnings and not cert.holds
    assert f"discrete margins at dt = 0.001 s: {'; '.join(cert.warnings)}" in cert.reason


def test_friction_without_k0_is_not_enough(pelican):
    ctrl, q0 = controller(pelican, opfric.ViscousCompensation(FRICTION["fv"]))
    with pytest.raises(InvalidInputError, match=r"needs a DahlObserver or LuGreObserver"):
        opfric.certificate(ctrl, q0, friction=plant())
    with pytest.raises(InvalidInputError, match=r"needs a DahlObserver or LuGreObserver"):
        opfric.certificate(ctrl, q0, k0=[0.0075, 0.0025])
