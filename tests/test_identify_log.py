"""Friction logs: the file format, and every defect named with what the fit needs."""

from __future__ import annotations

import numpy as np
import pytest

from opfric.exceptions import FrictionLogError
from opfric.identify import FrictionLog, identify_friction
from opfric.identify.data import prepare

from .identify_setup import pelican_recording, robot


def _log(n: int = 4000, *, period: float = 1e-3) -> FrictionLog:
    t = np.arange(n) * period
    q = np.column_stack((0.3 * np.sin(2 * np.pi * t), 0.2 * np.sin(3 * np.pi * t + 1)))
    tau = np.column_stack((np.sign(np.cos(2 * np.pi * t)), np.cos(t)))
    return FrictionLog(t, q, tau, ["shoulder", "elbow"])


def _write(path, header: str, rows: list[str]) -> str:
    path.write_text(header + "\n" + "\n".join(rows) + "\n")
    return str(path)


def test_csv_round_trip(tmp_path):
    log = _log()
    loaded = FrictionLog.load(log.save(tmp_path / "log.csv"))
    assert loaded.joint_names == ["shoulder", "elbow"]
    np.testing.assert_array_equal(loaded.t, log.t)
    np.testing.assert_array_equal(loaded.q, log.q)
    np.testing.assert_array_equal(loaded.tau, log.tau)
    assert loaded.v is None


def test_columns_in_any_order_with_rates_and_extras(tmp_path):
    path = _write(
        tmp_path / "log.csv",
        "tau_elbow,t,current,q_elbow,v_elbow",
        ["0.5,0.0,7,0.1,0.0", "0.6,0.001,7,0.2,100.0", "0.7,0.002,7,0.3,100.0"],
    )
    log = FrictionLog.load(path)
    assert log.joint_names == ["elbow"]
    np.testing.assert_array_equal(log.q[:, 0], [0.1, 0.2, 0.3])
    np.testing.assert_array_equal(log.v[:, 0], [0.0, 100.0, 100.0])


@pytest.mark.parametrize(
    ("header", "rows", "match"),
    [
        ("q_a,tau_a", ["0,0"], r"no column 't'"),
        ("t,tau_a", ["0,0"], r"no q_<joint> column"),
        ("t,q_a", ["0,0"], r"joint 'a' has column q_a but no tau_a"),
        ("t,q_a,tau_a", ["0,0,0", "0.001,x,0", "0.002,0,0"], r"line 3, column 'q_a': 'x' is not"),
        ("t,q_a,tau_a", ["0,0,0", "0.001,0", "0.002,0,0"], r"line 3 has 2 fields"),
        ("t,q_a,tau_a", ["0,0,0", "0.001,nan,0", "0.002,0,0"], r"column q_'a' has nan at sample 1"),
        ("t,q_a,tau_a", ["0,0,0", "0.001,0,0", "0.001,0,0"], r"t must increase strictly: sample 2"),
        ("t,q_a,tau_a", [], r"0 samples"),
    ],
)
def test_csv_defects_name_the_column_and_line(tmp_path, header, rows, match):
    path = _write(tmp_path / "bad.csv", header, rows)
    with pytest.raises(FrictionLogError, match=match):
        FrictionLog.load(path)


def test_not_a_file_or_not_text(tmp_path):
    with pytest.raises(FrictionLogError, match="no such file"):
        FrictionLog.load(tmp_path / "missing.csv")
    (tmp_path / "binary.csv").write_bytes(b"\xff\xfe\x00\x81")
    with pytest.raises(FrictionLogError, match="not a text"):
        FrictionLog.load(tmp_path / "binary.csv")
    with pytest.raises(FrictionLogError, match="load it with robot="):
        FrictionLog.load(pelican_recording().trajectory.save(tmp_path / "run.npz"))


def test_a_jump_in_the_sample_period_is_refused_with_its_time():
    log = _log()
    t = log.t.copy()
    t[2000:] += 0.05  # 50 samples lost
    with pytest.raises(FrictionLogError, match=r"period jumps at sample 2000 \(t = 2.05 s\)"):
        FrictionLog(t, log.q, log.tau, log.joint_names)


def test_jitter_is_resampled_onto_the_median_period():
    log = _log()
    rng = np.random.default_rng(1)
    t = log.t + rng.uniform(-2e-4, 2e-4, log.t.shape)  # +-20 % of the period
    q = np.column_stack((0.3 * np.sin(2 * np.pi * t), np.cos(t)))
    jittery = FrictionLog(t, q, log.tau, log.joint_names)
    uniform = jittery.uniform()
    periods = np.diff(uniform.t)
    np.testing.assert_allclose(periods, jittery.period, rtol=1e-9)
    # linear interpolation over gaps up to 1.4 dt: errors below (1.4 dt)^2 / 8 max|q''|
    truth = 0.3 * np.sin(2 * np.pi * uniform.t)
    bound = (1.4e-3) ** 2 / 8 * 0.3 * (2 * np.pi) ** 2
    assert np.abs(uniform.q[:, 0] - truth).max() < bound


def test_a_trajectory_file_is_a_log(tmp_path):
    rec = pelican_recording()
    path = rec.trajectory.save(tmp_path / "run.npz")
    log = FrictionLog.load(path, robot=robot("pelican"))
    np.testing.assert_array_equal(log.q, rec.trajectory.q)
    np.testing.assert_array_equal(log.tau, rec.trajectory.tau)
    np.testing.assert_array_equal(log.v, rec.trajectory.v)


def test_a_joint_the_robot_has_and_the_log_not():
    log = pelican_recording().log
    only = FrictionLog(log.t, log.q[:, :1], log.tau[:, :1], ["shoulder"])
    with pytest.raises(FrictionLogError, match=r"no columns q_elbow, tau_elbow: the fit needs"):
        identify_friction(robot("pelican"), only)


def test_a_joint_that_never_moves_or_never_reverses():
    log = pelican_recording().log
    still = log.q.copy()
    still[:, 1] = still[0, 1]
    with pytest.raises(FrictionLogError, match=r"joint 'elbow' never moves .* both ways"):
        prepare(robot("pelican"), FrictionLog(log.t, still, log.tau, log.joint_names))
    one_way = log.q.copy()
    one_way[:, 0] = np.linspace(0.0, 1.0, len(log))
    with pytest.raises(FrictionLogError, match=r"joint 'shoulder' never reverses \(it moves only"):
        prepare(robot("pelican"), FrictionLog(log.t, one_way, log.tau, log.joint_names))


def test_a_log_too_short_for_the_filter():
    log = _log(60)
    with pytest.raises(FrictionLogError, match="60 samples are too few"):
        prepare(robot("pelican"), log)
