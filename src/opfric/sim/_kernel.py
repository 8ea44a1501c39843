"""Compiled pieces of the plant's splitting step (see :mod:`opfric.sim.simulator`).

Between Pinocchio's ABA calls, a splitting substep does a few small vector operations
(the exact bristle update, the net torque, the Runge-Kutta combinations); each costs
about a microsecond with NumPy and a tenth of that here. Friction kinds known here:
viscous, viscous + Coulomb and Dahl; other models run the NumPy path.
``tests/test_kernel.py`` checks both paths give the same run.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

FRICTION_VISCOUS, FRICTION_COULOMB, FRICTION_DAHL = 0, 1, 2
_SERIES_LIMIT = 1e-12  # as in opfric.friction.base.relax


@njit(cache=True)
def relax_net_torque(  # pragma: no cover - compiled
    kind: int,
    z: np.ndarray,
    v: np.ndarray,
    h: float,
    tau: np.ndarray,
    fv: np.ndarray,
    fc: np.ndarray,
    sigma0: np.ndarray,
    psi_per_speed: np.ndarray,
    out: np.ndarray,
) -> None:
    """Advance the Dahl state z over ``h`` with v held (in place; ``h = 0``: no change),
    then write the net torque ``tau - f(z, v)`` into ``out``."""
    for i in range(v.shape[0]):
        f = fv[i] * v[i]
        if kind == FRICTION_DAHL:
            if h > 0.0:
                neg_ah = -psi_per_speed[i] * abs(v[i]) * h
                if neg_ah < -_SERIES_LIMIT:
                    phi = h * (math.expm1(neg_ah) / neg_ah)
                else:
                    phi = h * (1.0 + 0.5 * neg_ah)
                z[i] = math.exp(neg_ah) * z[i] + phi * v[i]
            f += sigma0[i] * z[i]
        elif kind == FRICTION_COULOMB:
            f += fc[i] * np.sign(v[i])
        out[i] = tau[i] - f


@njit(cache=True)
def axpy(y: np.ndarray, a: float, x: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover
    """out = y + a x."""
    for i in range(y.shape[0]):
        out[i] = y[i] + a * x[i]


@njit(cache=True)
def clip_torque(
    tau: np.ndarray, limit: np.ndarray, saturated: np.ndarray
) -> bool:  # pragma: no cover
    """Clip tau to +-limit in place, marking clipped joints; False if tau is not finite."""
    finite = True
    for i in range(tau.shape[0]):
        t = tau[i]
        if not math.isfinite(t):
            finite = False
        elif t > limit[i]:
            tau[i] = limit[i]
            saturated[i] = True
        elif t < -limit[i]:
            tau[i] = -limit[i]
            saturated[i] = True
    return finite


@njit(cache=True)
def within_speed(v: np.ndarray, max_speed: float) -> bool:  # pragma: no cover - compiled
    """All |v_i| <= max_speed (False for NaN)."""
    for i in range(v.shape[0]):
        if not abs(v[i]) <= max_speed:
            return False
    return True
