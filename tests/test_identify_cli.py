"""``opfric excite`` and ``opfric identify``, called in-process through ``main(argv)``."""

from __future__ import annotations

import csv
import dataclasses
import json

import numpy as np
import pytest

import opfric
from opfric.exceptions import SimulationInterruptedError
from opfric.identify import FrictionLog

from .identify_setup import TOLERANCE, pelican_recording
from .test_cli import _run


@pytest.fixture(scope="module")
def excited(tmp_path_factory):
    folder = tmp_path_factory.mktemp("excite")
    log, ref = folder / "log.csv", folder / "ref.csv"
    code, out, err = _run(
        ["excite", "--robot", "pelican", "--out", str(log), "--reference-out", str(ref),
         "--speeds", "0.01", "0.1", "0.5", "--oscillations", "0.5", "2", "--seed", "4"]
    )  # fmt: skip
    return code, out, err, log, ref


def test_excite_writes_the_log_and_the_reference(excited):
    code, out, _, log, ref = excited
    assert code == 0, out
    assert "torque noise    [0.15, 0.015] N m" in out
    header = next(csv.reader(log.open()))
    assert header == ["t", "q_shoulder", "q_elbow", "tau_shoulder", "tau_elbow"]
    header = next(csv.reader(ref.open()))
    assert header == ["t", "q_shoulder", "q_elbow", "v_shoulder", "v_elbow"]
    assert len(FrictionLog.load(log)) == len(list(csv.reader(ref.open()))) - 1


def test_identify_prints_json_and_writes_the_friction_file(excited, tmp_path):
    log = excited[3]
    out_file = tmp_path / "friction.toml"
    code, out, err = _run(
        ["identify", "--robot", "pelican", "--log", str(log), "--model", "dahl", "--out",
         str(out_file), "--json", "--plot", str(tmp_path / "fit.png")]
    )  # fmt: skip
    assert code == 0, err
    doc = json.loads(out)  # one object on stdout; the table went to stderr
    assert doc["model"] == "dahl" and doc["joints"] == ["shoulder", "elbow"]
    assert set(doc["parameters"]) == {"sigma0", "fc", "fv"} == set(doc["stderr"])
    assert "sigma0" in err and "explains it" in err
    truth = pelican_recording().plant  # the data file's friction, the excite default
    for name, values in doc["parameters"].items():
        assert np.all(np.abs(np.array(values) / truth.parameters[name] - 1) < TOLERANCE[name])
    model = opfric.load_friction(out_file)
    np.testing.assert_allclose(model.fc, doc["parameters"]["fc"])
    assert (tmp_path / "fit.png").stat().st_size > 10_000


def test_identify_bad_input_exits_2_and_a_failed_fit_exits_1(excited, tmp_path):
    code, _, err = _run(["identify", "--robot", "pelican", "--log", str(tmp_path / "no.csv")])
    assert code == 2 and "friction log" in err and "no such file" in err
    log = FrictionLog.load(excited[3])
    flipped = FrictionLog(log.t, log.q, -log.tau, log.joint_names).save(tmp_path / "flip.csv")
    code, _, err = _run(["identify", "--robot", "pelican", "--log", str(flipped)])
    assert code == 1 and "not positive" in err
    code, _, err = _run(["identify", "--robot", "pelican", "--log", str(excited[3]),
                         "--model", "stribeck"])  # fmt: skip
    assert code == 2 and "invalid choice: 'stribeck'" in err


def test_excite_interrupted_keeps_the_log_of_what_it_simulated(monkeypatch, tmp_path):
    traj = pelican_recording().trajectory
    partial = dataclasses.replace(
        traj, **{f: getattr(traj, f)[:700] for f in ("t", "q", "v", "tau", "y", "y_desired",
                                                    "z", "z_hat", "saturated")}
    )  # fmt: skip

    def interrupted(*args, **kwargs):
        raise SimulationInterruptedError("interrupted at t = 0.7 s", partial)

    monkeypatch.setattr("opfric.identify.experiment.simulate", interrupted)
    log = tmp_path / "log.csv"
    code, _, err = _run(["excite", "--robot", "pelican", "--out", str(log)])
    assert code == 130 and "interrupted" in err
    assert len(FrictionLog.load(log)) == 700


def test_simulate_with_friction_files(excited, tmp_path):
    """The identified model as the controller's compensation, and as the plant."""
    friction = tmp_path / "friction.toml"
    code, _, err = _run(["identify", "--robot", "pelican", "--log", str(excited[3]),
                         "--out", str(friction)])  # fmt: skip
    assert code == 0, err
    code, out, err = _run(["simulate", "--robot", "pelican", "--compensation", "dahl",
                           "--friction-file", str(friction)])  # fmt: skip
    assert code == 0, err
    assert "converged" in out
    final = float(out.split("|y_d - y| = ")[1].split()[0])
    # the data file's plant, the model of a shorter experiment in the observer: the slow
    # pole's approach, as with the true model (2.06e-5 m at 5 s)
    assert final < 2.5e-5
    code, out, err = _run(["simulate", "--robot", "pelican", "--compensation", "viscous",
                           "--plant-friction-file", str(friction)])  # fmt: skip
    assert f"DahlFriction of {friction}" in out
    assert "held" in out  # the identified plant holds the viscous law, as the true one
    code, _, err = _run(["simulate", "--robot", "pelican", "--compensation", "dahl",
                         "--plant-friction-file", str(friction),
                         "--friction", "lugre"])  # fmt: skip
    assert code == 2 and "either by --friction or by --plant-friction-file" in err
    static = tmp_path / "static.toml"
    _run(["identify", "--robot", "pelican", "--log", str(excited[3]), "--model",
          "viscous-coulomb", "--out", str(static)])  # fmt: skip
    code, _, err = _run(["simulate", "--robot", "pelican", "--compensation", "dahl",
                         "--friction-file", str(static)])  # fmt: skip
    assert code == 2 and "holds ViscousCoulombFriction" in err
