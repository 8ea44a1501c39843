"""The fit of one joint's friction: what every model's fit returns, and what they share.

A joint's measured friction ``y`` (through the smoothing filter ``S``) is compared with
the model's friction driven by the measured angles, through the same filter. Each model
is linear in some parameters once the others are fixed; the shared pieces here are the
regressors of the bristle state's unknown values (its initial value, and its value where
motion resumes after each rest), the least-squares solve and the standard errors.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .._validation import FloatArray
from .data import FrictionData
from .differentiate import SmoothingFilter
from .uncertainty import block_length, sandwich_covariance

__all__ = [
    "JointData",
    "JointEstimate",
    "estimate",
    "joint_data",
    "restart_columns",
    "solve_linear",
    "state_columns",
    "viscous_note",
]


@dataclass(frozen=True)
class JointData:
    """One joint's share of :class:`~opfric.identify.data.FrictionData`.

    Attributes:
        name: the joint.
        x: measured angle [rad], (N,).
        v: smoothed rate [rad/s], (N,).
        vf: the rate through the filter, the viscous regressor [rad/s], (N,).
        y: measured friction through the filter [N m], (N,).
        used: samples the fit uses, (N,) bool.
        index: the samples the fit compares (the joint's rests left out: their friction
            follows a dither below the encoder's resolution), (M,).
        stride: samples between two compared ones.
        filter: the smoothing filter.
        step: encoder step [rad] (0 if not quantised).
        noise_floor: expected noise of ``y`` [N m].
        episodes: samples where motion resumes after a rest.
    """

    name: str
    x: FloatArray
    v: FloatArray
    vf: FloatArray
    y: FloatArray
    used: np.ndarray
    index: np.ndarray
    stride: int
    filter: SmoothingFilter
    step: float
    noise_floor: float
    episodes: np.ndarray


def joint_data(data: FrictionData, j: int) -> JointData:
    """Joint ``j`` of ``data``."""
    return JointData(
        name=data.joint_names[j],
        x=data.angles[:, j],
        v=data.rates[:, j],
        vf=data.viscous[:, j],
        y=data.friction[:, j],
        used=data.used,
        index=data.index[~data.at_rest[data.index, j]],
        stride=int(data.index[1] - data.index[0]),
        filter=data.filter,
        step=float(data.step[j]),
        noise_floor=float(data.noise_floor[j]),
        episodes=data.episodes[j],
    )


@dataclass
class JointEstimate:
    """A model's fit of one joint.

    Attributes:
        values: parameter name -> estimate.
        stderr: parameter name -> standard error (``nan`` where not estimated).
        identifiable: parameter name -> whether the log pins it down.
        notes: why a parameter is not identifiable, or was fixed.
        prediction: the model's friction through the filter [N m], (N,).
        state: the model's unfiltered bristle torque ``sigma0 z`` [N m] (zeros for a
            static model), (N,).
        used: the samples the fit used, (N,) bool.
    """

    values: dict[str, float]
    stderr: dict[str, float]
    identifiable: dict[str, bool]
    notes: list[str] = field(default_factory=list)
    prediction: FloatArray = field(default_factory=lambda: np.zeros(0))
    state: FloatArray = field(default_factory=lambda: np.zeros(0))
    used: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))


def estimate(
    jd: JointData,
    index: np.ndarray,
    *,
    values: dict[str, float],
    stderr: dict[str, float],
    identifiable: dict[str, bool],
    notes: list[str],
    prediction: FloatArray,
    state: FloatArray,
) -> JointEstimate:
    """The :class:`JointEstimate` of a fit that compared the samples ``index``."""
    used = np.zeros(jd.x.shape[0], dtype=bool)
    used[index] = True
    return JointEstimate(
        values=values,
        stderr=stderr,
        identifiable=identifiable,
        notes=[f"joint {jd.name!r}: {n}" for n in notes],
        prediction=prediction,
        state=state,
        used=used,
    )


def viscous_note(name: str, stderr: float, v_top: float) -> str:
    """Why a viscous coefficient ``name`` is not identifiable."""
    return (
        f"{name}: +-{stderr:.2g} N m s/rad: the sliding speeds (up to {v_top:.3g} rad/s) "
        "span too little to separate viscous from Coulomb friction"
    )


def restart_columns(exponent: FloatArray, episodes: np.ndarray) -> FloatArray:
    """Weights ``exp(-(L_k - L_e))`` (``k >= e``, else 0) of the bristle state's unknown
    value at the start (``e = 0``) and at each episode start ``e``, shape (N, 1 + E)."""
    return state_columns(np.zeros(0), exponent, episodes)[:, 1:]


def state_columns(state: FloatArray, exponent: FloatArray, episodes: np.ndarray) -> FloatArray:
    """``[state, restart weights]`` (see :func:`restart_columns`), shape (N, 2 + E)."""
    from ._kernel import restart_weights

    starts = np.concatenate(([0], episodes)).astype(np.int64)
    out = np.empty((exponent.shape[0], 1 + starts.shape[0]), order="F")
    out[:, 0] = state if state.shape[0] else 0.0
    restart_weights(np.ascontiguousarray(exponent, dtype=np.float64), starts, out, 1)
    return out


def solve_linear(X: FloatArray, y: FloatArray) -> tuple[FloatArray, float]:
    """Least squares ``min |y - X theta|^2``: ``(theta, cost)``; columns without support
    (all zero) get a zero coefficient."""
    gram = X.T @ X
    scale = np.sqrt(np.diag(gram))
    live = scale > 1e-300
    theta = np.zeros(X.shape[1])
    if live.any():
        s = scale[live]
        g = gram[np.ix_(live, live)] / np.outer(s, s)
        h = (X[:, live].T @ y) / s
        try:
            sol = np.linalg.solve(g + 1e-12 * np.eye(g.shape[0]), h)
        except np.linalg.LinAlgError:
            sol = np.linalg.lstsq(g, h, rcond=None)[0]
        theta[live] = sol / s
    r = y - X @ theta
    return theta, float(r @ r)


def covariance(jacobian: FloatArray, residual: FloatArray, window: int) -> FloatArray:
    """The block-sandwich covariance of the parameters (see
    :mod:`opfric.identify.uncertainty`), columns without support dropped (0 there)."""
    live = np.any(jacobian != 0, axis=0)
    p = jacobian.shape[1]
    cov = np.zeros((p, p))
    length = block_length(residual, window)
    sub = sandwich_covariance(jacobian[:, live], residual, length)
    cov[np.ix_(live, live)] = sub
    return cov
