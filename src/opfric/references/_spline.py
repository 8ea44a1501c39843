"""The minimum-jerk spline through points at given times (docs/theory.md, "Tracking").

Among the functions with square-integrable third derivative that pass through the
points at the given times and start and end at rest (zero velocity and acceleration),
the one of least ``integral |d3y/dt3|^2 dt`` is a quintic on each interval, four times
continuously differentiable at the interior knots: the clamped quintic spline. Two
points give the minimum-jerk move ``y0 + (y1 - y0) (10 s^3 - 15 s^4 + 6 s^5)``,
``s = (t - t0) / (t1 - t0)``.

SciPy's B-spline interpolation (degree 5, knots at the data times, the four end
conditions) gives the velocity and acceleration at every knot; each interval is then
written as the quintic Hermite polynomial of its end values, the form the compiled
evaluation reads.
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import make_interp_spline

from .._validation import FloatArray


def hermite_quintic(
    h: float,
    y0: FloatArray,
    v0: FloatArray,
    a0: FloatArray,
    y1: FloatArray,
    v1: FloatArray,
    a1: FloatArray,
) -> FloatArray:
    """Coefficients ``c_k`` (6, D) of ``p(tau) = sum_k c_k tau^k`` on ``[0, h]`` with
    ``p, p', p''`` equal to ``(y0, v0, a0)`` at 0 and ``(y1, v1, a1)`` at ``h``."""
    d = y1 - y0
    h2 = h * h
    c = np.empty((6, *np.shape(y0)))
    c[0] = y0
    c[1] = v0
    c[2] = 0.5 * a0
    c[3] = (20.0 * d - (8.0 * v1 + 12.0 * v0) * h - (3.0 * a0 - a1) * h2) / (2.0 * h2 * h)
    c[4] = (-30.0 * d + (14.0 * v1 + 16.0 * v0) * h + (3.0 * a0 - 2.0 * a1) * h2) / (2.0 * h2 * h2)
    c[5] = (12.0 * d - 6.0 * (v1 + v0) * h - (a0 - a1) * h2) / (2.0 * h2 * h2 * h)
    return c


def minimum_jerk_spline(times: FloatArray, points: FloatArray) -> FloatArray:
    """The clamped quintic spline through ``points`` (K+1, D) at ``times`` (K+1,).

    Args:
        times: strictly increasing knot times [s], at least two.
        points: the values at the knots.

    Returns:
        ``coef`` (K, 6, D): interval ``i`` is ``sum_k coef[i, k] (t - times[i])^k``.
    """
    k = times.shape[0] - 1
    dim = points.shape[1]
    zero = np.zeros(dim)
    if k == 1:  # the minimum-jerk move; no system to solve
        vel = np.zeros((2, dim))
        acc = np.zeros((2, dim))
    else:
        spline = make_interp_spline(
            times, points, k=5, bc_type=([(1, zero), (2, zero)], [(1, zero), (2, zero)])
        )
        vel = np.asarray(spline(times, 1), dtype=float)
        acc = np.asarray(spline(times, 2), dtype=float)
        vel[[0, -1]] = 0.0  # exactly at rest at both ends
        acc[[0, -1]] = 0.0
    coef = np.empty((k, 6, dim))
    for i in range(k):
        coef[i] = hermite_quintic(
            float(times[i + 1] - times[i]),
            points[i], vel[i], acc[i], points[i + 1], vel[i + 1], acc[i + 1],
        )  # fmt: skip
    return coef
