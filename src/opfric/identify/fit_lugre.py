"""The LuGre fit of one joint: the Stribeck map and the bristle stiffness together.

LuGre friction (:class:`~opfric.friction.LuGreFriction`) without bristle damping
(``sigma1 = 0``, not fitted: its effect is a damping of the presliding oscillation faster
than the filtered log resolves), with ``s = sigma0 z``:

    f = s + sigma2 v,    ds = sigma0 (dx - |dx| s / g(v)),
    g(v) = fc + (fs - fc) exp(-(v / vs)^2)

The state is simulated sample by sample from the measured angles (the rate enters only
through ``g``, at the smoothed rate; :mod:`opfric.identify._kernel`). ``f`` is linear in
``sigma2`` and the state's unknown values at the start and after rests; the other four,
``(log sigma0, log fc, log(fs - fc), log vs)``, are found by nonlinear least squares
(trust region, the linear ones projected out), starting from the joint's Dahl fit and a
static Stribeck map on its sliding samples (a grid over ``vs``, linear in the levels).
Standard errors as for Dahl (:mod:`opfric.identify.uncertainty`).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from scipy.optimize import least_squares

from .._validation import FloatArray
from ._kernel import bristle_state
from .fit_dahl import MAX_RELATIVE_STDERR, rho_range
from .fit_static import MIN_SLIDING, sliding_samples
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

__all__ = ["fit_lugre"]

_VS_GRID = 25
_VS_STARTS = 6
_STEP = 1e-3  # of the log parameters, for the Jacobian


def _split(phi: FloatArray) -> tuple[float, float, float, float]:
    sigma0, fc = math.exp(phi[0]), math.exp(phi[1])
    return sigma0, fc, fc + math.exp(phi[2]), math.exp(phi[3])


def _design(
    jd: JointData, phi: FloatArray, index: np.ndarray | None
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """``(S s, X, s, R)`` at ``index`` (all samples if None): the filtered bristle torque,
    the regressors ``[v, S R]`` of ``(sigma2, restarts)``, and unfiltered ``s`` and ``R``."""
    sigma0, fc, fs, vs = _split(phi)
    s, exponent = bristle_state(jd.x, jd.v, sigma0, fc, fs, vs)
    states = state_columns(s, exponent, jd.episodes)
    restarts = states[:, 1:]
    if index is None:
        smoothed, v = jd.filter.smooth(states), jd.vf
    else:
        smoothed, v = jd.filter.smooth_at(states, index), jd.vf[index]
    return smoothed[:, 0], np.column_stack((v, smoothed[:, 1:])), s, restarts


def _residual(jd: JointData, phi: FloatArray) -> FloatArray:
    s_f, X, _, _ = _design(jd, phi, jd.index)
    target = jd.y[jd.index] - s_f
    theta, _ = solve_linear(X, target)
    result: FloatArray = target - X @ theta
    return result


def _stribeck_start(jd: JointData, dahl: JointEstimate) -> tuple[float, float, float]:
    """``(fc, fs, vs)`` of the static Stribeck map on the sliding samples (a grid in vs)."""
    fc0 = dahl.values["fc"]
    sliding = sliding_samples(jd, dahl.state, fc0)
    index = jd.index[sliding[jd.index]]
    speeds = np.abs(jd.v[index])
    if index.shape[0] < MIN_SLIDING:
        return fc0, 1.1 * fc0, float(np.median(np.abs(jd.v[jd.index])))
    direction = np.sign(jd.v[index])
    best = (np.inf, fc0, 1.1 * fc0, float(np.median(speeds)))
    for vs in np.geomspace(max(speeds.min(), 1e-4), speeds.max(), _VS_GRID):
        X = np.column_stack((direction, direction * np.exp(-((speeds / vs) ** 2)), jd.vf[index]))
        theta, cost = solve_linear(X, jd.y[index])
        if theta[1] > 0 and theta[0] > 0 and cost < best[0]:
            best = (cost, float(theta[0]), float(theta[0] + theta[1]), float(vs))
    return best[1], best[2], best[3]


def fit_lugre(jd: JointData, dahl: JointEstimate) -> JointEstimate:
    """Fit ``sigma0``, ``fc``, ``fs``, ``vs``, ``sigma2`` of one joint (module docstring).

    Args:
        jd: the joint's data.
        dahl: the joint's Dahl fit (the starting point).
    """
    fc0, fs0, vs0 = _stribeck_start(jd, dahl)
    rho = dahl.values["sigma0"] / dahl.values["fc"]
    speeds = np.abs(jd.v[jd.index])
    v_lo = max(float(np.percentile(speeds, 1)), 1e-5)
    v_hi = max(float(speeds.max()), 10 * v_lo)
    lo_rho, hi_rho = rho_range(jd)
    lower = np.array([lo_rho + math.log(fc0), math.log(0.2 * fc0), math.log(1e-4 * fc0),
                      math.log(v_lo)])  # fmt: skip
    upper = np.array([hi_rho + math.log(fc0), math.log(5 * fc0), math.log(5 * fc0),
                      math.log(v_hi)])  # fmt: skip
    # start: the Stribeck map's levels, and the best of a few Stribeck speeds for the
    # dynamic model (the static map sees few slow samples when sweeps are short)
    start = np.array([math.log(rho * fc0), math.log(fc0),
                      math.log(max(fs0 - fc0, 0.05 * fc0)), math.log(vs0)])  # fmt: skip
    candidates = [np.clip(start, lower, upper)]
    for vs in np.geomspace(v_lo, v_hi, _VS_STARTS):
        c = start.copy()
        c[2], c[3] = math.log(0.3 * fc0), math.log(vs)
        candidates.append(np.clip(c, lower, upper))
    costs = [float(np.sum(_residual(jd, c) ** 2)) for c in candidates]
    phi0 = candidates[int(np.argmin(costs))]
    result = least_squares(lambda p: _residual(jd, p), phi0, method="trf", bounds=(lower, upper),
                           diff_step=_STEP, max_nfev=200)  # fmt: skip
    phi = np.asarray(result.x, dtype=float)
    sigma0, fc, fs, vs = _split(phi)
    index = jd.index
    s_f, X, s, restarts = _design(jd, phi, index)
    theta, _ = solve_linear(X, jd.y[index] - s_f)
    sigma2 = float(theta[0])
    residual = jd.y[index] - s_f - X @ theta

    def predict(p: FloatArray, x: FloatArray | None = None) -> FloatArray:
        data = jd if x is None else replace(jd, x=x)
        sf, Xp, _, _ = _design(data, p, index)
        out: FloatArray = sf + Xp @ theta
        return out

    columns = []
    for k in range(4):
        dp = np.zeros(4)
        dp[k] = _STEP
        columns.append((predict(phi + dp) - predict(phi - dp)) / (2 * _STEP))
    jac = np.column_stack((*columns, X))
    cov = covariance(jac, residual, max(1, jd.filter.window // jd.stride))
    if jd.step > 0:
        cov = cov + rounding_covariance(jd.x, jd.step, lambda x: predict(phi, x), jac)
    drop = fs - fc
    var_fs = fc**2 * cov[1, 1] + drop**2 * cov[2, 2] + 2 * fc * drop * cov[1, 2]
    stderr = {
        "sigma0": sigma0 * math.sqrt(max(cov[0, 0], 0.0)),
        "sigma1": math.nan,
        "sigma2": math.sqrt(max(cov[4, 4], 0.0)),
        "fc": fc * math.sqrt(max(cov[1, 1], 0.0)),
        "fs": math.sqrt(max(var_fs, 0.0)),
        "vs": vs * math.sqrt(max(cov[3, 3], 0.0)),
    }
    se_drop = drop * math.sqrt(max(cov[2, 2], 0.0))
    values = {"sigma0": sigma0, "sigma1": 0.0, "sigma2": max(sigma2, 0.0), "fc": fc,
              "fs": fs, "vs": vs}  # fmt: skip
    notes = ["sigma1 fixed at 0: bristle damping is not fitted"]
    if sigma2 < 0:
        notes.append(f"sigma2 fitted as {sigma2:.3g} +- {stderr['sigma2']:.2g} N m s/rad, set to 0")
    v_top = float(np.abs(jd.v[index]).max())
    stribeck = drop > 2.0 * se_drop
    identifiable = {
        "sigma0": stderr["sigma0"] <= MAX_RELATIVE_STDERR["sigma0"] * sigma0,
        "sigma1": False,
        "sigma2": stderr["sigma2"] * v_top <= MAX_RELATIVE_STDERR["fv"] * fc,
        "fc": stderr["fc"] <= MAX_RELATIVE_STDERR["fc"] * fc,
        "fs": stribeck and stderr["fs"] <= MAX_RELATIVE_STDERR["fc"] * fs,
        "vs": stribeck and stderr["vs"] <= MAX_RELATIVE_STDERR["sigma0"] * vs,
    }
    if not stribeck:
        notes.append(
            f"fs, vs: the stiction level is not above the Coulomb level beyond the noise "
            f"(fs - fc = {drop:.3g} +- {se_drop:.2g} N m): no Stribeck effect in the log"
        )
    for name in ("sigma0", "fc"):
        if not identifiable[name]:
            notes.append(f"{name}: +-{stderr[name]:.2g}: not pinned down by the log")
    if not identifiable["sigma2"]:
        notes.append(viscous_note("sigma2", stderr["sigma2"], v_top))
    s_all, X_all, _, _ = _design(jd, phi, None)
    return estimate(
        jd, index, values=values, stderr=stderr, identifiable=identifiable, notes=notes,
        prediction=s_all + X_all @ theta, state=s + restarts @ theta[1:],
    )  # fmt: skip
