"""Friction files: what identify writes, load_friction reads; every defect named."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

import opfric
from opfric.exceptions import FrictionFileError
from opfric.identify import identify_friction

from .identify_setup import pelican_recording, robot


@pytest.fixture(scope="module")
def fit():
    return identify_friction(robot("pelican"), pelican_recording().log)


def test_save_then_load_gives_the_fitted_model(fit, tmp_path):
    path = fit.save(tmp_path / "friction.toml")
    model = opfric.load_friction(path)
    assert isinstance(model, opfric.DahlFriction)
    for name, values in fit.parameters.items():
        np.testing.assert_array_equal(model.parameters[name], values)
    doc = tomllib.loads(path.read_text())
    assert doc["joints"] == ["shoulder", "elbow"]
    np.testing.assert_array_equal(doc["stderr"]["fc"], fit.stderr["fc"])
    assert doc["fit"]["residual_rms"] == pytest.approx(list(fit.residual_rms))


def test_a_hand_written_file_in_another_joint_order(tmp_path):
    path = tmp_path / "hand.toml"
    path.write_text(
        'model = "viscous-coulomb"\njoints = ["elbow", "gripper", "shoulder"]\n'
        "[parameters]\nfc = [0.5, 9.0, 1.5]\nfv = [0.1, 9.0, 0.5]\n"
    )
    model = opfric.load_friction(path, robot=robot("pelican"))
    np.testing.assert_array_equal(model.fc, [1.5, 0.5])  # the robot's order, gripper left
    np.testing.assert_array_equal(model.fv, [0.5, 0.1])


def test_the_compact_layout_of_a_single_friction_table(tmp_path):
    path = tmp_path / "compact.toml"
    path.write_text(
        "[friction]\nmodel = 'dahl'\njoints = ['shoulder', 'elbow']\n"
        "sigma0 = [1500.0, 500.0]\nfc = [1.5, 0.5]\nfv = [0.5, 0.1]\n"
    )
    model = opfric.load_friction(path, robot=robot("pelican"))
    np.testing.assert_array_equal(model.sigma0, [1500.0, 500.0])
    path.write_text("[friction]\nmodel = 'dahl'\njoints = ['shoulder']\nfc = [1.5]\n")
    with pytest.raises(FrictionFileError, match="'sigma0' is missing"):
        opfric.load_friction(path)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("model = [", "not a TOML file"),
        ('format = "opfric.gains"\nmodel = "dahl"', "format 'opfric.gains'"),
        ('version = 2\nmodel = "dahl"', "version 2; this opfric reads 1"),
        ('model = "coulomb"\njoints = ["a"]', "model 'coulomb'; expected one of"),
        ('model = "dahl"\njoints = ["a", "a"]', "distinct joint names"),
        ('model = "dahl"\njoints = ["a"]', r"no \[parameters\] table"),
        (
            'model = "dahl"\njoints = ["a"]\n[parameters]\nfc = [1.0]\nfv = [0.1]',
            "'sigma0' is missing",
        ),
        (
            'model = "dahl"\njoints = ["a", "b"]\n[parameters]\nsigma0 = [1.0]\nfc = [1.0, 1.0]\n'
            "fv = [0.1, 0.1]",
            r"parameters.sigma0 must be 2 numbers",
        ),
        (
            'model = "dahl"\njoints = ["a"]\n[parameters]\nsigma0 = [1e3]\nfc = [-1.0]\nfv = [0.1]',
            "fc must be positive",
        ),
        (
            'model = "dahl"\njoints = ["a"]\n[parameters]\nsigma0 = [nan]\nfc = [1.0]\nfv = [0.1]',
            "finite values only",
        ),
        (
            'model = "viscous-coulomb"\njoints = ["a"]\n[parameters]\nfc = [1.0]\nfv = [0.1]\n'
            "sigma0 = [3.0]",
            "does not take",
        ),
    ],
)
def test_defects_are_named(tmp_path, text, match):
    path = tmp_path / "bad.toml"
    path.write_text(text + "\n")
    with pytest.raises(FrictionFileError, match=match):
        opfric.load_friction(path)


def test_missing_file_and_missing_joints(tmp_path, fit):
    with pytest.raises(FrictionFileError, match="no such file"):
        opfric.load_friction(tmp_path / "none.toml")
    path = fit.save(tmp_path / "friction.toml")
    with pytest.raises(FrictionFileError, match=r"no parameters for joints \['shoulder_pan_joint'"):
        opfric.load_friction(path, robot=robot("ur5"))


def test_the_json_object_and_the_table(fit):
    doc = fit.as_dict()
    assert doc["model"] == "dahl"
    assert doc["joints"] == ["shoulder", "elbow"]
    assert set(doc["parameters"]) == set(doc["stderr"]) == {"sigma0", "fc", "fv"}
    assert len(doc["residual_rms"]) == 2
    table = fit.table()
    for name in ("shoulder", "elbow", "sigma0", "N m/rad", "explains it to the noise"):
        assert name in table
