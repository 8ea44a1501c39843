"""The plant (opfric.sim.simulator.Plant): torque clipping, checks, the Radau guard."""

from __future__ import annotations

import time

import numpy as np
import pytest

import opfric
from opfric.exceptions import ChoiceError, GainError, ShapeError, SimulationError, WrongTypeError
from opfric.sim.simulator import Plant

from .pelican_setup import controller, observer, plant

BACKENDS = ("numba", "numpy")


@pytest.mark.parametrize("backend", BACKENDS)
def test_clipping_clips_and_flags_both_sides(pelican, backend):
    p = Plant(pelican, plant(), backend=backend)
    limit = np.array([150.0, 15.0])
    cases = [
        ([200.0, -20.0], [150.0, -15.0], [True, True]),
        ([-200.0, 20.0], [-150.0, 15.0], [True, True]),
        ([10.0, -20.0], [10.0, -15.0], [False, True]),
        ([-151.0, 14.0], [-150.0, 14.0], [True, False]),
        ([-150.0, 15.0], [-150.0, 15.0], [False, False]),  # at the limit: not clipped
    ]
    for tau, clipped, flags in cases:
        t = np.array(tau)
        saturated = np.zeros(2, dtype=bool)
        assert p.clip_torque(t, limit, saturated)
        np.testing.assert_array_equal(t, clipped)
        np.testing.assert_array_equal(saturated, flags)
    t = np.array([np.nan, -20.0])
    saturated = np.zeros(2, dtype=bool)
    assert not p.clip_torque(t, limit, saturated)
    assert t[1] == -15.0 and saturated[1]


def test_simulated_runs_flag_exactly_the_clipped_samples_on_both_sides(pelican):
    """A stiff law saturates both joints both ways; the flags are |tau| at its limit."""
    runs = []
    for backend in BACKENDS:
        ctrl, q0 = controller(pelican, observer(plant()))
        ctrl.kp = [4000.0, 4000.0]
        with pytest.warns(opfric.exceptions.SaturationWarning, match="clipped"):
            traj = opfric.simulate(
                pelican, ctrl, friction=plant(), q0=q0, duration=0.3, backend=backend
            )
        limit = pelican.effort_limit
        at_limit = np.isclose(np.abs(traj.tau), limit, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(traj.saturated, at_limit)
        assert np.abs(traj.tau).max(axis=0) == pytest.approx(limit)
        clipped = traj.tau[traj.saturated]
        assert (clipped < 0).any() and (clipped > 0).any()  # both sides were clipped
        runs.append(traj)
    np.testing.assert_array_equal(runs[0].saturated, runs[1].saturated)
    np.testing.assert_allclose(runs[0].q, runs[1].q, atol=1e-9)


@pytest.mark.parametrize("backend", BACKENDS)
def test_speed_check(pelican, backend):
    p = Plant(pelican, plant(), backend=backend)
    assert p.within_speed(np.array([1.0, -2.0]), 2.0)
    assert not p.within_speed(np.array([1.0, -2.5]), 2.0)
    assert not p.within_speed(np.array([np.nan, 0.0]), 2.0)


def test_radau_reference_stops_at_a_coulomb_discontinuity_in_seconds(pelican):
    """sign(qd) at qd = 0 makes Radau shrink its step without end: it must give up."""
    ctrl, q0 = controller(pelican, observer(plant()))
    friction = opfric.ViscousCoulombFriction([0.5, 0.1], [55, 55])
    t0 = time.monotonic()
    with pytest.raises(SimulationError, match=r"'radau' reference.*20000 evaluations.*'splitting'"):
        opfric.simulate(pelican, ctrl, friction=friction, q0=q0, integrator="radau", duration=0.002)
    assert time.monotonic() - t0 < 60  # a guard against the hang itself, not a timing claim
    # the same run with the default integrator completes
    traj = opfric.simulate(pelican, ctrl, friction=friction, q0=q0, duration=0.002)
    assert traj.status == "complete"


def test_radau_budget_is_a_keyword_and_smooth_periods_stay_within_it(pelican):
    _, q0 = controller(pelican, observer(plant()))
    tight = Plant(pelican, plant(), integrator="radau", max_evaluations=5)
    with pytest.raises(SimulationError, match="spent its 5 evaluations"):
        tight.advance(q0, np.array([0.5, -0.5]), np.zeros(2), np.zeros(2), 1e-3)
    ok = Plant(pelican, plant(), integrator="radau")
    q, v, z = ok.advance(q0, np.array([0.5, -0.5]), np.zeros(2), np.zeros(2), 1e-3)
    assert np.all(np.isfinite(np.concatenate([q, v, z])))


@pytest.mark.parametrize(
    ("kwargs", "error", "message"),
    [
        ({"friction": None}, WrongTypeError, "friction must be a FrictionModel"),
        ({"friction": "dahl"}, WrongTypeError, "friction must be a FrictionModel"),
        ({"friction": opfric.ViscousFriction([0.1, 0.2, 0.3])}, ShapeError, "for 2 joints"),
        ({"substeps": 0}, GainError, "substeps must be a whole number from 1 to 1000; got 0"),
        ({"substeps": 1.5}, GainError, "substeps must be a whole number"),
        ({"substeps": float("nan")}, GainError, "substeps must be a whole number"),
        ({"substeps": True}, GainError, "substeps must be a whole number"),
        ({"substeps": "2"}, GainError, "substeps must be a whole number"),
        ({"integrator": "rk4"}, ChoiceError, "'radau', 'splitting'"),
        ({"backend": "cuda"}, ChoiceError, "'auto', 'numba', 'numpy'"),
        ({"max_evaluations": -3}, GainError, "max_evaluations must be a positive integer"),
    ],
)
def test_bad_plant_arguments_are_named(pelican, kwargs, error, message):
    args = {"friction": plant(), **kwargs}
    friction = args.pop("friction")
    with pytest.raises(error, match=message):
        Plant(pelican, friction, **args)


def test_plant_needs_a_robot():
    with pytest.raises(WrongTypeError, match="robot must be a Robot"):
        Plant("pelican", plant())  # type: ignore[arg-type]
