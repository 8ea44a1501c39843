"""The Dahl fit of one joint: ``sigma0`` by simulation error, ``fc`` and ``fv`` with it.

Dahl friction, (2)-(3) in docs/theory.md, written with the normalised bristle state
``w = sigma0 z / fc`` and ``rho = sigma0 / fc`` [1/rad] (the inverse presliding length):

    f = fc w + fv v,     dw = rho (dx - |dx| w)

``w`` depends only on ``rho`` and the measured angles (it is simulated sample by sample
with the plant's exact update, :mod:`opfric.identify._kernel`), and ``f`` is linear in
``fc``, ``fv`` and the unknown values of ``w`` at the start and where motion resumes after
each rest. So for each ``rho`` a linear least-squares problem gives the best ``fc``,
``fv`` (variable projection), and the fit minimises that cost over ``rho`` alone: on a
grid of ``log rho`` from the joint's span of motion to two encoder steps, then by Brent's
method in the best bracket. All samples count: sliding ones pin ``fc``, ``fv``; the
transients after reversals and the small oscillations pin ``rho``. ``sigma0 = rho fc``.

Standard errors: the block sandwich (:mod:`opfric.identify.uncertainty`) on the
parameters ``(log rho, fc, fv, ...)``, ``d/d log rho`` by central differences, and
``sigma0``'s by the delta method. A parameter is reported *not identifiable* when its
relative standard error exceeds :data:`MAX_RELATIVE_STDERR` (for ``fv``: when the
viscous torque at the log's top speed is not pinned within that fraction of ``fc``),
or when ``rho`` ends on the edge of its range.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from scipy.optimize import minimize_scalar

from .._validation import FloatArray
from ..exceptions import IdentificationError
from ._kernel import bristle_state
from .joint_fit import (
    JointData,
    JointEstimate,
    covariance,
    estimate,
    solve_linear,
    state_columns,
    viscous_note,
)
from .uncertainty import rounding_covariance

__all__ = ["MAX_RELATIVE_STDERR", "fit_dahl"]

#: relative standard error above which a parameter is reported not identifiable
MAX_RELATIVE_STDERR = {"sigma0": 0.5, "fc": 0.1, "fv": 0.1}
GRID_POINTS = 40
_SHORTEST_PRESLIDING = 1e-6  # [rad], when the angles are not quantised
_STEP = 1e-3  # of log rho, for d/d log rho


def design(
    jd: JointData, rho: float, index: np.ndarray | None = None
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(X, w, R)``: the filtered regressors ``[S w, v, S R]`` of ``(fc, fv, restarts)``
    at the samples ``index`` (default: all), the normalised state ``w`` and the restart
    weights ``R`` (unfiltered, every sample)."""
    w, exponent = bristle_state(jd.x, jd.v, rho, 1.0)
    states = state_columns(w, exponent, jd.episodes)
    restarts = states[:, 1:]
    if index is None:
        smoothed, v = jd.filter.smooth(states), jd.vf
    else:
        smoothed, v = jd.filter.smooth_at(states, index), jd.vf[index]
    X = np.column_stack((smoothed[:, 0], v, smoothed[:, 1:]))
    return X, w, restarts


def _cost(jd: JointData, log_rho: float) -> float:
    X, _, _ = design(jd, math.exp(log_rho), jd.index)
    return solve_linear(X, jd.y[jd.index])[1]


def rho_range(jd: JointData) -> tuple[float, float]:
    """``(log rho_min, log rho_max)``: a presliding length from the joint's span of motion
    down to two encoder steps."""
    span = float(jd.x.max() - jd.x.min())
    shortest = max(2.0 * jd.step, _SHORTEST_PRESLIDING)
    return math.log(1.0 / span), math.log(1.0 / shortest)


def fit_dahl(jd: JointData) -> JointEstimate:
    """Fit ``sigma0``, ``fc``, ``fv`` of one joint (module docstring).

    Raises:
        IdentificationError: the fitted Coulomb level is not positive.
    """
    lo, hi = rho_range(jd)
    grid = np.linspace(lo, hi, GRID_POINTS)
    costs = np.array([_cost(jd, g) for g in grid])
    i = int(np.argmin(costs))
    bracket = (grid[max(i - 1, 0)], grid[min(i + 1, GRID_POINTS - 1)])
    best_tolerance = 1e-4
    best = minimize_scalar(
        lambda g: _cost(jd, g), bounds=bracket, method="bounded", options={"xatol": best_tolerance}
    )
    log_rho = float(best.x)
    rho = math.exp(log_rho)
    index = jd.index
    X, w, restarts = design(jd, rho, index)
    theta, _ = solve_linear(X, jd.y[index])
    fc, fv = float(theta[0]), float(theta[1])
    if not fc > 0:
        raise IdentificationError(
            f"joint {jd.name!r}: the fitted Coulomb level is fc = {fc:.3g} N m, not positive: "
            "the torque left after the rigid-body model does not oppose the motion (check "
            "the URDF's masses, the torque's sign and units, and --torque timing)"
        )
    residual = jd.y[index] - X @ theta
    up = design(jd, math.exp(log_rho + _STEP), index)[0] @ theta
    down = design(jd, math.exp(log_rho - _STEP), index)[0] @ theta
    jac = np.column_stack(((up - down) / (2 * _STEP), X))
    cov = covariance(jac, residual, jd.filter.window // jd.stride)
    if jd.step > 0:

        def predict(x: FloatArray) -> FloatArray:
            return design(replace(jd, x=x), rho, index)[0] @ theta

        cov = cov + rounding_covariance(jd.x, jd.step, predict, jac)
    var_log_rho, var_fc, var_fv = cov[0, 0], cov[1, 1], cov[2, 2]
    sigma0 = rho * fc
    var_log_sigma0 = var_log_rho + var_fc / fc**2 + 2.0 * cov[0, 1] / fc
    stderr = {
        "sigma0": sigma0 * math.sqrt(max(var_log_sigma0, 0.0)),
        "fc": math.sqrt(max(var_fc, 0.0)),
        "fv": math.sqrt(max(var_fv, 0.0)),
    }
    values = {"sigma0": sigma0, "fc": fc, "fv": fv}
    notes: list[str] = []
    if fv < 0:
        notes.append(f"fv fitted as {fv:.3g} +- {stderr['fv']:.2g} N m s/rad, set to 0")
        values["fv"] = 0.0
    v_top = float(np.abs(jd.v[index]).max())
    identifiable = {
        "sigma0": stderr["sigma0"] <= MAX_RELATIVE_STDERR["sigma0"] * sigma0,
        "fc": stderr["fc"] <= MAX_RELATIVE_STDERR["fc"] * fc,
        "fv": stderr["fv"] * v_top <= MAX_RELATIVE_STDERR["fv"] * fc,
    }
    at_edge = min(log_rho - lo, hi - log_rho) < 10 * best_tolerance
    if at_edge:
        identifiable["sigma0"] = False
        if hi - log_rho < log_rho - lo:
            notes.append(
                f"sigma0: the presliding range fc/sigma0 fits shorter than two encoder steps "
                f"({math.exp(-hi):.3g} rad), the shortest the log resolves: sigma0 is only "
                f"known to exceed {sigma0:.4g} N m/rad"
            )
        else:
            notes.append(
                f"sigma0: the presliding range fc/sigma0 fits longer than the joint's motion "
                f"({math.exp(-lo):.3g} rad): sigma0 is only known to be below {sigma0:.4g} N m/rad"
            )
    elif not identifiable["sigma0"]:
        notes.append(
            f"sigma0: +-{100 * stderr['sigma0'] / sigma0:.0f} %: the log has too few reversals "
            "or small oscillations that resolve the presliding"
        )
    if not identifiable["fc"]:
        notes.append(f"fc: +-{100 * stderr['fc'] / fc:.0f} %: too little sliding")
    if not identifiable["fv"]:
        notes.append(viscous_note("fv", stderr["fv"], v_top))
    return estimate(
        jd, index, values=values, stderr=stderr, identifiable=identifiable, notes=notes,
        prediction=design(jd, rho)[0] @ theta, state=fc * w + restarts @ theta[2:],
    )  # fmt: skip
