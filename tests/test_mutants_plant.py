"""The Radau reference integrator, where mutation testing (docs/mutation.md) found it
unchecked: its accuracy over a long period against an independent tight integration of
the same equations, and its evaluation budget counted exactly."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from opfric.exceptions import SimulationError
from opfric.sim.simulator import Plant

from .pelican_setup import plant

Q0, V0, TAU = np.array([0.5, 1.5]), np.array([0.5, -0.5]), np.array([1.0, 0.5])  # [N m]
DT = 0.05  # [s], long: the integrator's own tolerances decide its error


def test_radau_meets_its_tolerances_over_a_long_period(pelican):
    """x = (dq, qd, z) from (0, qd0, z0): qd' from (1) with the Dahl state, z' its rate;
    DOP853 at rtol 1e-12 is the truth. A looser tolerance is off by 7e-6 or more."""
    friction = plant()
    radau = Plant(pelican, friction, integrator="radau")
    got = np.concatenate(radau.advance(Q0, V0, np.zeros(2), TAU, DT))

    def rhs(_t, x):
        q = pelican.integrate(Q0, x[:2])
        a = radau.acceleration(q, x[2:4], x[4:], TAU)
        return np.concatenate((x[2:4], a, friction.state_rate(x[4:], x[2:4])))

    sol = solve_ivp(rhs, (0.0, DT), np.concatenate((np.zeros(2), V0, np.zeros(2))),
                    method="DOP853", rtol=1e-12, atol=1e-14)  # fmt: skip
    x = sol.y[:, -1]
    truth = np.concatenate((pelican.integrate(Q0, x[:2]), x[2:]))
    np.testing.assert_allclose(got, truth, rtol=0, atol=1e-8)


def test_radau_budget_is_counted_one_per_evaluation(pelican):
    """A budget of exactly the evaluations a period needs suffices; one fewer does not."""
    counting = Plant(pelican, plant(), integrator="radau")
    calls = []
    acceleration = counting.acceleration
    counting.acceleration = lambda *args: calls.append(1) or acceleration(*args)  # type: ignore[method-assign]
    counting.advance(Q0, V0, np.zeros(2), TAU, 1e-3)
    needed = len(calls)
    Plant(pelican, plant(), integrator="radau", max_evaluations=needed).advance(
        Q0, V0, np.zeros(2), TAU, 1e-3
    )
    short = Plant(pelican, plant(), integrator="radau", max_evaluations=needed - 1)
    with pytest.raises(SimulationError, match=f"spent its {needed - 1} evaluations"):
        short.advance(Q0, V0, np.zeros(2), TAU, 1e-3)
