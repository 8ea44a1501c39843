"""Zero-phase differentiation of a log, one filter seen by torque and model alike.

The rigid-body part of the torque needs the joint accelerations, which a quantised
encoder gives only through a second derivative: noise amplification decides the answer.
A Savitzky-Golay filter (a local cubic fitted over ``window`` samples, evaluated at the
centre: symmetric, so no phase shift) gives the acceleration ``a = h_2 * q``. Summed by
parts, ``h_2 * q = g * (second difference of q) / dt^2`` with ``g`` a positive, bell-shaped
kernel of unit sum (:func:`acceleration_kernel`); and the second difference of samples of
a motion is its acceleration seen through the *hat* ``B(s) = (1 - |s|/dt)/dt`` (a
property of sampling, not of the filter). So the acceleration the filter gives is the
true one through ``g * B``, exactly, whatever the motion: every other torque is passed
through the same ``g * B`` (:meth:`SmoothingFilter.smooth`), so that the friction torque
that comes out is the true one through that filter, and the fit passes the model's
friction through it too. ``B`` on samples of a signal held constant over each sample (a
drive's torque command) is ``(tau_{k-1} + tau_k) / 2``; on samples of a continuous signal
(the model's friction, gravity, Coriolis), ``(x_{k-1} + 4 x_k + x_{k+1}) / 6``.

The window (:func:`choose_window`) is the shortest one for which the noise the angles'
second derivative puts into the torque, ``||h_2|| sqrt(sum_j M_ij^2 sigma_q,j^2)``, is at
most the noise the filtered torque keeps, ``||g * B|| sigma_tau,i``, on every joint
``i``: longer windows only blur the friction's transients, shorter ones let the
encoder's quantisation dominate. ``sigma_q`` and ``sigma_tau`` are estimated from the log
(:func:`noise_level`, :func:`resolution`).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.ndimage import correlate1d
from scipy.signal import savgol_coeffs, savgol_filter

from .._validation import FloatArray

__all__ = [
    "HELD",
    "SAMPLED",
    "SmoothingFilter",
    "acceleration_kernel",
    "choose_window",
    "noise_level",
    "resolution",
]

#: the local polynomial's degree (2 would give the same smoothing and second derivative)
ORDER = 3
#: shortest and longest windows considered [samples]
MIN_WINDOW, MAX_WINDOW = 11, 201
#: the hat B on samples of a signal held over each sample, and of a continuous one
HELD: tuple[float, ...] = (0.5, 0.5)
SAMPLED: tuple[float, ...] = (1 / 6, 2 / 3, 1 / 6)
_PROBE = 7  # window of the high-pass residual used to measure noise


@lru_cache(maxsize=64)
def _savgol(window: int, order: int, period: float) -> FloatArray:
    """Coefficients of the ``order``-th derivative, in sample order (``k - half`` first)."""
    h: FloatArray = savgol_coeffs(window, ORDER, order, delta=period, use="dot")
    h.setflags(write=False)
    return h


@lru_cache(maxsize=64)
def acceleration_kernel(window: int) -> FloatArray:
    """``g`` (length ``window - 2``, unit sum) with ``h_2 = g * [1, -2, 1] / dt^2``."""
    h2 = np.array(savgol_coeffs(window, ORDER, 2, use="dot"))
    g = np.zeros(window - 2)
    for i in range(window - 2):  # deconvolve [1, -2, 1]: exact, h_2 annihilates lines
        g[i] = h2[i]
        h2[i : i + 3] -= g[i] * np.array([1.0, -2.0, 1.0])
    g.setflags(write=False)
    return g


@lru_cache(maxsize=64)
def _kernel(window: int, hat: tuple[float, ...]) -> FloatArray:
    k: FloatArray = np.convolve(acceleration_kernel(window), np.asarray(hat))
    k.setflags(write=False)
    return k


@dataclass(frozen=True)
class SmoothingFilter:
    """The Savitzky-Golay filter of ``window`` (odd) samples and its kernel ``g * B``.

    Attributes:
        window: samples in the window (odd).
        period: the sample period [s].
    """

    window: int
    period: float

    @property
    def half(self) -> int:
        """Samples on each side of the centre that a filtered value depends on: the
        edges the fit leaves out."""
        return self.window // 2

    def derivative(self, x: FloatArray, order: int) -> FloatArray:
        """The local cubic's ``order``-th derivative (0: its value) along axis 0,
        [unit / s^order]; ``order = 2`` is the acceleration ``h_2 * q``."""
        result: FloatArray = savgol_filter(
            x, self.window, ORDER, deriv=order, delta=self.period, axis=0, mode="interp"
        )
        return result

    def smooth(self, x: FloatArray, *, hat: tuple[float, ...] = SAMPLED) -> FloatArray:
        """``x`` through ``g * B`` along axis 0 (``hat``: :data:`SAMPLED` for samples of a
        continuous signal, :data:`HELD` for a signal held over each sample, whose row ``k``
        acts from ``t_k`` to ``t_{k+1}``)."""
        k = _kernel(self.window, hat)
        # an even kernel (HELD) covers one more sample before the centre than after it
        result: FloatArray = correlate1d(x, k, axis=0, mode="nearest")
        return result

    def smooth_at(self, x: FloatArray, index: np.ndarray) -> FloatArray:
        """Columns of ``x`` (N, p) through ``g * B`` (:data:`SAMPLED`) at the samples
        ``index`` only, (len, p); ``index`` keeps :attr:`half` samples from both ends."""
        from ._kernel import correlate_at

        k = _kernel(self.window, SAMPLED)
        result: FloatArray = np.empty((index.shape[0], x.shape[1]))
        start = np.ascontiguousarray(index - self.half, dtype=np.int64)
        correlate_at(np.asarray(x, dtype=np.float64), k, start, result)
        return result

    def acceleration_gain(self) -> float:
        """``||h_2||`` [1/s^2]: acceleration noise per unit of white angle noise."""
        return float(np.linalg.norm(_savgol(self.window, 2, self.period)))

    def torque_gain(self, hat: tuple[float, ...]) -> float:
        """``||g * B||``: filtered torque noise per unit of white torque noise."""
        return float(np.linalg.norm(_kernel(self.window, hat)))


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
    torque_hat: tuple[float, ...] = HELD,
) -> int:
    """The shortest odd window that meets the rule of the module docstring on every joint.

    Args:
        sigma_q: angle noise per joint [rad] (quantisation: step / sqrt(12)), shape (n,).
        sigma_tau: torque noise per joint [N m], shape (n,).
        mass_matrix: a typical M(q) of the log [kg m^2], shape (n, n).
        period: sample period [s].
        max_window: the longest window allowed (a short log caps it).
        torque_hat: how the torque samples see the hat (:data:`HELD` or :data:`SAMPLED`).

    Returns:
        The window [samples], odd, in ``[MIN_WINDOW, max_window]``.
    """
    angle_torque = np.sqrt((mass_matrix**2) @ (sigma_q**2))  # (n,) [N m s^2]
    top = max(MIN_WINDOW, max_window - (1 - max_window % 2))
    for window in range(MIN_WINDOW, top + 1, 2):
        f = SmoothingFilter(window, period)
        if np.all(f.acceleration_gain() * angle_torque <= f.torque_gain(torque_hat) * sigma_tau):
            return window
    return top
