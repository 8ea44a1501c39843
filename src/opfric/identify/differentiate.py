"""Zero-phase smoothing and differentiation of a log, and the choice of its window.

The rigid-body part of the torque needs the joint accelerations, which a quantised
encoder gives only through a second derivative: noise amplification decides the answer.
One Savitzky-Golay filter (a local cubic fitted by least squares over ``window``
samples, evaluated at the centre: symmetric, so no phase shift) gives the smoothed
angle, its first and second derivatives, and the smoothed torque. Because the *same*
linear filter acts on the torque and on the motion, the friction torque that comes out
is the friction torque seen through that filter; the fit passes the model's prediction
through it too (:meth:`SmoothingFilter.smooth`), so the filter's own smoothing is not an
error of the fit, only a loss of detail.

The window (:func:`choose_window`) is the shortest one for which the noise the angles'
second derivative puts into the torque, ``||h_a|| sqrt(sum_j M_ij^2 sigma_q,j^2)``, is at
most the noise the filtered torque keeps, ``||h_t|| sigma_tau,i``, on every joint ``i``:
longer windows only blur the friction's transients, shorter ones let the encoder's
quantisation dominate. ``h_a`` and ``h_t`` are the filter's coefficients composed with
what the angles and the torque pass first (an acceleration estimate, the torque's
alignment); ``sigma_q`` and ``sigma_tau`` are estimated from the log
(:func:`noise_level`, :func:`resolution`).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike
from scipy.signal import savgol_coeffs, savgol_filter

from .._validation import FloatArray

__all__ = ["SmoothingFilter", "choose_window", "noise_level", "resolution"]

#: the local polynomial's degree (2 would give the same smoothing and second derivative)
ORDER = 3
#: shortest and longest windows considered [samples]
MIN_WINDOW, MAX_WINDOW = 11, 201
_PROBE = 7  # window of the high-pass residual used to measure noise


@dataclass(frozen=True)
class SmoothingFilter:
    """A Savitzky-Golay filter of ``window`` (odd) samples and degree :data:`ORDER`.

    Attributes:
        window: samples in the window (odd).
        period: the sample period [s].
    """

    window: int
    period: float

    @property
    def half(self) -> int:
        """Samples on each side of the centre: the edges the fit leaves out."""
        return self.window // 2

    def smooth(self, x: FloatArray) -> FloatArray:
        """The smoothed signal, along axis 0."""
        return self.derivative(x, 0)

    def derivative(self, x: FloatArray, order: int) -> FloatArray:
        """The ``order``-th derivative (0: smoothing) along axis 0, [unit / s^order]."""
        result: FloatArray = savgol_filter(
            x, self.window, ORDER, deriv=order, delta=self.period, axis=0, mode="interp"
        )
        return result

    def smooth_at(self, x: FloatArray, index: np.ndarray) -> FloatArray:
        """The smoothed columns of ``x`` (N, p) at the samples ``index`` only, (len, p).

        ``index`` must keep :attr:`half` samples from both ends (no edge handling).
        """
        from ._kernel import correlate_at

        h = _coefficients(self.window, 0, self.period)[::-1]  # (window,), in sample order
        result: FloatArray = np.empty((index.shape[0], x.shape[1]))
        start = np.ascontiguousarray(index - self.half, dtype=np.int64)
        correlate_at(np.asarray(x, dtype=np.float64), h, start, result)
        return result

    def coefficients(self, order: int) -> FloatArray:
        """The convolution coefficients of the ``order``-th derivative [1 / s^order]."""
        return _coefficients(self.window, order, self.period)

    def noise_gain(self, order: int, *, prefilter: ArrayLike = (1.0,)) -> float:
        """``||h_order||``: the output noise per unit of white input noise [1 / s^order]
        (of the filter after ``prefilter``, a short FIR such as the torque's alignment)."""
        h = np.convolve(_coefficients(self.window, order, self.period), np.asarray(prefilter))
        return float(np.linalg.norm(h))


@lru_cache(maxsize=64)
def _coefficients(window: int, order: int, period: float) -> FloatArray:
    """The filter's convolution coefficients for the ``order``-th derivative."""
    h: FloatArray = savgol_coeffs(window, ORDER, order, delta=period)
    h.setflags(write=False)
    return h


def resolution(angles: FloatArray) -> float:
    """The encoder's step [rad] if the column is quantised, else 0.

    The smallest positive difference between the distinct values taken; a quantised
    column has every value a multiple of it (checked on the distinct values).
    """
    values = np.unique(angles)
    gaps = np.diff(values)
    gaps = gaps[gaps > 0]
    if gaps.size == 0:
        return 0.0
    step = float(gaps.min())
    scale = max(float(np.abs(values).max()), 1.0)
    if step <= 1e-12 * scale:  # float noise, not a quantiser
        return 0.0
    counts = (values - values[0]) / step
    quantised = np.abs(counts - np.round(counts)).max() < 1e-3
    return step if quantised else 0.0


def noise_level(x: FloatArray) -> FloatArray:
    """Standard deviation of the white noise in each column of ``x`` (robust estimate).

    The residual of a short cubic smoothing (:data:`_PROBE` samples) keeps the noise and
    almost none of a smooth signal; for white noise its variance is ``sigma^2 (1 - h_c)``
    (``h_c`` the filter's centre coefficient). The median absolute value, scaled for a
    normal distribution, keeps the rare fast transients (reversals) out of the estimate.
    """
    residual = x - savgol_filter(x, _PROBE, ORDER, axis=0, mode="interp")
    centre = float(savgol_coeffs(_PROBE, ORDER)[_PROBE // 2])
    mad = np.median(np.abs(residual - np.median(residual, axis=0)), axis=0)
    result: FloatArray = 1.4826 * mad / np.sqrt(1.0 - centre)
    return result


def choose_window(
    sigma_q: FloatArray,
    sigma_tau: FloatArray,
    mass_matrix: FloatArray,
    period: float,
    *,
    max_window: int = MAX_WINDOW,
    torque_prefilter: tuple[float, ...] = (1.0,),
    angle_prefilter: FloatArray | None = None,
) -> int:
    """The shortest odd window that meets the rule of the module docstring on every joint.

    Args:
        sigma_q: angle noise per joint [rad] (quantisation: step / sqrt(12)), shape (n,).
        sigma_tau: torque noise per joint [N m], shape (n,).
        mass_matrix: a typical M(q) of the log [kg m^2], shape (n, n).
        period: sample period [s].
        max_window: the longest window allowed (a short log caps it).
        torque_prefilter: the FIR the torque passes before the filter (its alignment).
        angle_prefilter: the FIR that turns angles into accelerations before the filter
            (default: none, the filter's own second derivative).

    Returns:
        The window [samples], odd, in ``[MIN_WINDOW, max_window]``.
    """
    angle_torque = np.sqrt((mass_matrix**2) @ (sigma_q**2))  # (n,) [N m s^2]
    top = max(MIN_WINDOW, max_window - (1 - max_window % 2))
    for window in range(MIN_WINDOW, top + 1, 2):
        f = SmoothingFilter(window, period)
        torque_gain = f.noise_gain(0, prefilter=torque_prefilter)
        angle_gain = (
            f.noise_gain(2)
            if angle_prefilter is None
            else f.noise_gain(0, prefilter=angle_prefilter)
        )
        if np.all(angle_gain * angle_torque <= torque_gain * sigma_tau):
            return window
    return top
