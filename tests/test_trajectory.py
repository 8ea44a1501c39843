"""Trajectory: its arrays are checked when built, its files are read defensively, and its
metrics say whether the run settled."""

from __future__ import annotations

import dataclasses
import json
import math
import zipfile
from pathlib import Path

import numpy as np
import pytest

import opfric
from opfric.exceptions import (
    GainError,
    InvalidInputError,
    NonFiniteError,
    ShapeError,
    TrajectoryFileError,
    WrongTypeError,
)
from opfric.sim.trajectory import FORMAT, FORMAT_VERSION

N = 11


def _arrays(n: int = N) -> dict[str, np.ndarray]:
    """A hand-made run of a 2-joint arm with a 2-D output and a 2-D friction state:
    the error decays as 0.1 exp(-t / 0.1) [m] over t = 0 ... 1 s."""
    t = np.linspace(0.0, 1.0, n)
    y_d = np.tile([0.1, 0.35], (n, 1))
    y = y_d.copy()
    y[:, 0] -= 0.1 * np.exp(-t / 0.1)
    return {
        "t": t,
        "q": np.zeros((n, 2)),
        "v": np.zeros((n, 2)),
        "tau": np.ones((n, 2)),
        "y": y,
        "y_desired": y_d,
        "z": np.zeros((n, 2)),
        "z_hat": np.zeros((n, 2)),
        "saturated": np.zeros((n, 2), dtype=bool),
    }


def _traj(**changes) -> opfric.Trajectory:
    arrays = {**_arrays(), **changes}
    return opfric.Trajectory(**arrays)


# --- the constructor ----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("changes", "error", "message"),
    [
        (
            {"q": np.zeros((N - 1, 2))},
            ShapeError,
            r"q has shape \(10, 2\); expected \(11, columns\): one row per entry of t",
        ),
        (
            {"tau": np.zeros((N, 3))},
            ShapeError,
            r"tau has shape \(11, 3\); expected \(11, 2\), as many columns as v",
        ),
        ({"y_desired": np.zeros((N, 3))}, ShapeError, r"y_desired .*as many columns as y"),
        ({"saturated": np.zeros((N, 1), dtype=bool)}, ShapeError, r"saturated has shape \(11, 1\)"),
        (
            {"q": np.zeros((N, 1))},
            ShapeError,
            r"q has shape \(11, 1\); expected \(11, nq\) with nq >= nv = 2",
        ),
        ({"t": np.array(0.0)}, ShapeError, r"t has shape \(\); expected \(N,\)"),
        ({"t": np.zeros(N)}, InvalidInputError, r"t must increase: t\[0\] = 0.0 >= t\[1\] = 0.0"),
        ({"t": np.full(N, "a")}, WrongTypeError, r"t must be a 1-D array of real numbers"),
        (
            {"q": np.zeros((N, 2), dtype=complex)},
            WrongTypeError,
            r"q must be a 2-D array of real numbers",
        ),
        (
            {"q": [[0.0], [0.0, 1.0]]},
            ShapeError,
            r"q has shape \(\); expected a 2-D array of numbers",
        ),
        (
            {"v": np.full((N, 2), np.nan)},
            NonFiniteError,
            r"v\[0\] must be finite; got \[nan, nan\]",
        ),
        ({"saturated": np.full((N, 2), 2)}, InvalidInputError, r"saturated must hold booleans"),
        ({"settings": [1, 2]}, WrongTypeError, r"settings must be a dict of plain data; got list"),
        ({"status": 3}, WrongTypeError, r"status must be a str"),
        (
            {"settings": {"angular": [5]}},
            InvalidInputError,
            r"settings\['angular'\] must list output indices in 0\.\.1",
        ),
    ],
)
def test_the_constructor_refuses_inconsistent_arrays(changes, error, message):
    with pytest.raises(error, match=message):
        _traj(**changes)


def test_the_value_that_stopped_a_run_may_be_non_finite():
    tau = np.ones((N, 2))
    tau[-1] = np.nan  # the torque that made the run diverge
    assert len(_traj(tau=tau, status="diverged: non-finite torque")) == N
    with pytest.raises(NonFiniteError, match=r"tau\[10\] must be finite"):
        _traj(tau=tau)  # a complete run has no such sample
    tau[3] = np.inf
    with pytest.raises(NonFiniteError, match=r"tau\[3\]"):
        _traj(tau=tau, status="diverged")


def test_an_empty_run_is_a_trajectory():
    traj = _traj(**_arrays(0), status="interrupted")
    assert (len(traj), traj.duration) == (0, 0.0)
    m = traj.metrics()
    assert not m.settled and math.isnan(m.final_error)


# --- metrics --------------------------------------------------------------------------------


def test_settled_means_inside_the_band_over_the_whole_window():
    arrays = _arrays(1001)  # error 0.1 exp(-10 t): inside 1e-3 from t = ln(100)/10 = 0.46 s
    traj = opfric.Trajectory(**arrays)
    entry = np.log(100) / 10
    m = traj.metrics(window=0.5, band=1e-3)
    assert m.settling_time == pytest.approx(entry, abs=1e-3)
    assert m.settled  # inside over [0.5, 1]
    assert not traj.metrics(window=0.6, band=1e-3).settled  # [0.4, 1] starts outside
    assert not traj.metrics(window=0.5, band=1e-4).settled  # inside 1e-4 only from 0.69 s
    # the last sample alone inside the band is not settled
    y = arrays["y"].copy()
    y[:-1, 0] -= 0.01
    touching = opfric.Trajectory(**{**arrays, "y": y})
    assert touching.metrics(window=0.5).settling_time == pytest.approx(1.0)
    assert not touching.metrics(window=0.5).settled


def test_a_run_shorter_than_the_window_settles_only_if_every_sample_is_inside():
    arrays = _arrays()
    on_target = opfric.Trajectory(**{**arrays, "y": arrays["y_desired"].copy()})
    assert on_target.metrics(window=5.0).settled
    assert not opfric.Trajectory(**arrays).metrics(window=5.0).settled


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"window": math.nan}, "window must be a finite positive number; got nan"),
        ({"window": 0}, "window must be a positive number; got 0"),
        ({"band": -1e-3}, "band must be a positive number; got -0.001"),
        ({"band": "1mm"}, "band must be a positive number"),
        ({"window": True}, "window must be a positive number"),
    ],
)
def test_bad_metric_options_are_refused(options, message):
    with pytest.raises(GainError, match=message):
        _traj().metrics(**options)


def test_saturated_fraction_counts_samples_with_any_joint_clipped():
    sat = np.zeros((N, 2), dtype=bool)
    sat[1, 0] = sat[2, 1] = sat[3, :] = True
    assert _traj(saturated=sat).metrics().saturated_fraction == pytest.approx(3 / N)


# --- files -------------------------------------------------------------------------------


def _moving(n: int = 101) -> dict[str, np.ndarray]:
    """A reference ramping from 0.2 to 0.6 s, tracked with the error 1e-3 sin(pi t) [m]."""
    t = np.linspace(0.0, 1.0, n)
    ramp = np.clip(np.arange(n) - 20, 0, 40) / 40  # 0 to 1 from t = 0.2 to 0.6 s, exactly
    y_d = np.column_stack((0.1 + 0.2 * ramp, np.full(n, 0.35)))
    y = y_d.copy()
    y[:, 1] -= 1e-3 * np.sin(np.pi * t)
    return {**_arrays(n), "t": t, "y": y, "y_desired": y_d}


def test_tracking_error_is_over_the_motion():
    arrays = _moving()
    t, error = arrays["t"], 1e-3 * np.sin(np.pi * arrays["t"])
    motion = (t >= 0.2 - 1e-12) & (t <= 0.6 + 1e-12)
    recorded = {"reference": {"kind": "MinimumJerk", "times": [0.2, 0.6]}}
    m = opfric.Trajectory(**arrays, settings=recorded).metrics()
    assert m.tracking_max == pytest.approx(error[motion].max(), rel=1e-12)
    assert m.tracking_rms == pytest.approx(np.sqrt(np.mean(error[motion] ** 2)), rel=1e-12)
    # without the recorded times: from the sample before y_desired first changes to the
    # last one where it changes (here the same samples)
    bare = opfric.Trajectory(**arrays)
    np.testing.assert_array_equal(bare.motion(), motion)
    assert bare.metrics().tracking_max == m.tracking_max
    # a constant target has no motion
    held = _traj().metrics()
    assert math.isnan(held.tracking_rms) and math.isnan(held.tracking_max)


def test_joint_limits_reached_are_reported_from_the_recorded_limits():
    arrays = _arrays()
    q = np.zeros((N, 2))
    q[:, 1] = np.linspace(0.0, 2.0, N)  # [rad], past 1.5 at t = 0.8 s
    limits = {"names": ["a", "b"], "q_index": [0, 1], "lower": [-1.0, -1.5], "upper": [1.0, 1.5]}
    m = opfric.Trajectory(**{**arrays, "q": q}, settings={"joint_limits": limits}).metrics()
    assert m.joint_limit_hit and m.joint_limit_joints == ("b",)
    assert m.joint_limit_time == pytest.approx(0.8)
    inside = opfric.Trajectory(**arrays, settings={"joint_limits": limits}).metrics()
    assert not inside.joint_limit_hit and math.isnan(inside.joint_limit_time)
    # no recorded limits (a hand-made run, an older file) or corrupt ones: nothing known
    for settings in ({}, {"joint_limits": {"names": ["a"]}}, {"joint_limits": "none"}):
        m = opfric.Trajectory(**{**arrays, "q": q}, settings=settings).metrics()
        assert not m.joint_limit_hit and math.isnan(m.joint_limit_time)


def _write_npz(path: Path, meta: object, **arrays: np.ndarray) -> Path:
    np.savez_compressed(path, meta=np.array(json.dumps(meta)), **{**_arrays(), **arrays})
    return path


def _meta(**changes) -> dict:
    return {
        "format": FORMAT,
        "version": FORMAT_VERSION,
        "settings": {},
        "status": "complete",
        **changes,
    }


def test_round_trip_of_a_hand_made_run(tmp_path):
    traj = _traj(settings={"robot": "pelican", "angular": []}, status="complete")
    back = opfric.Trajectory.load(traj.save(tmp_path / "run.npz"))
    for name in ("t", "q", "y", "saturated"):
        np.testing.assert_array_equal(getattr(back, name), getattr(traj, name))
    assert back.saturated.dtype == bool


@pytest.mark.parametrize(
    ("meta", "arrays", "message"),
    [
        (
            _meta(version="1"),
            {},
            r"its format version is '1' \(str\), not a whole number: opfric writes the number 1",
        ),
        (
            _meta(version=2),
            {},
            r"format version 2, written by a newer opfric; this opfric reads version 1 only",
        ),
        (_meta(version=True), {}, r"its format version is True \(bool\)"),
        (_meta(settings=[1, 2]), {}, r"its settings are a list, not a JSON object"),
        (_meta(status=None), {}, r"its status is a NoneType, not a string"),
        (["not", "a", "dict"], {}, r"not an opfric trajectory \(wrong format tag\)"),
        (
            _meta(),
            {"t": np.array(0.5)},
            r"inconsistent contents: t has shape \(\); expected \(N,\)",
        ),
        (_meta(), {"q": np.zeros((3, 2))}, r"inconsistent contents: q has shape \(3, 2\)"),
        (_meta(), {"v": np.full((N, 2), np.inf)}, r"inconsistent contents: v\[0\] must be finite"),
    ],
)
def test_defective_files_name_the_path_and_the_defect(tmp_path, meta, arrays, message):
    path = _write_npz(tmp_path / "run.npz", meta, **arrays)
    with pytest.raises(
        TrajectoryFileError, match=f"cannot read trajectory file '{path}': {message}"
    ):
        opfric.Trajectory.load(path)


def test_a_meta_entry_that_is_not_a_string(tmp_path):
    path = tmp_path / "run.npz"
    np.savez_compressed(path, meta=np.arange(3.0), **_arrays())
    with pytest.raises(TrajectoryFileError, match="its 'meta' entry is not a JSON string"):
        opfric.Trajectory.load(path)


def _damaged(path: Path, member: str) -> Path:
    """``path`` with ``member``'s deflate stream broken (its first block given the
    reserved type 3), the zip directory intact: what a bad sector does."""
    with zipfile.ZipFile(path) as zf:
        info = zf.getinfo(member)
    data = bytearray(path.read_bytes())
    local_header = data[info.header_offset : info.header_offset + 30]
    name_length = int.from_bytes(local_header[26:28], "little")
    extra_length = int.from_bytes(local_header[28:30], "little")
    start = info.header_offset + 30 + name_length + extra_length
    data[start] = 0b111  # BFINAL = 1, BTYPE = 11: "invalid block type"
    bad = path.with_name("damaged.npz")
    bad.write_bytes(bytes(data))
    return bad


def test_a_corrupted_deflate_stream_is_a_trajectory_file_error(tmp_path):
    path = opfric.Trajectory(**_arrays(500)).save(tmp_path / "run.npz")
    bad = _damaged(path, "q.npy")
    with pytest.raises(
        TrajectoryFileError,
        match=r"damaged\.npz': corrupt file "
        r"\(error: Error -3 while decompressing data: invalid block type\)",
    ):
        opfric.Trajectory.load(bad)


def test_a_small_file_that_inflates_past_the_limit_is_refused_before_reading(tmp_path):
    n = 2_000_000  # 16 MB of zeros in t's place compress to a few kB
    path = tmp_path / "bomb.npz"
    with (
        zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as zf,
        zf.open("t.npy", "w", force_zip64=True) as f,
    ):
        np.lib.format.write_array(f, np.zeros(n))
    assert path.stat().st_size < 100_000
    with pytest.raises(
        TrajectoryFileError,
        match=r"its arrays inflate to 16,000,\d+ bytes, past the limit of 1,000,000 "
        r"\(pass Trajectory\.load\(\.\.\., max_bytes=\.\.\.\)",
    ):
        opfric.Trajectory.load(path, max_bytes=1_000_000)
    # raised past the size, the file is read (and found not to be a trajectory)
    with pytest.raises(TrajectoryFileError, match=r"not an opfric trajectory \(arrays: \['t'\]\)"):
        opfric.Trajectory.load(path, max_bytes=10**8)


def test_an_array_header_that_claims_more_than_its_member_holds(tmp_path):
    path = tmp_path / "liar.npz"
    header = {"descr": "<f8", "fortran_order": False, "shape": (10**12,)}
    with zipfile.ZipFile(path, "w") as zf, zf.open("t.npy", "w") as f:
        np.lib.format.write_array_header_1_0(f, header)
        f.write(b"\0" * 64)
    with pytest.raises(
        TrajectoryFileError,
        match=r"array 't\.npy' declares shape \(1000000000000,\) "
        r"\(8,000,000,000,000 bytes\) but holds",
    ):
        opfric.Trajectory.load(path)


def test_dataclasses_replace_checks_too():
    traj = _traj()
    with pytest.raises(ShapeError, match="y has shape"):
        dataclasses.replace(traj, y=np.zeros((3, 2)))


def test_paths_of_the_wrong_type(tmp_path):
    with pytest.raises(WrongTypeError, match="path must be a file path"):
        opfric.Trajectory.load(None)
    with pytest.raises(WrongTypeError, match="the trajectory path must be a file path"):
        _traj().save(None)
    path = _traj().save(tmp_path / "run.npz")
    with pytest.raises(GainError, match="max_bytes must be a positive whole number of bytes"):
        opfric.Trajectory.load(path, max_bytes=0)
