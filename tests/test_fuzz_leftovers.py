"""The last foreign exceptions and silent results the fuzz found, one reproducer each."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import opfric
from opfric._files import check_output_path
from opfric.control import observer_gains_for_rate
from opfric.exceptions import ChoiceError, GainError, OutputPathError


def test_a_file_name_too_long_for_the_file_system(tmp_path: Path) -> None:
    with pytest.raises(OutputPathError, match="unusable path: File name too long"):
        check_output_path(tmp_path / ("a" * 300 + ".npz"))


def test_an_observer_method_that_is_not_a_string() -> None:
    with pytest.raises(ChoiceError, match="valid choices: 'euler', 'exact'"):
        opfric.DahlObserver(opfric.DahlFriction(1, 1, 1), 1, method=np.array(["a", "b"]))


def test_a_rate_whose_gains_underflow(pelican: opfric.Robot) -> None:
    with pytest.raises(GainError, match=r"finite positive gains \(got k0 = \[0.0, 0.0\]\)"):
        observer_gains_for_rate(pelican, [0.5, 1.5], [1500, 500], rate=5e-324)


def test_a_metrics_window_beyond_float_range(pelican: opfric.Robot) -> None:
    task = opfric.PositionTask(pelican, axes="xz")
    q0 = task.inverse_kinematics([0.345, 0.0], [0.5, 1.5])
    ctrl = opfric.ResolvedAccelerationController(task, kp=55, kv=[15, 30])
    ctrl.set_target([0.3, 0.1], q_guess=q0)
    friction = opfric.ViscousFriction([0.5, 0.1])
    traj = opfric.simulate(pelican, ctrl, friction=friction, q0=q0, duration=0.01)
    with pytest.raises(GainError, match="window must be a finite positive number"):
        traj.metrics(window=-(10**400))


def test_the_rotation_vector_chart_error_tells_the_truth(ur5: opfric.Robot) -> None:
    """At an angle pi from the reference Jlog3 is invertible (condition number pi/2): the
    error names the jump of the chart, not a condition number above its threshold."""
    import pinocchio as pin

    q = ur5.q_from_angles([0.2, -1.2, 1.4, -1.3, -1.4, 0.3])
    R = ur5.frame_terms(q).rotation
    reference = R @ pin.exp3(np.array([np.pi - 1e-5, 0.0, 0.0]))
    task = opfric.PoseTask(ur5, orientation="rotvec", reference=reference)
    with pytest.raises(opfric.exceptions.RepresentationSingularityError) as info:
        task.output(q)
    message = str(info.value)
    assert "rotation vector jumps" in message and "reference=R_target" in message
    assert "condition number" not in message
    assert info.value.condition_number == pytest.approx(np.pi / 2, rel=1e-3)
