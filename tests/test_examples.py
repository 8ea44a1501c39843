"""The examples run as a user would run them, and reach what they print."""

from __future__ import annotations

import re
import runpy
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.mark.parametrize(
    ("script", "pattern", "limit"),
    [
        ("pelican_dahl.py", r"final pose error (\S+) m", 1e-4),
        ("ur5_pose.py", r"final position error (\S+) m", 1e-4),
        ("transpose_jacobian.py", r"transpose Jacobian: final pose error (\S+) m", 1e-6),
    ],
)
def test_example_runs_and_converges(script, pattern, limit, capsys):
    runpy.run_path(str(EXAMPLES / script), run_name="__main__")
    out = capsys.readouterr().out
    match = re.search(pattern, out)
    assert match, out
    assert float(match.group(1)) < limit


def test_readme_example_runs(capsys):
    readme = (EXAMPLES.parent / "README.md").read_text()
    code = re.search(r"## Example\n+```python\n(.*?)```", readme, re.S)
    assert code, "README has no example"
    exec(compile(code.group(1), "README.md", "exec"), {})
    printed = capsys.readouterr().out.split()
    assert float(printed[-1]) < 1e-4
