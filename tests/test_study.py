"""The friction-mismatch study against what theory says of the laws."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from opfric.cli import main
from opfric.exceptions import ChoiceError, GainError
from opfric.experiments.paper import paper_scenario
from opfric.experiments.study import draw_scales, mismatch_study, mismatched_plant, summarise


@pytest.fixture(scope="module")
def scenario():
    return paper_scenario()


def test_no_spread_gives_the_nominal_runs(scenario):
    runs = mismatch_study(scenario, runs=1, spread=0.0, compensations=("viscous", "dahl"))
    for r in runs:
        np.testing.assert_array_equal(r.scale, 1.0)
        traj = scenario.run(r.compensation)
        y_ss = traj.metrics(window=1.0).y_ss
        assert r.error == pytest.approx(float(np.linalg.norm(traj.y_desired[-1] - y_ss)))
    by = {r.compensation: r.error for r in runs}
    assert by["dahl"] < 1e-4 < 1e-2 < by["viscous"]


def test_draws_are_seeded(scenario):
    a = draw_scales(2, runs=4, spread=0.3, seed=1)
    np.testing.assert_array_equal(a, draw_scales(2, runs=4, spread=0.3, seed=1))
    assert not np.allclose(a, draw_scales(2, runs=4, spread=0.3, seed=2))
    assert a.shape == (4, 3, 2)
    assert np.all(a > 0)
    plant = mismatched_plant(scenario.friction, a[0])
    np.testing.assert_allclose(plant.sigma0, scenario.friction.sigma0 * a[0, 0])


def test_mismatch_holds_the_static_laws_but_not_the_observer(scenario):
    runs = mismatch_study(scenario, runs=3, spread=0.3, compensations=("viscous", "dahl"))
    summary = {s.compensation: s for s in summarise(runs)}
    assert summary["dahl"].median < 0.5 * summary["viscous"].median
    assert summary["viscous"].within_1mm == 0.0


def test_with_a_mismatch_the_observer_still_reaches_the_target(scenario):
    """At rest the observer integrates K0 u = K0 J^-1 Kp ytilde: its only rest is ytilde = 0."""
    scale = draw_scales(2, runs=7, spread=0.3, seed=0)[6]  # fc +27 %/+57 %, sigma0 -18 %
    plant = mismatched_plant(scenario.friction, scale)
    traj = dataclasses.replace(scenario, plant=plant).run("dahl", duration=25.0)
    err = np.linalg.norm(traj.error, axis=1)
    at = {t: err[round(t / scenario.dt)] for t in (5.0, 15.0, 25.0)}
    assert at[5.0] > 1e-2  # slowed down by the mismatch ...
    assert at[25.0] < 0.05 * at[5.0]  # ... but not held
    assert at[25.0] < at[15.0] < at[5.0]


def test_bad_study_input(scenario):
    with pytest.raises(GainError, match="runs must be a positive integer; got 0"):
        mismatch_study(scenario, runs=0)
    with pytest.raises(GainError, match=r"spread must be a non-negative number; got -0\.1"):
        mismatch_study(scenario, spread=-0.1)
    with pytest.raises(ChoiceError, match=r"unknown compensation 'pid'.*'dahl'"):
        mismatch_study(scenario, compensations=("pid",))


def test_study_command(tmp_path, capsys):
    plot = tmp_path / "study.png"
    code = main(
        ["study", "--runs", "2", "--duration", "2", "--json", "--plot", str(plot), "--seed", "3"]
    )
    out = capsys.readouterr().out
    assert code == 0
    summary = json.loads(out)["summary"]
    assert [s["compensation"] for s in summary] == ["none", "viscous", "coulomb", "dahl"]
    assert all(s["runs"] == 2 for s in summary)
    assert plot.stat().st_size > 1000
