"""Standard errors that survive autocorrelated residuals and a quantised encoder.

The residuals of a fit to filtered data are correlated over at least the filter's
window (and over longer stretches where the model or the encoder's resolution leaves a
slow error), so the textbook least-squares covariance ``s^2 (J'J)^-1``, which assumes
independent samples, is too small. The sandwich over blocks

    Cov = (J'J)^-1 [ sum_b (J_b' r_b)(J_b' r_b)' ] (J'J)^-1 * B / (B - 1)

(``J`` the Jacobian of the prediction with respect to the parameters, ``r`` the
residuals, ``b`` runs over ``B`` contiguous blocks of samples) allows any correlation
within a block; it is the linearised form of the block bootstrap. Each block's
residuals are first corrected for the block's own influence on the fit,
``(I - H_bb)^-1 r_b`` with ``H_bb = J_b (J'J)^-1 J_b'`` (the jackknife form, whose scale
is ``(B - 1) / B``): a few blocks (those with reversals) carry most of the information
about ``sigma0``, and the plain sandwich underestimates exactly there. The block length
is :data:`BLOCKS_PER_CORRELATION` times the residuals' integrated correlation time (at
least two filter windows), with no fewer than :data:`MIN_BLOCKS` blocks.

The encoder's rounding. The friction state is driven by the measured angles, which are
off the true ones by up to half a step; where the motion turns, that error moves the
turning point and so the whole presliding transient after it, and the residuals do not
show it as noise. :func:`rounding_covariance` propagates it: each monotone stretch of the
measured angle is shifted by an independent offset, uniform in half a step either way
(the true turning points are anywhere within their counts), the prediction is
recomputed at the estimate, and the change is mapped onto the parameters through the
linearised fit, over :data:`ROUNDING_DRAWS` seeded draws. Its covariance is added to the
sandwich's. On simulated logs of the Pelican and the ur5 (quantised, with torque noise)
the two together give errors of about one standard error (``tests/test_identify_fit.py``).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .._validation import FloatArray

__all__ = ["block_length", "monotone_segments", "rounding_covariance", "sandwich_covariance"]

BLOCKS_PER_CORRELATION = 20
MIN_BLOCKS = 20
ROUNDING_DRAWS = 16
_MAX_LAG = 2000


def block_length(residual: FloatArray, window: int) -> int:
    """Samples per block: :data:`BLOCKS_PER_CORRELATION` integrated correlation times of
    ``residual``, at least ``2 window``, at most ``len / MIN_BLOCKS``."""
    r = residual - residual.mean()
    n = r.shape[0]
    var = float(r @ r)
    tau = 1.0
    if var > 0:
        spectrum = np.fft.rfft(r, 2 * n)
        acf = np.fft.irfft(spectrum * np.conj(spectrum))[: min(n, _MAX_LAG)] / var
        below = np.flatnonzero(acf < 0.05)
        cut = int(below[0]) if below.size else acf.shape[0]
        tau = max(1.0, 1.0 + 2.0 * float(acf[1:cut].sum()))
    length = max(int(np.ceil(BLOCKS_PER_CORRELATION * tau)), 2 * window)
    return int(max(1, min(length, n // MIN_BLOCKS)))


def sandwich_covariance(jacobian: FloatArray, residual: FloatArray, length: int) -> FloatArray:
    """The block sandwich covariance (module docstring), shape (p, p).

    Args:
        jacobian: d prediction / d parameters at the estimate, shape (N, p).
        residual: measured minus predicted, shape (N,).
        length: samples per block (the last, shorter block joins the one before).
    """
    n, p = jacobian.shape
    blocks = max(1, n // length)
    edges = np.linspace(0, n, blocks + 1).astype(int)
    bread = jacobian.T @ jacobian
    # a tiny ridge keeps nuisance columns without support (a constant zero) harmless
    ridge = 1e-12 * np.trace(bread) / p * np.eye(p)
    inv = np.linalg.inv(bread + ridge)
    scores = np.empty((blocks, p))
    for b in range(blocks):
        J_b = jacobian[edges[b] : edges[b + 1]]
        r_b = residual[edges[b] : edges[b + 1]]
        leverage = J_b @ inv @ J_b.T  # (L, L): the block's share of the fit
        keep = np.eye(r_b.shape[0]) - leverage
        try:
            corrected = np.linalg.solve(keep, r_b)
        except np.linalg.LinAlgError:  # a block that alone fixes a parameter
            corrected = np.linalg.lstsq(keep, r_b, rcond=None)[0]
        scores[b] = J_b.T @ corrected
    meat = scores.T @ scores
    scale = (blocks - 1) / blocks if blocks > 1 else 1.0
    cov: FloatArray = inv @ meat @ inv * scale
    return cov


def monotone_segments(x: FloatArray) -> np.ndarray:
    """The index of the monotone stretch each sample of ``x`` belongs to, (N,) int: a new
    stretch starts where the (non-zero) increments change sign."""
    n = x.shape[0]
    segment = np.zeros(n, dtype=np.int64)
    sign = np.sign(np.diff(x))
    moving = np.flatnonzero(sign)
    if moving.size:
        turns = np.concatenate(([0], (np.diff(sign[moving]) != 0).astype(np.int64)))
        at_step = np.zeros(n - 1, dtype=np.int64)
        at_step[moving] = np.cumsum(turns)
        segment[1:] = np.maximum.accumulate(at_step)
    return segment


def rounding_covariance(
    x: FloatArray,
    step: float,
    predict: Callable[[FloatArray], FloatArray],
    jacobian: FloatArray,
    *,
    seed: int = 0,
) -> FloatArray:
    """The covariance the encoder's rounding adds to the parameters (module docstring).

    Args:
        x: the measured angle [rad], (N,).
        step: the encoder step [rad].
        predict: the prediction (at the compared samples) for a given angle trace.
        jacobian: d prediction / d parameters at the estimate, (M, p).
        seed: seed of the offsets.

    Returns:
        (p, p).
    """
    segment = monotone_segments(x)
    gram = jacobian.T @ jacobian
    ridge = 1e-12 * np.trace(gram) / gram.shape[0] * np.eye(gram.shape[0])
    pinv = np.linalg.solve(gram + ridge, jacobian.T)  # (p, M): the linearised fit
    base = predict(x)
    rng = np.random.default_rng(seed)
    p = jacobian.shape[1]
    acc = np.zeros((p, p))
    for _ in range(ROUNDING_DRAWS):
        offset = rng.uniform(-0.5 * step, 0.5 * step, int(segment[-1]) + 1)[segment]
        change = pinv @ (predict(x + offset) - base)
        acc += np.outer(change, change)
    result: FloatArray = acc / ROUNDING_DRAWS
    return result
