"""A few hundred seeded calls of benchmarks/fuzz.py over the parts of the API whose input
checks this suite guards (robots and their files, tasks, friction models, sensors,
defaults; and the second wave's references, redundancy, tracking, design, identification,
joint space, studies on an in-process cluster, the command line and the metrics): no
foreign exception, no silent NaN, no wrong result, no hang and no crash. The full run
(20,000 calls over every family) is ``benchmarks/fuzz.py --calls 20000``."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest

import opfric

GUARDED = ["load", "robot", "tasks", "friction", "sensors", "defaults"]
SECOND_WAVE = [
    "references", "redundancy", "tracking", "design", "identify", "joint_space", "study",
    "cli", "metrics",
]  # fmt: skip
FAILURES = ("foreign", "nonfinite", "wrong", "hang", "crash")


@pytest.fixture(scope="module")
def fuzz() -> ModuleType:
    path = Path(__file__).resolve().parents[1] / "benchmarks" / "fuzz.py"
    spec = importlib.util.spec_from_file_location("opfric_fuzz", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def _assert_only_opfric_errors(summary: dict[str, Any], *, refused: int) -> None:
    """No failure of any kind, and the calls ran: many valid, many refused as they should."""
    counts = summary["counts"]
    found = {outcome: counts[outcome] for outcome in FAILURES if counts[outcome]}
    assert not found, json.dumps(summary["failures"][:10], indent=1)
    assert counts["ok"] > 30
    assert counts["opfric_error"] > refused


def test_the_fuzz_classifies_outcomes(fuzz):
    ns = {"opfric": opfric, "nan": float("nan")}
    assert fuzz.run_call("1 + 1", ns, invalid=False)["outcome"] == "ok"
    assert fuzz.run_call("1 + 1", ns, invalid=True)["outcome"] == "wrong"
    assert fuzz.run_call("[1.0, nan]", ns, invalid=False)["outcome"] == "nonfinite"
    refused = fuzz.run_call("opfric.load_robot('no_such_arm')", ns, invalid=True)
    assert refused == {"outcome": "opfric_error", "type": "RobotNotFoundError"}
    foreign = fuzz.run_call("int('x')", ns, invalid=True)
    assert (foreign["outcome"], foreign["type"]) == ("foreign", "ValueError")


def test_the_fuzz_is_seeded(fuzz):
    assert fuzz.generate(50, 7, GUARDED) == fuzz.generate(50, 7, GUARDED)
    assert fuzz.generate(50, 7, GUARDED) != fuzz.generate(50, 8, GUARDED)


def test_fuzzed_calls_of_the_guarded_families_fail_only_with_opfric_errors(fuzz):
    _assert_only_opfric_errors(fuzz.fuzz(300, 20261215, families=GUARDED, timeout=60.0,
                                         progress=False), refused=100)  # fmt: skip


def test_the_fuzz_tells_a_cli_refusal_from_a_cli_bug(fuzz):
    ns = fuzz.namespace()
    refused = fuzz.run_call("use_cli(['simulate', '--robot', 'nope'])", ns, invalid=True)
    assert refused == {"outcome": "opfric_error", "type": "exit 2"}
    done = fuzz.run_call("use_cli(['--help'])", ns, invalid=False)
    assert done["outcome"] == "ok"
    with pytest.raises(fuzz.CliForeign, match="exit code 3"):
        fuzz.check_cli_exit(3, "")
    with pytest.raises(fuzz.CliForeign, match="internal error: KeyError"):
        fuzz.check_cli_exit(1, "opfric: internal error: KeyError: 'x' (at cli.py:12; this is a bug")


def test_fuzzed_calls_of_the_second_wave_fail_only_with_opfric_errors(fuzz):
    summary = fuzz.fuzz(200, 20261216, families=SECOND_WAVE, timeout=60.0, progress=False)
    _assert_only_opfric_errors(summary, refused=60)
    assert set(summary["by_family"]) == set(SECOND_WAVE)  # every family ran
