"""The fit's figure: measured against fitted friction, and the presliding loops."""

from __future__ import annotations

import numpy as np

from opfric.identify import identify_friction
from opfric.identify.figure import _turning_points, presliding_window

from .identify_setup import pelican_recording, robot


def test_turning_points_ignore_wiggles_below_the_band():
    t = np.linspace(0, 2, 2001)
    x = np.sin(2 * np.pi * t) + 1e-4 * np.sin(2 * np.pi * 200 * t)
    turns = _turning_points(x, 1e-2)
    np.testing.assert_allclose(t[turns], [0.25, 0.75, 1.25, 1.75], atol=2e-3)


def test_figure_has_three_panels_per_joint_and_loops_that_reverse():
    fit = identify_friction(robot("pelican"), pelican_recording().log)
    fig = fit.figure()
    assert len(fig.axes) == 3 * 2
    for j in range(2):
        window = presliding_window(fit, j)
        x = fit.data.angles[window, j]
        assert len(_turning_points(x, 5 * fit.data.step[j])) >= 4
        # a few presliding lengths: hysteresis, not sliding
        span = x.max() - x.min()
        presliding = fit.parameters["fc"][j] / fit.parameters["sigma0"][j]
        assert 0.5 * presliding < span < 20 * presliding
