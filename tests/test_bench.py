"""The benchmark code runs (tiny counts) and reports every field; no timing is asserted."""

from __future__ import annotations

import json

import numpy as np
import pytest

from opfric import bench


@pytest.fixture(scope="module")
def quick_result():
    return bench.run(quick=True)


def test_bench_reports_every_field(quick_result):
    result = quick_result
    assert {"machine", "control_step", "simulation", "scaling", "targets"} <= set(result)
    assert {"cpu", "python", "numpy", "pinocchio", "numba"} <= set(result["machine"])
    arms = {(r["arm"], r["compensation"]) for r in result["control_step"]}
    assert arms == {(a, c) for a in ("pelican", "ur5") for c in bench.COMPENSATIONS}
    for row in result["control_step"]:
        for key in ("step_us", "floor_us", "reference_us"):
            assert row[key] > 0
        assert row["step_over_floor"] == pytest.approx(row["step_us"] / row["floor_us"])
    for sim in result["simulation"]:
        assert sim["real_time_factor"] > 0
        # the quick runs are short, but the deviation from Radau is a real measurement
        assert 0 < sim["max_tip_deviation_m"] < 1e-4
    nv = [r["nv"] for r in result["scaling"]]
    assert nv[:3] == [2, 3, 6] and max(nv) >= 12
    json.dumps(result)  # machine-readable as it is


def test_report_and_plot(quick_result, tmp_path):
    text = bench.format_report(quick_result)
    assert "step/floor" in text and "x real time" in text and "planar chain" in text
    out = bench.plot_scaling(quick_result, tmp_path / "scaling.png")
    assert out.stat().st_size > 1000


def test_planar_chain_is_a_chain(rng):
    robot = bench.planar_chain(5)
    assert robot.nv == 5
    # stretched straight down, the tip is 5 x 0.2 m below the base
    terms = robot.frame_terms(robot.neutral())
    np.testing.assert_allclose(terms.position, [0.0, 0.0, -1.0], atol=1e-12)
    # gravity torque at the shoulder, chain tilted by 90 degrees: sum of m g x_com
    q = robot.neutral()
    q[0] = np.pi / 2
    g0 = robot.gravity(q)[0]
    assert abs(g0) == pytest.approx(9.81 * sum(0.1 + 0.2 * i for i in range(5)), rel=1e-9)
