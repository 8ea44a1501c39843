"""The static map of one joint: Coulomb and viscous friction from sliding samples.

    f = fc sign(v) + fv v

by linear least squares on the *sliding* samples: those where the bristle state of the
joint's Dahl fit (:mod:`opfric.identify.fit_dahl`) is within 1 % of its sliding value
``fc sign(v)``, with the filter's half window kept away from any sample that is not (so
the filtered measurement there is the sliding friction itself). This is the model of
the compensation (17) in docs/theory.md; its standard errors are the block sandwich's.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import minimum_filter1d

from .._validation import FloatArray
from ..exceptions import IdentificationError
from .fit_dahl import MAX_RELATIVE_STDERR
from .joint_fit import JointData, JointEstimate, covariance, estimate, solve_linear, viscous_note

__all__ = ["fit_viscous_coulomb", "sliding_samples"]

#: a sample slides when the bristle torque is within this fraction of fc
SLIDING = 0.99
#: fewest sliding samples (compared ones) the static fit accepts
MIN_SLIDING = 50


def sliding_samples(jd: JointData, state: FloatArray, fc: float) -> np.ndarray:
    """Where the joint slides (module docstring), (N,) bool."""
    sliding = (np.abs(state) >= SLIDING * fc) & (np.sign(state) == np.sign(jd.v))
    eroded: np.ndarray = minimum_filter1d(sliding.astype(np.int8), jd.filter.window) > 0
    return eroded


def fit_viscous_coulomb(jd: JointData, dahl: JointEstimate) -> JointEstimate:
    """``fc``, ``fv`` of one joint from its sliding samples (module docstring).

    Args:
        jd: the joint's data.
        dahl: the joint's Dahl fit, whose bristle state tells where it slides.

    Raises:
        IdentificationError: fewer than :data:`MIN_SLIDING` sliding samples.
    """
    sliding = sliding_samples(jd, dahl.state, dahl.values["fc"])
    index = jd.index[sliding[jd.index]]
    if index.shape[0] < MIN_SLIDING:
        raise IdentificationError(
            f"joint {jd.name!r}: only {index.shape[0]} sliding samples (the bristles "
            f"saturated); the static fit needs at least {MIN_SLIDING}: a log with longer "
            "sweeps at constant speed"
        )
    direction = np.sign(dahl.state)
    X = np.column_stack((direction[index], jd.vf[index]))
    theta, _ = solve_linear(X, jd.y[index])
    fc, fv = float(theta[0]), float(theta[1])
    if not fc > 0:
        raise IdentificationError(
            f"joint {jd.name!r}: the sliding friction fits fc = {fc:.3g} N m, not positive"
        )
    residual = jd.y[index] - X @ theta
    cov = covariance(X, residual, max(1, jd.filter.window // jd.stride))
    stderr = {"fc": float(np.sqrt(cov[0, 0])), "fv": float(np.sqrt(cov[1, 1]))}
    values = {"fc": fc, "fv": max(fv, 0.0)}
    notes = []
    if fv < 0:
        notes.append(f"fv fitted as {fv:.3g} +- {stderr['fv']:.2g} N m s/rad, set to 0")
    v_top = float(np.abs(jd.v[index]).max())
    identifiable = {
        "fc": stderr["fc"] <= MAX_RELATIVE_STDERR["fc"] * fc,
        "fv": stderr["fv"] * v_top <= MAX_RELATIVE_STDERR["fv"] * fc,
    }
    if not identifiable["fv"]:
        notes.append(viscous_note("fv", stderr["fv"], v_top))
    prediction = fc * jd.filter.smooth(np.sign(jd.v)) + values["fv"] * jd.vf
    return estimate(
        jd, index, values=values, stderr=stderr, identifiable=identifiable, notes=notes,
        prediction=prediction, state=np.zeros_like(prediction),
    )  # fmt: skip
