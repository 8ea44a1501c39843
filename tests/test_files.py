"""Files are written to a temporary name and renamed: a target is old or complete."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from opfric._files import atomic_path, check_output_path, write_text
from opfric.exceptions import OpfricError, OutputPathError


def test_write_replaces_the_target_whole(tmp_path: Path) -> None:
    target = tmp_path / "sub" / "a.txt"
    write_text(target, "first")
    write_text(target, "second")
    assert target.read_text() == "second"
    assert os.listdir(target.parent) == ["a.txt"]  # no temporary file left


@pytest.mark.parametrize("interrupt", [KeyboardInterrupt, RuntimeError])
def test_a_failed_write_keeps_the_old_file(tmp_path: Path, interrupt: type) -> None:
    target = tmp_path / "a.txt"
    write_text(target, "good")

    def write_half() -> None:
        with atomic_path(target) as tmp:
            tmp.write_text("half")
            raise interrupt()

    with pytest.raises(interrupt):
        write_half()
    assert target.read_text() == "good"
    assert os.listdir(tmp_path) == ["a.txt"]


def test_a_write_error_is_an_output_path_error(tmp_path: Path) -> None:
    target = tmp_path / "a.txt"
    write_text(target, "good")
    with pytest.raises(OutputPathError, match=r"a\.txt") as info, atomic_path(target):
        raise OSError(28, "No space left on device")
    assert "No space left on device" in str(info.value)
    assert target.read_text() == "good"


@pytest.mark.parametrize(
    ("path", "reason"),
    [
        ("/dev/full", "not a regular file"),
        ("/proc/x.npz", "cannot write in '/proc'"),
        (".", "names no file"),
    ],
)
def test_unwritable_targets_are_refused_before_anything_is_written(path: str, reason: str) -> None:
    with pytest.raises(OutputPathError, match=reason) as info:
        check_output_path(path)
    assert isinstance(info.value, OpfricError)
    assert path.rstrip("/") in str(info.value) or path == "."


def test_a_folder_is_not_a_file(tmp_path: Path) -> None:
    with pytest.raises(OutputPathError, match="is a folder"):
        write_text(tmp_path, "x")
