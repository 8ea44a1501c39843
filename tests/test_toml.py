"""The TOML writer round-trips through tomllib."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from opfric._toml import dump_toml, write_toml
from opfric.exceptions import InvalidInputError


def test_round_trip_of_the_kinds_of_data_opfric_writes(tmp_path: Path) -> None:
    data = {
        "format": "opfric.friction",
        "version": 1,
        "friction": {
            "model": "dahl",
            "joints": ["shoulder", "elbow 2"],
            "sigma0": np.array([1500.0, 500.0]),
            "fc": [1.5, 0.5],
            "flags": [True, False],
            "stderr": {"sigma0": [12.5, float("inf")], "fc": np.float64(0.01)},
        },
        "weird key": 'quote " and \\ backslash\nnewline',
        "kp": [[55.0, 0.0], [0.0, 55.0]],
    }
    path = write_toml(tmp_path / "f.toml", data, header="written by a test\nsecond line")
    text = path.read_text()
    assert text.startswith("# written by a test\n# second line\n")
    back = tomllib.loads(text)
    assert back["friction"]["sigma0"] == [1500.0, 500.0]
    assert back["friction"]["joints"] == ["shoulder", "elbow 2"]
    assert back["friction"]["flags"] == [True, False]
    assert back["friction"]["stderr"]["fc"] == 0.01
    assert math.isinf(back["friction"]["stderr"]["sigma0"][1])
    assert back["weird key"] == data["weird key"]
    assert back["kp"] == data["kp"]
    assert back["version"] == 1 and back["format"] == "opfric.friction"


def test_floats_keep_every_digit() -> None:
    x = 0.1 + 0.2
    assert tomllib.loads(dump_toml({"x": x}))["x"] == x


def test_unwritable_values_are_refused_with_their_key() -> None:
    with pytest.raises(InvalidInputError, match=r"friction\.bad = None"):
        dump_toml({"friction": {"bad": None}})
