"""Tests of the friction compensations (17), (18) and the Dahl observer (7)-(9).

Expected values come from docs/theory.md (formulas written here) or from a tight
``solve_ivp`` Radau reference of the observer's ODE, never from the code under test.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from opfric.control import (
    Compensation,
    DahlObserver,
    NoCompensation,
    ViscousCompensation,
    ViscousCoulombCompensation,
)
from opfric.exceptions import (
    ChoiceError,
    GainError,
    NonFiniteError,
    OpfricError,
    ShapeError,
    WrongTypeError,
)
from opfric.friction import DahlFriction

# Pelican defaults (docs/pelican.md, 'Friction (assumed)').
FV = np.array([0.5, 0.1])  # [N m s/rad]
FC = np.array([1.5, 0.5])  # [N m]
SIGMA0 = np.array([1500.0, 500.0])  # [N m/rad]
K0 = np.array([0.0075, 0.0025])  # [s]


def pelican_dahl() -> DahlFriction:
    return DahlFriction(SIGMA0, FC, FV)


COMPENSATIONS: dict[str, Callable[[], Compensation]] = {
    "none": NoCompensation,
    "viscous": lambda: ViscousCompensation(FV),
    "viscous_coulomb": lambda: ViscousCoulombCompensation(FV, FC),
    "dahl_observer": lambda: DahlObserver(pelican_dahl(), K0),
    "dahl_observer_euler": lambda: DahlObserver(pelican_dahl(), K0, method="euler"),
}


# --- static compensations -----------------------------------------------------------------


def test_static_torques_follow_17_and_18() -> None:
    v = np.array([0.7, -0.2])
    np.testing.assert_allclose(ViscousCompensation(FV).torque(v), [0.35, -0.02])
    np.testing.assert_allclose(
        ViscousCoulombCompensation(FV, FC).torque(v), [0.35 + 1.5, -0.02 - 0.5]
    )
    # sign(0) = 0: at rest the static laws add nothing.
    np.testing.assert_array_equal(ViscousCoulombCompensation(FV, FC).torque(np.zeros(2)), 0.0)
    np.testing.assert_array_equal(NoCompensation().torque(np.array([1.0, 2.0, 3.0])), 0.0)


def test_static_compensations_have_no_state() -> None:
    for comp in (NoCompensation(), ViscousCompensation(FV), ViscousCoulombCompensation(FV, FC)):
        assert comp.state_dim == 0
        assert comp.z_hat.shape == (0,)
        comp.reset(np.zeros(2))
        comp.advance(np.ones(2), np.ones(2), 1e-3)
        np.testing.assert_allclose(comp.torque(np.zeros(2)), 0.0)
    assert NoCompensation().n_joints is None
    assert ViscousCompensation(FV).n_joints == 2
    assert ViscousCoulombCompensation(0.1, 1.0, n_joints=3).n_joints == 3


def test_static_reset_checks_its_arguments() -> None:
    with pytest.raises(ShapeError, match=r"v has shape \(3,\); expected \(2,\)"):
        ViscousCompensation(FV).reset(np.zeros(3))
    with pytest.raises(ShapeError, match=r"z_hat0 has shape \(2,\); expected \(0,\)"):
        ViscousCoulombCompensation(FV, FC).reset(np.zeros(2), z_hat0=[1.0, 2.0])
    with pytest.raises(NonFiniteError, match=r"v must be finite; got \[nan\]"):
        NoCompensation().reset([np.nan])


# --- the observer: reset, torque, z_hat ---------------------------------------------------


def test_observer_reset_and_torque_follow_7_and_9() -> None:
    obs = DahlObserver(pelican_dahl(), K0)
    v0 = np.array([0.3, -1.2])
    z_hat0 = np.array([2e-4, -5e-4])
    obs.reset(v0, z_hat0)
    np.testing.assert_allclose(obs.x, z_hat0 + K0 * v0)
    np.testing.assert_allclose(obs.z_hat, z_hat0)
    v = np.array([-0.4, 2.0])
    expected_z_hat = z_hat0 + K0 * v0 - K0 * v  # x is unchanged, v changed
    np.testing.assert_allclose(obs.torque(v), FV * v + SIGMA0 * expected_z_hat)
    np.testing.assert_allclose(obs.z_hat, expected_z_hat)  # now at the last torque()'s v
    np.testing.assert_allclose(obs.z_hat_at(v0), z_hat0)
    obs.reset(np.zeros(2))
    np.testing.assert_array_equal(obs.x, 0.0)
    np.testing.assert_array_equal(obs.torque(np.zeros(2)), 0.0)


def test_observer_x_is_a_copy_and_k0_read_only() -> None:
    obs = DahlObserver(pelican_dahl(), K0)
    obs.x[0] = 1.0
    np.testing.assert_array_equal(obs.x, 0.0)
    with pytest.raises(ValueError, match="read-only"):
        obs.k0[0] = 1.0
    assert obs.state_dim == obs.n_joints == 2
    assert obs.method == "exact"
    assert "DahlObserver" in repr(obs)


def test_observer_torque_does_not_keep_a_reference_to_v() -> None:
    obs = DahlObserver(pelican_dahl(), K0)
    v = np.array([1.0, 1.0])
    obs.torque(v)
    v[:] = 5.0
    np.testing.assert_allclose(obs.z_hat, -K0 * 1.0)


# --- the observer's update against Radau --------------------------------------------------

OBS_V = np.array([0.0, 1e-3, -0.5, 5.0, -50.0])  # [rad/s], at rest to fast
OBS_SIGMA0 = np.array([1500.0, 500.0, 1500.0, 500.0, 1500.0])  # [N m/rad]
OBS_FC = np.array([1.5, 0.5, 1.5, 0.5, 1.5])  # [N m]
OBS_K0 = np.array([0.0075, 0.0025, 0.0075, 0.0025, 0.0075])  # [s]


def _observer_radau(x0: np.ndarray, v: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
    """``x(dt)`` of (8)-(9), ``dx/dt = K0 u - Psi (x - K0 v_m) + v_m``, by Radau, with the
    velocity at its mean over the sample, ``v_m = v + u dt / 2`` (docs/theory.md, "The
    sampled observer")."""
    v = v + 0.5 * dt * u
    psi = OBS_SIGMA0 / OBS_FC * np.abs(v)  # (n,) [1/s]

    def rate(_t: float, x: np.ndarray) -> np.ndarray:
        return np.asarray(OBS_K0 * u - psi * (x - OBS_K0 * v) + v)

    sol = solve_ivp(
        rate,
        (0.0, dt),
        x0,
        method="Radau",
        rtol=1e-10,
        atol=1e-15,
        jac=lambda _t, _x: np.diag(-psi),
    )
    assert sol.success
    return np.asarray(sol.y[:, -1])


def observer_deviation() -> tuple[float, float]:
    """Largest absolute [rad] and relative deviation of the exact update from Radau."""
    dahl = DahlFriction(OBS_SIGMA0, OBS_FC, 0.1)
    rng = np.random.default_rng(11)
    worst_abs = worst_rel = 0.0
    for dt in (1e-4, 1e-3, 1e-2):
        for _ in range(3):
            obs = DahlObserver(dahl, OBS_K0)
            u = rng.normal(scale=20.0, size=5)  # [rad/s^2]
            obs.reset(OBS_V, rng.normal(scale=1e-3, size=5))
            x0 = obs.x
            obs.advance(OBS_V, u, dt)
            ref = _observer_radau(x0, OBS_V, u, dt)
            worst_abs = max(worst_abs, float(np.max(np.abs(obs.x - ref))))
            worst_rel = max(worst_rel, float(np.max(np.abs(obs.x - ref) / np.abs(ref))))
    return worst_abs, worst_rel


def test_exact_observer_update_matches_radau() -> None:
    worst_abs, worst_rel = observer_deviation()
    print(f"DahlObserver.advance vs Radau: abs {worst_abs:.2e} rad, rel {worst_rel:.2e}")
    assert worst_abs < 1e-11  # [rad]; |x| ~ 1e-3 .. 1
    assert worst_rel < 1e-8


def test_exact_observer_at_rest_integrates_k0_u() -> None:
    """At ``v = 0`` and ``u = 0``, ``Psi = 0`` and (8) is ``dx/dt = 0``: ``x`` stays, with
    no special case (no division by zero); from rest with ``u``, the mean velocity
    ``u dt / 2`` is integrated as well: to first order ``x + dt K0 u + dt^2 u / 2``."""
    dahl = pelican_dahl()
    obs = DahlObserver(dahl, K0)
    x0 = np.array([1e-4, -2e-4])
    obs.reset(np.zeros(2), x0)
    with np.errstate(all="raise"):
        obs.advance(np.zeros(2), np.zeros(2), 2e-3)
    np.testing.assert_array_equal(obs.x, x0)
    u, dt = np.array([3.0, -7.0]), 2e-3
    obs.advance(np.zeros(2), u, dt)
    v_mean = 0.5 * dt * u
    psi = dahl.sigma0 / dahl.fc * np.abs(v_mean)
    expected = np.exp(-psi * dt) * x0 + (-np.expm1(-psi * dt) / psi) * (
        K0 * u + (1.0 + psi * K0) * v_mean
    )
    np.testing.assert_allclose(obs.x, expected, rtol=1e-13)
    np.testing.assert_allclose(obs.x, x0 + dt * K0 * u + dt**2 * u / 2, rtol=0.05)


def test_exact_observer_copies_the_plant_at_constant_velocity() -> None:
    """With ``v`` constant and ``u = 0`` (the true acceleration), (8)-(9) reduce to
    ``d zhat/dt = -Psi zhat + v``, the plant's (2): started equal, zhat follows z."""
    dahl = pelican_dahl()
    obs = DahlObserver(dahl, K0)
    v = np.array([0.8, -0.05])
    z = np.array([-3e-4, 6e-4])
    obs.reset(v, z)
    for _ in range(50):
        obs.advance(v, np.zeros(2), 1e-3)
        z = dahl.step(z, v, 1e-3)
        obs.torque(v)
        np.testing.assert_allclose(obs.z_hat, z, rtol=1e-9, atol=1e-15)


# --- forward Euler diverges where the exact update does not -------------------------------


def _run(method: str, v: np.ndarray, u: np.ndarray, dt: float, samples: int) -> np.ndarray:
    obs = DahlObserver(pelican_dahl(), K0, method=method)  # type: ignore[arg-type]
    obs.reset(v, [1e-4, -1e-4])
    xs = [obs.x]
    for _ in range(samples):
        obs.advance(v, u, dt)
        xs.append(obs.x)
    return np.array(xs)


def test_forward_euler_diverges_when_dt_psi_exceeds_two() -> None:
    dt = 1e-3  # [s]
    psi_dt = 3.0  # > 2
    v = psi_dt * FC / (SIGMA0 * dt)  # [rad/s]: 3 rad/s on both joints (fc/sigma0 = 1 mrad)
    u = np.array([1.0, -2.0])  # [rad/s^2]
    euler = _run("euler", v, u, dt, 200)
    exact = _run("exact", v, u, dt, 200)
    # Euler: x+ - x* = (1 - dt Psi)(x - x*), a factor |1 - 3| = 2 per sample.
    assert np.all(np.isfinite(exact))
    assert np.max(np.abs(euler[-1])) > 1e40
    growth = np.abs(euler[101] - euler[100]) / np.abs(euler[100] - euler[99])
    np.testing.assert_allclose(growth, 2.0, rtol=1e-9)
    # Exact: x relaxes to the fixed point x* = b / Psi, monotonically, never past it
    # (b and Psi at the sample's mean velocity v_m = v + u dt / 2).
    v_mean = v + 0.5 * dt * u
    psi = SIGMA0 / FC * np.abs(v_mean)
    x_star = (K0 * u + (1.0 + psi * K0) * v_mean) / psi
    distance = np.abs(exact - x_star)
    assert np.all(np.diff(distance, axis=0) <= 1e-15)
    np.testing.assert_allclose(exact[-1], x_star, rtol=1e-12)


def test_forward_euler_converges_below_the_limit() -> None:
    dt = 1e-3
    obs = DahlObserver(pelican_dahl(), K0, method="euler")
    limit = obs.euler_speed_limit(dt)
    np.testing.assert_allclose(limit, 2 * FC / (SIGMA0 * dt))  # 2 rad/s on both joints
    v = 0.75 * limit  # dt Psi = 1.5 < 2
    euler = _run("euler", v, np.zeros(2), dt, 200)
    exact = _run("exact", v, np.zeros(2), dt, 200)
    np.testing.assert_allclose(euler[-1], exact[-1], rtol=1e-10)


# --- the observer error decays at the proven rate (11), one joint in closed loop ----------


def test_observer_error_decays_at_least_at_rate_c2() -> None:
    """One joint, ``M qdd = tau - f`` with Dahl friction and the torque (7),
    ``tau = M u + Fv qd + sigma0 zhat``, for an arbitrary command ``u(t)``. By (11),
    ``d/dt ztilde = -(Psi + K0 sigma0 / M) ztilde``, so ``|ztilde(t)| <= |ztilde(0)|
    exp(-c2 t)`` with ``c2 = sigma0 K0 / M``, and more precisely ``ztilde(t) = ztilde(0)
    exp(-integral (Psi + c2) dt)``. Sampled at 0.1 ms, plant at 10 us."""
    sigma0, fc, fv, k0, inertia = 1500.0, 1.5, 0.5, 0.0075, 0.5  # inertia [kg m^2]
    dahl = DahlFriction(sigma0, fc, fv)
    obs = DahlObserver(dahl, k0)
    c2 = sigma0 * k0 / inertia  # [1/s]
    dt, substeps, samples = 1e-4, 10, 3000
    h = dt / substeps
    q, v, z = 0.0, 0.0, np.zeros(1)  # plant [rad], [rad/s], [rad]
    z_tilde0 = 1e-3  # [rad]: start with zhat = 1 mrad, z = 0
    obs.reset(np.zeros(1), [z_tilde0])
    errors = np.empty(samples)
    speeds = np.empty(samples)  # [rad/s], measured at the samples
    for k in range(samples):
        t = k * dt
        v_meas = np.array([v])
        speeds[k] = v
        errors[k] = float(obs.z_hat_at(v_meas)[0] - z[0])
        u = np.array([4.0 * np.cos(6.0 * t)])  # [rad/s^2], keeps the joint moving
        tau = inertia * u[0] + float(obs.torque(v_meas)[0])  # (7) for one joint, no gravity
        for _ in range(substeps):
            f = float(dahl.force(z, np.array([v]))[0])
            z = dahl.step(z, np.array([v]), h)
            v += h * (tau - f) / inertia
            q += h * v
        obs.advance(v_meas, u, dt)
    times = np.arange(samples) * dt
    bound = z_tilde0 * np.exp(-c2 * times)
    floor = 2e-3 * z_tilde0  # sampling: tau is held for dt while v and z move
    assert np.all(np.abs(errors) <= 1.02 * bound + floor)
    assert abs(errors[-1]) < 0.01 * z_tilde0  # it did converge (c2 T = 67.5)
    # Sharper: (11) integrated along the sampled motion, exp(-integral (Psi + c2) dt).
    decay = np.concatenate([[0.0], np.cumsum((sigma0 / fc * np.abs(speeds) + c2) * dt)[:-1]])
    predicted = z_tilde0 * np.exp(-decay)
    assert np.all(np.abs(errors - predicted) <= 0.01 * predicted + floor)


# --- contract, for every compensation -----------------------------------------------------


@pytest.fixture(params=sorted(COMPENSATIONS))
def compensation(request: pytest.FixtureRequest) -> Compensation:
    return COMPENSATIONS[request.param]()


def test_contract_shapes_and_state(compensation: Compensation) -> None:
    assert compensation.n_joints in (None, 2)
    assert compensation.state_dim in (0, 2)
    compensation.reset(np.zeros(2))
    assert compensation.z_hat.shape == (compensation.state_dim,)
    v, u = np.array([0.4, -1.0]), np.array([2.0, 1.0])
    assert compensation.torque(v).shape == (2,)
    compensation.advance(v, u, 1e-3)
    assert compensation.torque(v).shape == (2,)
    assert compensation.z_hat.shape == (compensation.state_dim,)


def test_contract_zero_velocity_from_reset_gives_zero_torque(compensation: Compensation) -> None:
    compensation.reset(np.zeros(2))
    np.testing.assert_array_equal(compensation.torque(np.zeros(2)), 0.0)


def test_contract_advance_by_zero_changes_nothing(compensation: Compensation) -> None:
    v = np.array([0.4, -1.0])
    compensation.reset(v)
    before = compensation.torque(v)
    compensation.advance(v, np.array([5.0, -5.0]), 0.0)
    np.testing.assert_array_equal(compensation.torque(v), before)


def test_contract_opposes_sliding_after_convergence(compensation: Compensation) -> None:
    """At constant velocity with ``u = 0`` every law ends up opposing the motion
    (the observer's zhat tends to the sliding deflection ``sign(v) fc / sigma0``)."""
    v = np.array([0.5, -0.3])
    compensation.reset(v)
    for _ in range(200):
        compensation.torque(v)
        compensation.advance(v, np.zeros(2), 1e-3)
    tau = compensation.torque(v)
    if isinstance(compensation, NoCompensation):
        np.testing.assert_array_equal(tau, 0.0)
    else:
        assert np.all(tau * v > 0)
    if isinstance(compensation, DahlObserver):
        np.testing.assert_allclose(tau, FC * np.sign(v) + FV * v, rtol=1e-9)


# --- bad input ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("make", "error", "message"),
    [
        (lambda: DahlObserver(pelican_dahl(), [0.1, 0.2, 0.3]), ShapeError, "k0 has shape (3,)"),
        (lambda: DahlObserver(pelican_dahl(), [0.1, 0.0]), GainError, "k0 must be positive"),
        (lambda: DahlObserver(pelican_dahl(), [0.1, -2.0]), GainError, "got [0.1, -2.0]"),
        (lambda: DahlObserver(pelican_dahl(), [np.nan, 1.0]), NonFiniteError, "k0 must be finite"),
        (
            lambda: DahlObserver(pelican_dahl(), K0, method="rk4"),  # type: ignore[arg-type]
            ChoiceError,
            "unknown method 'rk4'; valid choices: 'euler', 'exact'",
        ),
        (lambda: ViscousCompensation([-0.1, 0.1]), GainError, "fv must be non-negative"),
        (lambda: ViscousCoulombCompensation(FV, [1.0, 0.0]), GainError, "fc must be positive"),
        (
            lambda: ViscousCoulombCompensation(FV, [1.0, 2.0, 3.0]),
            ShapeError,
            "fc has shape (3,); expected a scalar or (2,) as fv",
        ),
    ],
)
def test_bad_input_raises_named_errors(
    make: Callable[[], object], error: type[OpfricError], message: str
) -> None:
    with pytest.raises(error) as info:
        make()
    assert message in str(info.value)


def test_observer_needs_a_dahl_model() -> None:
    with pytest.raises(WrongTypeError, match="dahl must be a DahlFriction; got Viscous"):
        DahlObserver(ViscousCompensation(FV), K0)  # type: ignore[arg-type]


def test_observer_reset_checks_its_arguments() -> None:
    obs = DahlObserver(pelican_dahl(), K0)
    with pytest.raises(ShapeError, match=r"v has shape \(3,\); expected \(2,\)"):
        obs.reset(np.zeros(3))
    with pytest.raises(NonFiniteError, match=r"z_hat0 must be finite; got \[nan, 0.0\]"):
        obs.reset(np.zeros(2), [np.nan, 0.0])
    with pytest.raises(GainError, match="dt must be a positive number; got 0"):
        obs.euler_speed_limit(0)
