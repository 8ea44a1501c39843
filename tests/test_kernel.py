"""The compiled arithmetic (numba) against the plain NumPy path written from the equations."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import opfric
from opfric.sim.simulator import Plant

from .pelican_setup import controller, observer, plant

COMPENSATIONS = {
    "none": lambda f: opfric.NoCompensation(),
    "viscous": lambda f: opfric.ViscousCompensation(f.fv),
    "coulomb": lambda f: opfric.ViscousCoulombCompensation(f.fv, f.fc),
    "dahl": lambda f: opfric.DahlObserver(f, k0=np.full(f.n_joints, 0.004)),
    "dahl-euler": lambda f: opfric.DahlObserver(f, k0=np.full(f.n_joints, 0.004), method="euler"),
}


def _arm(name, request):
    robot = request.getfixturevalue(name)
    if name == "pelican":
        return robot, opfric.PositionTask(robot, axes="xz")
    if name == "z1_3dof":
        return robot, opfric.PositionTask(robot, axes="xyz")
    return robot, opfric.PoseTask(robot)


@pytest.mark.parametrize("comp", sorted(COMPENSATIONS))
@pytest.mark.parametrize("arm", ["pelican", "ur5", "kinova", "z1_3dof"])
def test_compiled_step_equals_numpy_step(arm, comp, request, rng):
    robot, task = _arm(arm, request)
    n = robot.nv
    friction = opfric.DahlFriction(sigma0=np.full(n, 800.0), fc=np.full(n, 0.8), fv=0.1)
    made = {}
    for backend in ("numba", "numpy"):
        ctrl = opfric.ResolvedAccelerationController(
            task, kp=np.linspace(30, 60, n), kv=20, compensation=COMPENSATIONS[comp](friction),
            backend=backend, check_margins=False,
        )  # fmt: skip
        assert ctrl.backend == backend
        made[backend] = ctrl
    q_goal = robot.random_configuration(rng, margin=0.3)
    for ctrl in made.values():
        ctrl.set_target(task.output(q_goal), q_guess=q_goal)
        ctrl.reset(q_goal, z_hat0=None)
    _assert_same_steps(made, robot, rng)


def _assert_same_steps(made, robot, rng, steps=15):
    """Both controllers of ``made`` (by backend) step alike through random samples."""
    n = robot.nv
    for _ in range(steps):  # a sequence of samples: the observer state must evolve the same
        q = robot.random_configuration(rng, margin=0.3)
        v = rng.uniform(-2, 2, n)
        tau = {b: c.step(q, v) for b, c in made.items()}
        np.testing.assert_allclose(tau["numba"], tau["numpy"], rtol=1e-9, atol=1e-9)
        a, b = made["numba"], made["numpy"]
        np.testing.assert_allclose(a.last_u, b.last_u, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(a.last_error, b.last_error, atol=1e-12)
        np.testing.assert_allclose(a.last_z_hat, b.last_z_hat, atol=1e-12)
        np.testing.assert_allclose(a.compensation.z_hat, b.compensation.z_hat, atol=1e-12)
        np.testing.assert_allclose(a.last_state.jacobian, b.last_state.jacobian, atol=1e-12)
        np.testing.assert_allclose(a.last_y_desired, b.last_y_desired, atol=1e-12)
        assert a.time == b.time


@pytest.mark.parametrize("kind", ["minimum jerk", "waypoints"])
@pytest.mark.parametrize("arm", ["pelican", "ur5", "kinova", "z1_3dof"])
def test_compiled_tracking_step_equals_numpy_step(arm, kind, request, rng):
    """The feed-forward law on a moving reference: the compiled step evaluates y_d(t_k)
    on its own clock as the NumPy path does (a 15 ms path, so that the steps cross it)."""
    robot, task = _arm(arm, request)
    n = robot.nv
    friction = opfric.DahlFriction(sigma0=np.full(n, 800.0), fc=np.full(n, 0.8), fv=0.1)
    q0 = robot.random_configuration(rng, margin=0.3)
    y0 = task.output(q0)
    step = np.r_[0.02, -0.01, 0.015, 0.08, -0.05, 0.1][: task.dim]
    if kind == "minimum jerk":
        reference = opfric.MinimumJerk(y0, y0 + step, 0.012, start_time=0.002)
    else:
        points = [y0, y0 + 0.5 * step, y0 + step * [1.0, -0.5, 1.0, 0.5, 1.0, -1.0][: task.dim]]
        reference = opfric.Waypoints(points, [0.0, 0.006, 0.015])
    made = {}
    for backend in ("numba", "numpy"):
        ctrl = opfric.ResolvedAccelerationController(
            task, kp=np.linspace(30, 60, n), kv=20, compensation=COMPENSATIONS["dahl"](friction),
            backend=backend, check_margins=False,
        )  # fmt: skip
        ctrl.set_reference(reference, q_guess=q0)
        ctrl.reset(q0)
        made[backend] = ctrl
    _assert_same_steps(made, robot, rng, steps=20)
    bound = reference.bind(task)
    np.testing.assert_allclose(made["numba"].last_y_desired, bound.sample(0.019).y, atol=1e-12)


@pytest.mark.parametrize(
    "friction",
    [
        opfric.DahlFriction(sigma0=[1500, 500], fc=[1.5, 0.5], fv=[0.5, 0.1]),
        opfric.ViscousFriction([0.5, 0.1]),
        opfric.ViscousCoulombFriction([0.5, 0.1], [1.5, 0.5]),
    ],
    ids=repr,
)
def test_compiled_plant_step_equals_numpy(pelican, kinova, friction, rng):
    for robot in (pelican, kinova):
        fr = friction
        if robot.nv != 2:
            fr = type(friction)(
                **{k: np.resize(v, robot.nv) for k, v in friction.parameters.items()}
            )
        fast = Plant(robot, fr, substeps=3, backend="numba")
        slow = Plant(robot, fr, substeps=3, backend="numpy")
        assert (fast.backend, slow.backend) == ("numba", "numpy")
        for _ in range(10):
            q = robot.random_configuration(rng)
            v = rng.uniform(-2, 2, robot.nv)
            z = rng.uniform(-1e-3, 1e-3, fr.state_dim)
            tau = rng.uniform(-5, 5, robot.nv)
            out_fast = fast.advance(q, v, z, tau, 1e-3)
            out_slow = slow.advance(q, v, z, tau, 1e-3)
            for a, b in zip(out_fast, out_slow, strict=True):
                np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-13)


def test_lugre_runs_the_numpy_path(pelican):
    lugre = opfric.LuGreFriction(
        sigma0=[1500, 500], sigma1=[5, 1], sigma2=[0.5, 0.1], fc=[1.5, 0.5], fs=[2, 0.7], vs=0.1
    )
    assert Plant(pelican, lugre).backend == "numpy"
    with pytest.raises(opfric.OpfricError, match=r"backend 'numba'.*LuGre"):
        Plant(pelican, lugre, backend="numba")


def test_whole_runs_agree(pelican):
    friction = plant()
    runs = []
    for backend in ("numba", "numpy"):
        ctrl, q0 = controller(pelican, observer(friction))
        ctrl = opfric.ResolvedAccelerationController(
            ctrl.task, kp=ctrl.kp, kv=ctrl.kv, compensation=observer(friction), backend=backend
        )
        ctrl.set_target([0.1, 0.35], q_guess=q0)
        runs.append(
            opfric.simulate(pelican, ctrl, friction=friction, q0=q0, duration=1.0, backend=backend)
        )
    np.testing.assert_allclose(runs[0].y, runs[1].y, atol=1e-10)
    np.testing.assert_allclose(runs[0].z_hat, runs[1].z_hat, atol=1e-10)
    np.testing.assert_array_equal(runs[0].saturated, runs[1].saturated)


def test_subclasses_with_their_own_maths_run_the_numpy_path(pelican):
    class HalfObserver(opfric.DahlObserver):
        def torque(self, v):
            return 0.5 * super().torque(v)

    class Shifted(opfric.PositionTask):
        def evaluate(self, terms):
            return super().evaluate(terms)

    friction = plant()
    task = opfric.PositionTask(pelican, axes="xz")
    ctrl = opfric.ResolvedAccelerationController(
        task, kp=55, kv=30, compensation=HalfObserver(friction, k0=[0.0075, 0.0025])
    )
    assert ctrl.backend == "numpy"
    assert Shifted(pelican, axes="xz").kernel_spec() is None

    class StiffDahl(opfric.DahlFriction):
        def force(self, z, v):
            return 2.0 * super().force(z, v)

    stiff = StiffDahl(sigma0=[1500, 500], fc=[1.5, 0.5], fv=[0.5, 0.1])
    assert Plant(pelican, stiff).backend == "numpy"
    assert Plant(pelican, friction).backend == "numba"


# --- the edges of the compiled path -----------------------------------------------------


def _pair(task, friction, comp=None):
    """The same controller on both backends, target at the start (regulation about q)."""
    made = {}
    for backend in ("numba", "numpy"):
        compensation = comp(friction) if comp else COMPENSATIONS["dahl"](friction)
        made[backend] = opfric.ResolvedAccelerationController(
            task, kp=np.linspace(30, 60, task.dim), kv=20, compensation=compensation,
            backend=backend, check_margins=False,
        )  # fmt: skip
    return made


def _assert_same_step(made, q, v, *, rtol=1e-9):
    tau = {b: c.step(q, v) for b, c in made.items()}
    scale = np.abs(tau["numpy"]).max()
    np.testing.assert_allclose(tau["numba"], tau["numpy"], rtol=0, atol=rtol * scale)
    a, b = made["numba"], made["numpy"]
    ja, jb = a.last_state.jacobian, b.last_state.jacobian
    np.testing.assert_allclose(ja, jb, rtol=0, atol=rtol * np.abs(jb).max())
    np.testing.assert_allclose(a.last_z_hat, b.last_z_hat, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(a.compensation.z_hat, b.compensation.z_hat, rtol=1e-12, atol=1e-15)
    return tau


@pytest.mark.parametrize("pitch", [np.pi / 2 - 5e-4, -np.pi / 2 + 5e-4, np.pi / 2 - 9e-4])
def test_backends_agree_next_to_the_rpy_singularity(ur5, pitch):
    """Inside the old gimbal band |pitch| > pi/2 - 1e-3: Pinocchio 4's true roll and yaw."""
    task = opfric.PoseTask(ur5)
    q_ref = ur5.q_from_angles([0.2, -1.2, 1.4, -1.3, -1.4, 0.3])
    y = task.output(q_ref)
    y[4] = pitch
    q = task.inverse_kinematics(y, q_ref)
    assert task.output(q)[4] == pytest.approx(pitch, abs=1e-9)
    friction = opfric.DahlFriction(sigma0=np.full(6, 800.0), fc=np.full(6, 0.8), fv=0.1)
    made = _pair(task, friction)
    y_d = y.copy()
    y_d[:3] += 0.01
    for ctrl in made.values():
        ctrl.set_target(y_d, q_guess=q)
        ctrl.reset(q)
    rng = np.random.default_rng(3)
    for v in (np.zeros(6), rng.uniform(-0.5, 0.5, 6)):
        _assert_same_step(made, q, v)
        np.testing.assert_allclose(
            made["numba"].last_output[3:], made["numpy"].last_output[3:], atol=1e-12
        )


@pytest.mark.parametrize("speed", [0.0, 1e-13, 1e-3])
def test_backends_agree_at_rest_and_below_the_series_limit(pelican, speed):
    """v = 0 (Psi = 0) and Psi dt below the series limit 1e-12 take the series branch."""
    friction = opfric.DahlFriction(sigma0=[1500, 500], fc=[1.5, 0.5], fv=[0.5, 0.1])
    assert (friction.sigma0 / friction.fc * speed * 1e-3 < 1e-12).all() == (speed < 1e-9)
    task = opfric.PositionTask(pelican, axes="xz")
    made = _pair(task, friction)
    q = task.inverse_kinematics([0.3, -0.4], [0.5, 1.5])
    for ctrl in made.values():
        ctrl.set_target([0.32, -0.38], q_guess=q)
        ctrl.reset(q, z_hat0=[3e-4, -2e-4])
    v = np.array([speed, -speed])
    for _ in range(5):
        _assert_same_step(made, q, v)
    fast = Plant(pelican, friction, backend="numba")
    slow = Plant(pelican, friction, backend="numpy")
    z = np.array([4e-4, -1e-4])
    tau = np.array([3.0, -1.0])
    compiled, reference = fast.advance(q, v, z, tau, 1e-3), slow.advance(q, v, z, tau, 1e-3)
    for a, b in zip(compiled, reference, strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("arm", ["pelican", "ur5"])
@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_an_exactly_singular_start_is_a_singularity_on_both_backends(arm, backend, request):
    """q0 = neutral(): the Pelican stretched out, ur5's wrist aligned; no ZeroDivisionError."""
    robot = request.getfixturevalue(arm)
    task = opfric.PositionTask(robot, axes="xz") if arm == "pelican" else opfric.PoseTask(robot)
    friction = opfric.DahlFriction(np.full(robot.nv, 800.0), np.full(robot.nv, 0.8), 0.1)
    ctrl = opfric.ResolvedAccelerationController(
        task, kp=50, kv=20, compensation=COMPENSATIONS["dahl"](friction), backend=backend,
        check_margins=False,
    )  # fmt: skip
    q_goal = robot.random_configuration(np.random.default_rng(5), margin=0.3)
    ctrl.set_target(task.output(q_goal), q_guess=q_goal)
    with warnings.catch_warnings():  # the one sample NumPy's LU solves saturates
        warnings.simplefilter("ignore", opfric.exceptions.SaturationWarning)
        with pytest.raises(
            opfric.exceptions.SimulationSingularityError, match="kinematic singularity"
        ) as info:
            opfric.simulate(robot, ctrl, friction=friction, q0=robot.neutral(), duration=0.01)
    traj = info.value.trajectory
    assert traj is not None and len(traj) <= 1
    assert traj.status.startswith("singular")


@pytest.mark.parametrize("comp", ["dahl", "coulomb"])
def test_whole_ur5_runs_agree_to_1e_9(ur5, comp):
    """A pose move of 0.5 s (the compiled step and plant against NumPy, every sample)."""
    from .ur5_setup import ur5_case

    runs = []
    for backend in ("numba", "numpy"):
        ctrl, friction, q0, goal = ur5_case(ur5)
        law = ctrl.compensation if comp == "dahl" else COMPENSATIONS[comp](friction)
        ctrl = opfric.ResolvedAccelerationController(
            ctrl.task, kp=ctrl.kp, kv=ctrl.kv, compensation=law, backend=backend
        )
        ctrl.set_target(ctrl.task.output(goal), q_guess=goal)
        assert ctrl.backend == backend
        runs.append(
            opfric.simulate(ur5, ctrl, friction=friction, q0=q0, duration=0.5, backend=backend)
        )
    fast, slow = runs
    for name in ("q", "v", "y", "z", "z_hat"):
        np.testing.assert_allclose(getattr(fast, name), getattr(slow, name), rtol=0, atol=1e-9)
    np.testing.assert_allclose(fast.tau, slow.tau, rtol=1e-9, atol=1e-9)
    np.testing.assert_array_equal(fast.saturated, slow.saturated)
