"""The observer carried over to LuGre friction: its special case, its update, its loop."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import opfric
from opfric.exceptions import ShapeError, WrongTypeError

from .pelican_setup import START, controller, observer, plant


def _lugre(sigma1=0.0, stiction=1.3):
    nominal = plant()
    return opfric.LuGreFriction(
        sigma0=nominal.sigma0, sigma1=sigma1, sigma2=nominal.fv, fc=nominal.fc,
        fs=stiction * nominal.fc, vs=0.01,
    )  # fmt: skip


def test_without_damping_and_stribeck_it_is_the_dahl_observer(rng):
    lugre = _lugre(sigma1=0.0, stiction=1.0)
    a, b = opfric.LuGreObserver(lugre, k0=[0.0075, 0.0025]), observer(plant())
    for comp in (a, b):
        comp.reset(np.zeros(2))
    for _ in range(50):
        v, u = rng.normal(size=2), rng.normal(size=2)
        np.testing.assert_allclose(a.torque(v), b.torque(v), rtol=1e-12, atol=1e-12)
        a.advance(v, u, 1e-3)
        b.advance(v, u, 1e-3)
        np.testing.assert_allclose(a.z_hat, b.z_hat, atol=1e-15)


@pytest.mark.parametrize("speed", [0.0, 1e-3, 0.05, 2.0])
def test_one_sample_update_matches_radau(speed, rng):
    lugre = _lugre(sigma1=2.0)
    comp = opfric.LuGreObserver(lugre, k0=[0.0075, 0.0025])
    v, u = np.array([speed, -speed]), rng.normal(size=2)
    comp.reset(v, z_hat0=[3e-4, -2e-4])
    x0 = comp.z_hat + comp.k0 * v
    k0 = comp.k0

    v_mean = v + 0.5e-3 * u  # the velocity at its mean over the sample

    def rhs(_t, x):
        return k0 * u - lugre.decay_rate(v_mean) * (x - k0 * v_mean) + v_mean

    ref = solve_ivp(rhs, (0, 1e-3), x0, method="Radau", rtol=1e-12, atol=1e-15).y[:, -1]
    comp.torque(v)
    comp.advance(v, u, 1e-3)
    np.testing.assert_allclose(comp.z_hat + k0 * v, ref, rtol=1e-9, atol=1e-14)


def test_on_a_lugre_plant_it_removes_what_the_dahl_law_leaves(pelican):
    """With stiction 1.3 fc the Dahl law's model is wrong; the LuGre observer's is right."""
    lugre = _lugre(sigma1=0.0)
    errors = {}
    for name, comp in (
        ("dahl", observer(plant())),
        ("lugre", opfric.LuGreObserver(lugre, k0=[0.0075, 0.0025])),
    ):
        ctrl, q0 = controller(pelican, comp)
        traj = opfric.simulate(pelican, ctrl, friction=lugre, q0=q0, duration=6.0)
        y_ss = traj.metrics(window=1.0).y_ss
        errors[name] = float(np.linalg.norm(traj.y_desired[-1] - y_ss))
        if name == "lugre":
            assert np.abs(traj.z_hat[-1] - traj.z[-1]).max() < 1e-8
    assert errors["lugre"] < 5e-5
    assert errors["dahl"] > 10 * errors["lugre"]


def test_with_bristle_damping_it_converges_at_low_speed(pelican):
    """The injected term is a contraction while sigma1 a(v) < sigma0 (slow motion)."""
    lugre = _lugre(sigma1=3.0)
    comp = opfric.LuGreObserver(lugre, k0=[0.0075, 0.0025])
    ctrl, q0 = controller(pelican, comp, target=START)  # regulate where it stands
    z0 = 0.8e-3 * np.array([-1.0, 1.0])
    traj = opfric.simulate(pelican, ctrl, friction=lugre, q0=q0, duration=0.5, z0=z0)
    err = np.linalg.norm(traj.z_hat - traj.z, axis=1)
    speed = np.abs(traj.v).max(axis=0)
    assert np.all(lugre.sigma1 * lugre.sigma0 * speed / lugre.fc < lugre.sigma0)
    assert err[-1] < 0.01 * err[0]


def test_bad_input():
    with pytest.raises(WrongTypeError, match="lugre must be a LuGreFriction; got DahlFriction"):
        opfric.LuGreObserver(plant(), k0=[1.0, 1.0])
    with pytest.raises(ShapeError, match="k0"):
        opfric.LuGreObserver(_lugre(), k0=[1.0, 1.0, 1.0])
