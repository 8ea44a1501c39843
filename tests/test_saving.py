"""Nothing lost: the reproducers of issue 10 section 1 for simulate() and Trajectory.save.

A target file is either its old content or the complete new one; an unwritable ``out``
is refused before the run starts; a failed save never replaces the run or its error.
"""

from __future__ import annotations

import errno
import os
import stat
import warnings
from pathlib import Path

import numpy as np
import pytest

import opfric
from opfric.exceptions import (
    DivergenceError,
    OutputPathError,
    SaveWarning,
    SimulationInterruptedError,
)
from opfric.sim import simulator

from .pelican_setup import controller, observer, plant


def _run(pelican, **options):
    friction = plant()
    ctrl, q0 = controller(pelican, observer(friction))
    return opfric.simulate(pelican, ctrl, friction=friction, q0=q0, **options)


@pytest.fixture
def good_file(pelican, tmp_path: Path) -> tuple[Path, opfric.Trajectory]:
    """A good run.npz from a 10-sample run, the file a failed save must leave alone."""
    path = tmp_path / "run.npz"
    traj = _run(pelican, duration=0.009, out=path)
    return path, traj


def _assert_is(path: Path, traj: opfric.Trajectory) -> None:
    back = opfric.Trajectory.load(path)
    assert len(back) == len(traj)
    np.testing.assert_array_equal(back.q, traj.q)
    assert back.status == traj.status
    assert sorted(os.listdir(path.parent)) == [path.name]  # no temporary file left


def _writer_that_fails(raising: BaseException):
    """np.savez_compressed that writes part of the file, then fails (a full disk, a
    Ctrl-C in the middle of the write)."""

    def write(file, *args, **kwargs):
        file.write(b"PK\x03\x04 half of a zip")
        raise raising

    return write


def test_a_full_disk_leaves_the_previous_file_whole(pelican, good_file, monkeypatch):
    path, old = good_file
    longer = _run(pelican, duration=0.05)
    monkeypatch.setattr(
        np, "savez_compressed", _writer_that_fails(OSError(errno.ENOSPC, "No space left on device"))
    )
    with pytest.raises(OutputPathError, match=r"run\.npz.*No space left on device"):
        longer.save(path)
    monkeypatch.undo()
    _assert_is(path, old)


def test_an_unwritable_out_is_refused_before_the_run_starts(pelican, monkeypatch):
    calls = {"advance": 0}
    advance = simulator.Plant.advance

    def counted(self, *args, **kwargs):
        calls["advance"] += 1
        return advance(self, *args, **kwargs)

    monkeypatch.setattr(simulator.Plant, "advance", counted)
    with pytest.raises(
        OutputPathError, match=r"cannot write '/proc/x\.npz': cannot write in '/proc'"
    ):
        _run(pelican, duration=1.0, out="/proc/x.npz")
    with pytest.raises(OutputPathError, match="not a regular file"):
        _run(pelican, duration=1.0, out="/dev/full")
    assert calls["advance"] == 0


def test_a_failed_save_at_the_end_returns_the_run_and_warns(pelican, good_file, monkeypatch):
    path, old = good_file
    monkeypatch.setattr(
        np, "savez_compressed", _writer_that_fails(OSError(errno.EIO, "Input/output error"))
    )
    with pytest.warns(
        SaveWarning, match=r"the run completed but was not saved: .*Input/output error"
    ) as record:
        traj = _run(pelican, duration=0.05, out=path)
    assert record[0].filename == __file__  # points at the caller's line: _run above
    assert isinstance(record[0].message.error, OutputPathError)
    assert (len(traj), traj.status) == (51, "complete")
    monkeypatch.undo()
    _assert_is(path, old)


def test_a_diverging_run_keeps_its_error_when_its_save_fails(pelican, good_file, monkeypatch):
    path, old = good_file
    monkeypatch.setattr(
        np, "savez_compressed", _writer_that_fails(OSError(errno.ENOSPC, "No space left on device"))
    )
    # the arm starts at rest and speeds up: past 0.01 rad/s within a few samples
    with pytest.raises(DivergenceError, match=r"beyond max_speed = 0\.01") as info:
        _run(pelican, duration=1.0, max_speed=0.01, out=path)
    error = info.value
    assert error.trajectory is not None and 0 < len(error.trajectory) < 1001
    assert error.trajectory.status.startswith("diverged")
    assert isinstance(error.save_error, OutputPathError)
    assert "No space left on device" in str(error.save_error)
    assert any("the samples were not saved" in note for note in error.__notes__)
    monkeypatch.undo()
    _assert_is(path, old)


def _interrupt_after(monkeypatch, samples: int) -> None:
    """Ctrl-C in the plant step after ``samples`` complete samples."""
    advance = simulator.Plant.advance
    calls = {"n": 0}

    def interrupted(self, *args, **kwargs):
        calls["n"] += 1
        if calls["n"] == samples:
            raise KeyboardInterrupt
        return advance(self, *args, **kwargs)

    monkeypatch.setattr(simulator.Plant, "advance", interrupted)


def test_a_second_ctrl_c_during_the_save_cannot_corrupt_the_file(pelican, good_file, monkeypatch):
    path, old = good_file
    _interrupt_after(monkeypatch, 30)
    monkeypatch.setattr(np, "savez_compressed", _writer_that_fails(KeyboardInterrupt()))
    with pytest.raises(SimulationInterruptedError, match=r"interrupted at t = 0\.0290 s") as info:
        _run(pelican, duration=1.0, out=path)
    error = info.value
    assert len(error.trajectory) == 30  # the run is still handed back
    assert isinstance(error.save_error, OutputPathError)
    assert "interrupted while writing" in str(error.save_error)
    monkeypatch.undo()
    _assert_is(path, old)


def test_ctrl_c_during_the_final_save_hands_back_the_complete_run(pelican, good_file, monkeypatch):
    path, old = good_file
    monkeypatch.setattr(np, "savez_compressed", _writer_that_fails(KeyboardInterrupt()))
    with pytest.raises(SimulationInterruptedError, match="interrupted while saving") as info:
        _run(pelican, duration=0.05, out=path)
    assert (len(info.value.trajectory), info.value.trajectory.status) == (51, "complete")
    monkeypatch.undo()
    _assert_is(path, old)


def test_an_interrupted_run_saves_its_samples_atomically(pelican, good_file, monkeypatch):
    path, _ = good_file
    _interrupt_after(monkeypatch, 20)
    with pytest.raises(SimulationInterruptedError) as info:
        _run(pelican, duration=1.0, out=path)
    assert info.value.save_error is None
    monkeypatch.undo()
    _assert_is(path, info.value.trajectory)
    assert opfric.Trajectory.load(path).status == "interrupted"


def test_a_run_that_saves_issues_no_warning(pelican, tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        traj = _run(pelican, duration=0.02, out=tmp_path / "a" / "run.npz")
    _assert_is(tmp_path / "a" / "run.npz", traj)


def test_saved_files_get_the_permissions_of_a_plain_open(pelican, tmp_path):
    """Not the private 0o600 of a temporary file: a run or a figure is meant to be read."""
    plain = tmp_path / "plain"
    plain.write_bytes(b"")
    traj = _run(pelican, duration=0.002)
    path = traj.save(tmp_path / "run.npz")
    assert stat.S_IMODE(path.stat().st_mode) == stat.S_IMODE(plain.stat().st_mode)
    path.chmod(0o640)
    traj.save(path)  # a file replaced keeps its mode
    assert stat.S_IMODE(path.stat().st_mode) == 0o640
