"""The compiled arithmetic (numba) against the plain NumPy path written from the equations."""

from __future__ import annotations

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
    for _ in range(15):  # a sequence of samples: the observer state must evolve the same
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
