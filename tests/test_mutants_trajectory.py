"""Trajectory files that mutation testing (docs/mutation.md) found unchecked: the size
limit at its edge, ``.npy`` members of format 2.0 and of a format opfric does not know,
the ``meta`` entry's form, version, and defaults, and the missing arrays named."""

from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path

import numpy as np
import pytest

import opfric
from opfric.exceptions import GainError, TrajectoryFileError
from opfric.sim.trajectory import FORMAT, FORMAT_VERSION

from .pelican_setup import controller, plant


@pytest.fixture(scope="module")
def saved(pelican, tmp_path_factory) -> Path:
    friction = plant()
    ctrl, q0 = controller(pelican, opfric.DahlObserver(friction, k0=[0.01, 0.01]))
    traj = opfric.simulate(pelican, ctrl, friction=friction, q0=q0, duration=0.01)
    return traj.save(tmp_path_factory.mktemp("traj") / "run.npz")


def arrays_of(path: Path) -> dict[str, np.ndarray]:
    with np.load(path, allow_pickle=False) as npz:
        return {name: np.array(npz[name]) for name in npz.files}


def rewrite(path: Path, out: Path, *, meta: dict | None = None, drop: str | None = None) -> Path:
    arrays = arrays_of(path)
    if meta is not None:
        arrays["meta"] = np.array(json.dumps(meta))
    if drop is not None:
        del arrays[drop]
    np.savez(out, **arrays)
    return out


def test_the_size_limit_holds_at_the_inflated_size_exactly(saved):
    with zipfile.ZipFile(saved) as zf:
        total = sum(info.file_size for info in zf.infolist())
    opfric.Trajectory.load(saved, max_bytes=total)
    with pytest.raises(TrajectoryFileError, match=rf"past the limit of {total - 1:,}"):
        opfric.Trajectory.load(saved, max_bytes=total - 1)
    with pytest.raises(TrajectoryFileError, match=r"past the limit of 1 "):
        opfric.Trajectory.load(saved, max_bytes=1)
    with pytest.raises(GainError, match="max_bytes"):
        opfric.Trajectory.load(saved, max_bytes=True)


def write_members(out: Path, arrays: dict[str, np.ndarray], version: tuple[int, int]) -> Path:
    with zipfile.ZipFile(out, "w") as zf:
        for name, arr in arrays.items():
            buf = io.BytesIO()
            np.lib.format.write_array(buf, arr, version=(2, 0) if version == (3, 0) else version)
            data = bytearray(buf.getvalue())
            if version == (3, 0):
                data[6] = 3  # the major version byte after the magic string
            zf.writestr(name + ".npy", bytes(data))
    return out


def test_members_of_npy_format_2_are_read_and_unknown_formats_named(saved, tmp_path):
    arrays = arrays_of(saved)
    loaded = opfric.Trajectory.load(write_members(tmp_path / "v2.npz", arrays, (2, 0)))
    np.testing.assert_array_equal(loaded.q, arrays["q"])
    with pytest.raises(TrajectoryFileError, match=r"has \.npy format \(3, 0\)"):
        opfric.Trajectory.load(write_members(tmp_path / "v3.npz", arrays, (3, 0)))


def test_meta_must_be_one_string_of_the_current_version(saved, tmp_path):
    arrays = arrays_of(saved)
    arrays["meta"] = np.array([str(arrays["meta"])] * 2)  # strings, but not one
    np.savez(tmp_path / "two.npz", **arrays)
    with pytest.raises(TrajectoryFileError, match="its 'meta' entry is not a JSON string"):
        opfric.Trajectory.load(tmp_path / "two.npz")
    older = {"format": FORMAT, "version": FORMAT_VERSION - 1}
    with pytest.raises(TrajectoryFileError, match=r"written by an older opfric; this opfric"):
        opfric.Trajectory.load(rewrite(saved, tmp_path / "old.npz", meta=older))


def test_meta_without_settings_or_status_reads_as_empty_and_complete(saved, tmp_path):
    bare = {"format": FORMAT, "version": FORMAT_VERSION}
    loaded = opfric.Trajectory.load(rewrite(saved, tmp_path / "bare.npz", meta=bare))
    assert loaded.settings == {}
    assert loaded.status == "complete"


def test_a_missing_array_is_named(saved, tmp_path):
    with pytest.raises(TrajectoryFileError, match=r"missing arrays \['z_hat'\]"):
        opfric.Trajectory.load(rewrite(saved, tmp_path / "no_z_hat.npz", drop="z_hat"))


def test_settings_with_nan_are_saved_and_read_back(saved, tmp_path):
    traj = opfric.Trajectory.load(saved)
    traj.settings["note"] = float("nan")
    loaded = opfric.Trajectory.load(traj.save(tmp_path / "nan.npz"))
    assert np.isnan(loaded.settings["note"])
