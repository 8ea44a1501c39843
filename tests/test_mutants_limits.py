"""A joint exactly at a limit counts as having reached it, at either end (a survivor of
the sampled mutation run, docs/mutation.md)."""

from __future__ import annotations

import dataclasses

import pytest

import opfric

from .pelican_setup import controller, observer, plant


@pytest.mark.parametrize("end", ["lower", "upper"])
def test_a_joint_exactly_at_its_limit_has_reached_it(pelican, end):
    friction = plant()
    ctrl, q0 = controller(pelican, observer(friction))
    run = opfric.simulate(pelican, ctrl, friction=friction, q0=q0, duration=0.01)
    limits = run.settings["joint_limits"]
    assert not run.metrics().joint_limit_hit
    j = limits["names"].index("elbow")
    q = run.q.copy()
    q[4, limits["q_index"][j]] = limits[end][j]
    m = dataclasses.replace(run, q=q).metrics()
    assert m.joint_limit_joints == ("elbow",)
    assert m.joint_limit_time == run.t[4]
