"""The Pelican's dynamics in closed form (docs/pelican.md, 'Dynamics in closed form'),
written independently of Pinocchio."""

from __future__ import annotations

import numpy as np

L1, L2 = 0.26, 0.26
LC1, LC2 = 0.0983, 0.0229
M1, M2 = 6.5225, 2.0458
I1, I2 = 0.1213, 0.0116
G = 9.81


def h(q: np.ndarray) -> np.ndarray:
    return np.array(
        [
            L1 * np.sin(q[0]) + L2 * np.sin(q[0] + q[1]),
            -L1 * np.cos(q[0]) - L2 * np.cos(q[0] + q[1]),
        ]
    )


def mass(q: np.ndarray) -> np.ndarray:
    c2 = np.cos(q[1])
    m11 = M1 * LC1**2 + M2 * (L1**2 + LC2**2 + 2 * L1 * LC2 * c2) + I1 + I2
    m12 = M2 * (LC2**2 + L1 * LC2 * c2) + I2
    m22 = M2 * LC2**2 + I2
    return np.array([[m11, m12], [m12, m22]])


def coriolis(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    s = M2 * L1 * LC2 * np.sin(q[1])
    return np.array([[-s * v[1], -s * (v[0] + v[1])], [s * v[0], 0.0]])


def gravity(q: np.ndarray) -> np.ndarray:
    g1 = (M1 * LC1 + M2 * L1) * G * np.sin(q[0]) + M2 * LC2 * G * np.sin(q[0] + q[1])
    return np.array([g1, M2 * LC2 * G * np.sin(q[0] + q[1])])
