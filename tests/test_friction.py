"""Tests of the friction models: the plant's truth, equations (2)-(3) and LuGre.

The expected values are written here from the models' equations (closed forms, or a
tight ``solve_ivp`` Radau reference), never taken from the code under test.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from opfric.exceptions import (
    GainError,
    NonFiniteError,
    OpfricError,
    ShapeError,
    WrongTypeError,
)
from opfric.friction import (
    DahlFriction,
    FrictionModel,
    LuGreFriction,
    ViscousCoulombFriction,
    ViscousFriction,
)

# Pelican defaults (docs/pelican.md, 'Friction (assumed)'): presliding length
# fc / sigma0 = 1 mrad on both joints.
FV = [0.5, 0.1]  # [N m s/rad]
FC = [1.5, 0.5]  # [N m]
SIGMA0 = [1500.0, 500.0]  # [N m/rad]

MODEL_FACTORIES: dict[str, Callable[[], FrictionModel]] = {
    "viscous": lambda: ViscousFriction(FV),
    "viscous_coulomb": lambda: ViscousCoulombFriction(FV, FC),
    "dahl": lambda: DahlFriction(SIGMA0, FC, FV),
    "lugre": lambda: LuGreFriction(
        sigma0=SIGMA0, sigma1=[2.0, 1.0], sigma2=FV, fc=FC, fs=[2.0, 0.8], vs=[0.05, 0.1]
    ),
}

# Sliding speeds [rad/s]: 1e-3 .. 10, both signs.
SPEEDS = np.logspace(-3, 1, 9)
VELOCITIES = np.concatenate([SPEEDS, -SPEEDS])


def dahl_rate(v: np.ndarray, sigma0: np.ndarray, fc: np.ndarray) -> np.ndarray:
    """``a(v) = sigma0 |v| / fc`` [1/s] of (2), written from docs/theory.md."""
    return np.asarray(sigma0 * np.abs(v) / fc)


def lugre_g(v: np.ndarray, fc: np.ndarray, fs: np.ndarray, vs: np.ndarray) -> np.ndarray:
    """Stribeck curve ``g(v)`` [N m] of Canudas de Wit et al. (1995)."""
    return np.asarray(fc + (fs - fc) * np.exp(-((v / vs) ** 2)))


def sliding_dahl(n: int) -> DahlFriction:
    """A Dahl model with one joint per sliding velocity, joint parameters varied."""
    return DahlFriction(
        sigma0=np.linspace(500.0, 2000.0, n),
        fc=np.linspace(0.5, 2.0, n)[::-1],
        fv=np.linspace(0.0, 0.5, n),
    )


def sliding_lugre(n: int) -> LuGreFriction:
    """A LuGre model with one joint per sliding velocity, joint parameters varied."""
    return LuGreFriction(
        sigma0=np.linspace(500.0, 2000.0, n),
        sigma1=1.5,
        sigma2=np.linspace(0.0, 0.5, n),
        fc=1.0,
        fs=1.6,
        vs=0.05,
        n_joints=n,
    )


# --- sliding: the static curve is the limit at constant speed ------------------------------


def _sliding_case(kind: str) -> tuple[DahlFriction | LuGreFriction, np.ndarray, float]:
    """The model (one joint per velocity of VELOCITIES), its expected sliding torque
    [N m], and the slowest decay rate [1/s] of its state."""
    v = VELOCITIES
    if kind == "dahl":
        dahl = sliding_dahl(v.size)
        expected = dahl.fc * np.sign(v) + dahl.fv * v
        return dahl, expected, float(dahl_rate(v, dahl.sigma0, dahl.fc).min())
    lugre = sliding_lugre(v.size)
    g = lugre_g(v, lugre.fc, lugre.fs, lugre.vs)
    expected = g * np.sign(v) + lugre.sigma2 * v
    return lugre, expected, float((lugre.sigma0 * np.abs(v) / g).min())


@pytest.mark.parametrize("kind", ["dahl", "lugre"])
def test_sliding_with_step_tends_to_static_curve(kind: str) -> None:
    v = VELOCITIES
    model, expected, slowest = _sliding_case(kind)
    horizon = 50.0 / slowest  # [s]: 50 time constants of the slowest joint
    n_steps = 5000
    z = model.initial_state()
    for _ in range(n_steps):
        z = model.step(z, v, horizon / n_steps)
    np.testing.assert_allclose(model.force(z, v), expected, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(model.steady_state(v), expected, rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("kind", ["dahl", "lugre"])
def test_sliding_with_radau_tends_to_static_curve(kind: str) -> None:
    """Integrate the model's own ``state_rate`` with Radau, independently of ``step``."""
    v = VELOCITIES
    model, expected, slowest = _sliding_case(kind)
    sol = solve_ivp(
        lambda _t, z: model.state_rate(z, v),
        (0.0, 50.0 / slowest),
        model.initial_state(),
        method="Radau",
        rtol=1e-10,
        atol=1e-14,
    )
    assert sol.success
    np.testing.assert_allclose(model.force(sol.y[:, -1], v), expected, rtol=1e-7, atol=1e-10)


# --- presliding: a stiff spring from rest --------------------------------------------------


def test_dahl_presliding_is_a_spring_of_stiffness_sigma0() -> None:
    model = DahlFriction(SIGMA0, FC, FV)
    z_max = np.asarray(FC) / np.asarray(SIGMA0)  # [rad]
    ratio = 0.01
    d = ratio * z_max  # [rad]: 1 % of the presliding length
    v = np.full(2, 1e-4)  # [rad/s]
    z = model.step(model.initial_state(), v, float(d[0] / v[0]))
    hold = model.force(z, np.zeros(2))  # [N m]: the torque that holds the arm at rest
    stiffness_force = np.asarray(SIGMA0) * d
    rel = (stiffness_force - hold) / stiffness_force
    # First order: f = sigma0 d (1 - r/2 + r^2/6 - ...), r = d sigma0 / fc.
    assert np.all(rel > 0)
    assert np.all(rel < 0.01)
    np.testing.assert_allclose(rel, ratio / 2, atol=ratio**2 / 5)


@given(
    pieces=st.lists(
        st.tuples(st.floats(1e-6, 5.0), st.floats(1e-6, 1e-2)), min_size=1, max_size=30
    ),
    sign=st.sampled_from([-1.0, 1.0]),
)
@settings(max_examples=100, deadline=None)
def test_dahl_is_rate_independent_in_monotone_motion(
    pieces: list[tuple[float, float]], sign: float
) -> None:
    """Dahl's z depends on the path only: ``z = zmax (1 - exp(-d / zmax))`` after a
    monotone displacement d from rest, whatever the speed profile."""
    model = DahlFriction(1500.0, 1.5, 0.5)
    z_max = 1.5 / 1500.0  # [rad]
    z = model.initial_state()
    d = 0.0  # [rad]
    for speed, h in pieces:
        z = model.step(z, np.array([sign * speed]), h)
        d += speed * h
    expected = sign * z_max * -np.expm1(-d / z_max)
    np.testing.assert_allclose(z, [expected], rtol=1e-10, atol=1e-18)


def test_lugre_presliding_is_a_spring_of_stiffness_sigma0() -> None:
    model = LuGreFriction(1500.0, 2.0, 0.5, 1.0, 1.5, 0.1)
    z_max = 1.5 / 1500.0  # [rad]: fs / sigma0, g ~ fs at speeds << vs
    d = 0.01 * z_max  # [rad]
    v = np.array([1e-5])  # [rad/s], << vs
    z = model.initial_state()
    n_steps = 100
    for _ in range(n_steps):
        z = model.step(z, v, d / v[0] / n_steps)
    hold = model.force(z, np.zeros(1))[0]
    rel = (1500.0 * d - hold) / (1500.0 * d)
    assert 0 < rel < 0.01
    assert abs(rel - 0.005) < 0.01**2 / 5


def _hysteresis_loop(
    model: DahlFriction | LuGreFriction, amplitude: float, periods: int, per_period: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Drive ``q = A sin(2 pi t)`` with velocity held per step (exact displacement per
    step); return the positions, states and forces at the samples of the last period."""
    t = np.arange(periods * per_period + 1) / per_period  # [s], 1 Hz
    q = amplitude * np.sin(2 * np.pi * t)  # [rad]
    h = 1.0 / per_period  # [s]
    z = model.initial_state()
    zs = [z]
    forces = []
    for k in range(t.size - 1):
        v = np.array([(q[k + 1] - q[k]) / h])
        forces.append(model.force(z, v)[0])
        z = model.step(z, v, h)
        zs.append(z)
    last = slice((periods - 1) * per_period, periods * per_period + 1)
    return q[last], np.array(zs)[last, 0], np.array(forces)[(periods - 1) * per_period :]


def test_dahl_hysteresis_loop_area_and_closure() -> None:
    sigma0, fc = 1500.0, 1.5
    z_max = fc / sigma0
    amplitude = z_max  # [rad]
    per_period = 2000
    q, z, _ = _hysteresis_loop(DahlFriction(sigma0, fc, 0.0), amplitude, 8, per_period)
    f = sigma0 * z  # [N m], fv = 0
    # Closure: the loop repeats (the transient decays as exp(-4 A / zmax) per period).
    assert abs(z[-1] - z[0]) < 1e-9 * z_max
    area = float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(q)))  # [N m rad]: loop of f dq
    # Closed form of the steady Dahl loop, rate independent: upper branch
    # z(q) = zmax - (zmax + z*) exp(-(q + A) / zmax), z* = zmax tanh(A / zmax),
    # area = 2 sigma0 * integral of z over [-A, A].
    z_star = z_max * np.tanh(amplitude / z_max)
    exact = (
        2
        * sigma0
        * (2 * amplitude * z_max - (z_max + z_star) * z_max * -np.expm1(-2 * amplitude / z_max))
    )
    assert 0 < area <= 4 * fc * amplitude
    np.testing.assert_allclose(area, exact, rtol=1e-5)


def test_lugre_hysteresis_loop_has_positive_area_and_closes() -> None:
    model = LuGreFriction(1500.0, 2.0, 0.0, 1.5, 2.0, 0.01)
    amplitude = 2.0 / 1500.0  # [rad] ~ fs / sigma0
    per_period = 4000
    q, z, f = _hysteresis_loop(model, amplitude, 8, per_period)
    assert abs(z[-1] - z[0]) < 1e-9 * amplitude
    area = float(np.sum(f * np.diff(q)))  # [N m rad]
    assert area > 0.05 * 4 * 1.5 * amplitude  # a fat loop, not a line through zero
    # |sigma0 z| <= fs, and |dz/dt| <= |v| (1 + fs / fc) since g >= fc and |z| <= fs / sigma0:
    # the loop integral of f dq is at most 4 fs A + sigma1 (1 + fs / fc) * integral of v^2.
    v_squared_integral = float(np.sum(np.diff(q) ** 2)) * per_period  # [rad^2/s]
    assert area <= 4 * 2.0 * amplitude + 2.0 * (1 + 2.0 / 1.5) * v_squared_integral


# --- passivity ----------------------------------------------------------------------------


def _exact_zv_integral(z0: float, v: float, a: float, h: float) -> float:
    """``integral_0^h z v dt`` for ``dz/dt = v - a z`` with v, a held (a > 0 iff v != 0)."""
    if v == 0.0:
        return 0.0
    z_inf = v / a
    return float(v * (z_inf * h + (z0 - z_inf) * -np.expm1(-a * h) / a))


velocity_histories = st.lists(
    st.tuples(
        st.one_of(st.just(0.0), st.floats(-10.0, 10.0)),  # v [rad/s]
        st.floats(1e-5, 0.05),  # duration [s]
    ),
    min_size=1,
    max_size=40,
)


@given(history=velocity_histories, z0_fraction=st.floats(-2.0, 2.0))
@settings(max_examples=200, deadline=None)
def test_dahl_is_passive(history: list[tuple[float, float]], z0_fraction: float) -> None:
    """Storage ``V = sigma0 z^2 / 2``: ``dV/dt = sigma0 z v - sigma0 a z^2 <= sigma0 z v``,
    so ``integral sigma0 z v dt >= V(T) - V(0)`` for any start, and adding
    ``fv v^2 >= 0``, ``integral f v dt >= V(T) - V(0)``."""
    sigma0, fc, fv = 1500.0, 1.5, 0.5
    model = DahlFriction(sigma0, fc, fv)
    z = np.array([z0_fraction * fc / sigma0])
    z_start = float(z[0])
    supplied = 0.0  # [J]: integral of sigma0 z v
    viscous = 0.0  # [J]: integral of fv v^2
    for v, h in history:
        supplied += sigma0 * _exact_zv_integral(float(z[0]), v, sigma0 * abs(v) / fc, h)
        viscous += fv * v * v * h
        z = model.step(z, np.array([v]), h)
    stored = 0.5 * sigma0 * (float(z[0]) ** 2 - z_start**2)
    tol = 1e-12 * (sigma0 * (fc / sigma0) ** 2 * 4 + abs(supplied))
    assert supplied >= stored - tol
    assert supplied + viscous >= stored - tol


@given(history=velocity_histories, z0_fraction=st.floats(-1.0, 1.0))
@settings(max_examples=200, deadline=None)
def test_lugre_bristle_map_is_passive(
    history: list[tuple[float, float]], z0_fraction: float
) -> None:
    """The same storage argument for LuGre: ``dV/dt = sigma0 z v - sigma0 |v| / g(v) z^2
    <= sigma0 z v`` (``g > 0``), so ``integral sigma0 z v dt >= sigma0/2 (z(T)^2 - z(0)^2)``.
    This bounds the bristle part ``v -> sigma0 z`` only: passivity of the full force with
    ``sigma1 dz/dt`` needs an extra condition on ``sigma1``, which is not claimed here.
    The state stays in the invariant set ``|z| <= fs / sigma0`` when it starts inside."""
    sigma0, fc, fs, vs = 1500.0, 1.5, 2.0, 0.05
    model = LuGreFriction(sigma0, 2.0, 0.5, fc, fs, vs)
    z = np.array([z0_fraction * fs / sigma0])
    z_start = float(z[0])
    supplied = 0.0
    for v, h in history:
        a = sigma0 * abs(v) / float(lugre_g(np.array(v), np.array(fc), np.array(fs), np.array(vs)))
        supplied += sigma0 * _exact_zv_integral(float(z[0]), v, a, h)
        z = model.step(z, np.array([v]), h)
        assert abs(z[0]) <= fs / sigma0 * (1 + 1e-12)
    stored = 0.5 * sigma0 * (float(z[0]) ** 2 - z_start**2)
    tol = 1e-12 * (sigma0 * (fs / sigma0) ** 2 + abs(supplied))
    assert supplied >= stored - tol


# --- the exact step against a tight reference ---------------------------------------------

# h * a from slow (1e-3) to fast (1e2) motion; both signs of v; starts inside and outside.
STEP_RATES = np.logspace(-3, 2, 11)
STEP_SPEEDS = [1e-3, 0.1, 10.0]  # [rad/s]
STEP_STARTS = [0.0, 0.5, -1.0, 2.0]  # z0 / presliding length


def _radau_reference(z0: np.ndarray, v: float, a: float, h: np.ndarray, scale: float) -> np.ndarray:
    """``z(h)`` of ``dz/dt = v - a z`` by Radau, for many ``(z0, h)`` pairs at once: in the
    time ``s = t / h`` each pair is ``dz/ds = h (v - a z)`` over ``s`` in [0, 1]."""
    sol = solve_ivp(
        lambda _s, z: h * (v - a * z),
        (0.0, 1.0),
        z0,
        method="Radau",
        rtol=1e-10,
        atol=1e-14 * scale,
        jac=lambda _s, _z: np.diag(-a * h),
    )
    assert sol.success
    return np.asarray(sol.y[:, -1])


def _step_deviations(model: DahlFriction | LuGreFriction) -> tuple[float, float]:
    """Largest absolute (relative to the presliding length) and relative deviation of
    ``step`` from Radau over the grid above."""
    if isinstance(model, DahlFriction):
        scale = float(model.fc[0] / model.sigma0[0])
    else:
        scale = float(model.fs[0] / model.sigma0[0])
    rates, starts = np.meshgrid(STEP_RATES, STEP_STARTS)
    z0 = starts.ravel() * scale  # (k,) [rad]
    worst_abs = worst_rel = 0.0
    for speed in STEP_SPEEDS:
        for v in (speed, -speed):
            if isinstance(model, DahlFriction):
                a = float(dahl_rate(np.array(v), model.sigma0[0], model.fc[0]))
            else:
                g = float(lugre_g(np.array(v), model.fc[0], model.fs[0], model.vs[0]))
                a = float(model.sigma0[0]) * abs(v) / g
            h = rates.ravel() / a  # (k,) [s]
            ref = _radau_reference(z0, v, a, h, scale)
            got = np.array(
                [model.step(z0[i : i + 1], np.array([v]), float(h[i]))[0] for i in range(h.size)]
            )
            worst_abs = max(worst_abs, float(np.max(np.abs(got - ref))) / scale)
            worst_rel = max(worst_rel, float(np.max(np.abs(got - ref) / np.abs(ref))))
    return worst_abs, worst_rel


@pytest.mark.parametrize(
    "model",
    [DahlFriction(1500.0, 1.5, 0.5), LuGreFriction(1500.0, 2.0, 0.5, 1.5, 2.0, 0.05)],
    ids=["dahl", "lugre"],
)
def test_step_matches_radau(model: DahlFriction | LuGreFriction) -> None:
    worst_abs, worst_rel = _step_deviations(model)
    print(f"{type(model).__name__}.step vs Radau: abs {worst_abs:.2e} zmax, rel {worst_rel:.2e}")
    assert worst_abs < 1e-8
    assert worst_rel < 1e-7


@pytest.mark.parametrize(
    "model",
    [DahlFriction(1500.0, 1.5, 0.5), LuGreFriction(1500.0, 2.0, 0.5, 1.5, 2.0, 0.05)],
    ids=["dahl", "lugre"],
)
def test_step_is_unconditionally_stable(model: DahlFriction | LuGreFriction) -> None:
    rng = np.random.default_rng(3)
    bound = float(model.fc[0] if isinstance(model, DahlFriction) else model.fs[0]) / 1500.0
    for z0 in (0.0, 0.7 * bound, -3.0 * bound):
        z = np.array([z0])
        limit = max(abs(z0), bound) * (1 + 1e-12)
        for _ in range(300):
            v = rng.choice([-1.0, 1.0]) * 10.0 ** rng.uniform(-3, 1)  # [rad/s]
            a = 1500.0 * abs(v) / 1.5  # a rough rate, enough to spread a h over 1e-3 .. 1e4
            h = 10.0 ** rng.uniform(-3, 4) / a
            z = model.step(z, np.array([v]), h)
            assert np.isfinite(z[0])
            assert abs(z[0]) <= limit


def test_step_at_rest_freezes_the_state_without_warnings() -> None:
    model = DahlFriction(SIGMA0, FC, FV)
    z = np.array([3e-4, -7e-4])
    with np.errstate(all="raise"):
        np.testing.assert_array_equal(model.step(z, np.zeros(2), 10.0), z)
        np.testing.assert_array_equal(model.state_rate(z, np.zeros(2)), np.zeros(2))
        tiny = model.step(z, np.array([1e-300, -5e-324]), 1.0)
    np.testing.assert_allclose(tiny, z, rtol=1e-12)


def test_state_rate_matches_the_equations() -> None:
    rng = np.random.default_rng(7)
    z, v = rng.normal(size=2) * 1e-3, rng.normal(size=2)
    dahl = DahlFriction(SIGMA0, FC, FV)
    np.testing.assert_allclose(
        dahl.state_rate(z, v), v - np.asarray(SIGMA0) / np.asarray(FC) * np.abs(v) * z
    )
    np.testing.assert_allclose(dahl.force(z, v), np.asarray(SIGMA0) * z + np.asarray(FV) * v)
    lugre = LuGreFriction(SIGMA0, [2.0, 1.0], FV, FC, [2.0, 0.8], [0.05, 0.1])
    g = lugre_g(v, np.asarray(FC), np.array([2.0, 0.8]), np.array([0.05, 0.1]))
    rate = v - np.asarray(SIGMA0) * np.abs(v) / g * z
    np.testing.assert_allclose(lugre.state_rate(z, v), rate)
    np.testing.assert_allclose(
        lugre.force(z, v), np.asarray(SIGMA0) * z + np.array([2.0, 1.0]) * rate + np.asarray(FV) * v
    )


def test_presliding_length() -> None:
    np.testing.assert_allclose(DahlFriction(SIGMA0, FC, FV).presliding_length, [1e-3, 1e-3])


# --- contract, for every model ------------------------------------------------------------


@pytest.fixture(params=sorted(MODEL_FACTORIES))
def model(request: pytest.FixtureRequest) -> FrictionModel:
    return MODEL_FACTORIES[request.param]()


def test_contract_shapes(model: FrictionModel) -> None:
    n = model.n_joints
    assert n == 2
    assert model.state_dim in (0, n)
    z = model.initial_state()
    assert z.shape == (model.state_dim,)
    np.testing.assert_array_equal(z, 0.0)
    v = np.array([0.3, -2.0])
    assert model.force(z, v).shape == (n,)
    assert model.state_rate(z, v).shape == (model.state_dim,)
    assert model.step(z, v, 1e-3).shape == (model.state_dim,)
    assert model.steady_state(v).shape == (n,)


def test_contract_zero_velocity_and_state_give_zero_force(model: FrictionModel) -> None:
    np.testing.assert_array_equal(model.force(model.initial_state(), np.zeros(2)), 0.0)


def test_contract_step_zero_is_identity(model: FrictionModel) -> None:
    z = np.full(model.state_dim, 4e-4)
    np.testing.assert_array_equal(model.step(z, np.array([1.0, -3.0]), 0.0), z)


@pytest.mark.parametrize("v", [[1e-3, -1e-3], [0.5, -2.0], [-10.0, 7.0]])
def test_contract_friction_opposes_steady_sliding(model: FrictionModel, v: list[float]) -> None:
    v_arr = np.array(v)
    z = model.step(model.initial_state(), v_arr, 1e6)  # long enough to reach sliding
    f = model.force(z, v_arr)
    assert np.all(f * v_arr > 0)
    np.testing.assert_allclose(f, model.steady_state(v_arr), rtol=1e-9)


def test_contract_parameters_are_read_only(model: FrictionModel) -> None:
    assert model.parameters
    for name, value in model.parameters.items():
        assert value.shape == (2,)
        with pytest.raises(ValueError, match="read-only"):
            value[0] = 1.0
        assert getattr(model, name) is value
    assert type(model).__name__ in repr(model)


def test_scalars_broadcast_to_the_vectors_length() -> None:
    model = DahlFriction(1500.0, [1.5, 0.5, 2.0], 0.1)
    assert model.n_joints == 3
    np.testing.assert_array_equal(model.sigma0, [1500.0] * 3)
    assert DahlFriction(1.0, 1.0, 0.0).n_joints == 1
    assert ViscousFriction(0.2, n_joints=4).fv.shape == (4,)


# --- bad input ----------------------------------------------------------------------------

GOOD: dict[str, tuple[Callable[..., FrictionModel], dict[str, object]]] = {
    "viscous": (ViscousFriction, {"fv": FV}),
    "coulomb": (ViscousCoulombFriction, {"fv": FV, "fc": FC}),
    "dahl": (DahlFriction, {"sigma0": SIGMA0, "fc": FC, "fv": FV}),
    "lugre": (
        LuGreFriction,
        {"sigma0": SIGMA0, "sigma1": 1.0, "sigma2": FV, "fc": FC, "fs": [2.0, 0.8], "vs": 0.1},
    ),
}

BAD_CASES = [
    # (model, parameter, bad value, error, text the message must contain)
    ("viscous", "fv", [-0.5, 0.1], GainError, "fv must be non-negative; got [-0.5, 0.1]"),
    ("viscous", "fv", [[0.5, 0.1]], ShapeError, "fv has shape (1, 2)"),
    ("coulomb", "fc", [1.5, 0.5, 1.0], ShapeError, "fc has shape (3,); expected a scalar or (2,)"),
    ("coulomb", "fc", [0.0, 0.5], GainError, "fc must be positive; got [0.0, 0.5]"),
    (
        "dahl",
        "sigma0",
        [1500.0, np.nan],
        NonFiniteError,
        "sigma0 must be finite; got [1500.0, nan]",
    ),
    ("dahl", "sigma0", -1.0, GainError, "sigma0 must be positive; got [-1.0, -1.0]"),
    ("dahl", "fc", [np.inf, 1.0], NonFiniteError, "fc must be finite; got [inf, 1.0]"),
    ("dahl", "fv", [0.1], ShapeError, "fv has shape (1,); expected a scalar or (2,)"),
    ("dahl", "fv", "slow", WrongTypeError, "fv must be a number or a 1-D vector of numbers"),
    ("dahl", "fv", [], ShapeError, "fv has shape (0,)"),
    ("dahl", "fv", [[1.0], [1.0, 2.0]], ShapeError, "fv has a ragged nesting"),
    ("dahl", "fc", [1.0 + 2.0j, 1.0], WrongTypeError, "got list [(1+2j), 1.0]"),
    ("dahl", "fc", True, WrongTypeError, "got bool True"),
    ("dahl", "fc", ["1", "2"], WrongTypeError, "got list ['1', '2']"),
    ("dahl", "fc", [10**400, 1.0], NonFiniteError, "fc must be finite"),
    ("dahl", "sigma0", 1e300, GainError, "sigma0 must be at most 1e+12"),
    ("dahl", "fc", 1e-300, GainError, "fc must be at least 1e-12"),
    ("viscous", "fv", 1e13, GainError, "fv must be at most 1e+12"),
    ("lugre", "sigma1", -1.0, GainError, "sigma1 must be non-negative; got [-1.0, -1.0]"),
    ("lugre", "vs", 0.0, GainError, "vs must be positive; got [0.0, 0.0]"),
    ("lugre", "fs", [1.0, 0.8], GainError, "fs must be greater than or equal to fc = [1.5, 0.5]"),
    ("lugre", "sigma2", [np.nan, 0.1], NonFiniteError, "sigma2 must be finite; got [nan, 0.1]"),
]


@pytest.mark.parametrize(
    ("kind", "name", "value", "error", "message"),
    BAD_CASES,
    ids=[f"{c[0]}-{c[1]}-{c[3].__name__}" for c in BAD_CASES],
)
def test_bad_parameters_raise_named_errors(
    kind: str, name: str, value: object, error: type[OpfricError], message: str
) -> None:
    cls, good = GOOD[kind]
    kwargs = {**good, name: value}
    with pytest.raises(error) as info:
        cls(**kwargs)
    assert isinstance(info.value, OpfricError)
    assert message in str(info.value)
    assert info.value.name == name  # type: ignore[attr-defined]


def test_bad_n_joints() -> None:
    with pytest.raises(GainError, match=r"n_joints must be an integer in \[1, 10000\]; got 0"):
        DahlFriction(1.0, 1.0, 1.0, n_joints=0)
    for bad in (2.5, True, "2", 10**30):
        with pytest.raises(GainError, match="n_joints must be an integer"):
            DahlFriction(1.0, 1.0, 1.0, n_joints=bad)
    with pytest.raises(ShapeError, match=r"fc has shape \(2,\); expected a scalar or \(3,\)"):
        DahlFriction(1.0, [1.0, 2.0], 1.0, n_joints=3)


@pytest.mark.parametrize(
    "model",
    [
        DahlFriction(1e12, 1e-12, 1e12),  # the stiffest, weakest bristles allowed
        DahlFriction(1e-12, 1e12, 0.0),  # the softest, strongest
        LuGreFriction(1e12, 1e12, 1e12, 1e-12, 1e12, 1e-12),
        LuGreFriction(1e-12, 0.0, 0.0, 1e-12, 1e-12, 1e12),
    ],
    ids=["dahl-stiff", "dahl-soft", "lugre-stiff", "lugre-soft"],
)
def test_the_parameter_range_keeps_every_step_finite(model: FrictionModel) -> None:
    """At the corners of [PARAMETER_MIN, PARAMETER_MAX] (where DahlFriction(1e300, 1e-10, 0)
    used to step to NaN at rest), the exact update stays finite and within its bound."""
    bound = model.presliding_length  # type: ignore[attr-defined]
    z = model.initial_state()
    for h in (0.0, 1e-7, 1e-3, 1.0):
        for speed in (0.0, 1e-6, -1e-6, 1e6, -1e6):
            v = np.array([speed])
            z_next = model.step(z, v, h)
            assert np.all(np.isfinite(z_next))
            assert np.all(np.abs(z_next) <= np.maximum(np.abs(z), bound) * (1 + 1e-12))
            assert np.all(np.isfinite(model.force(z_next, v)))
            z = z_next
