"""The arithmetic of one control step after the Pinocchio pass, compiled with numba.

Each small NumPy operation costs about a microsecond of interpreter overhead, and a
control step of (7)-(9) written with NumPy takes some thirty of them. This module does
the same arithmetic in one compiled call: the task output and analytical Jacobian from
the frame terms, the pose error, the resolved acceleration ``u`` (an LU solve with
partial pivoting), the torque (7) with the compensation's term, and the exact observer
update (8)-(9). ``tests/test_kernel.py`` checks it against the NumPy path
(:meth:`ResolvedAccelerationController.step` with ``backend="numpy"``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .compensation import COMP_COULOMB, COMP_DAHL_EULER, COMP_DAHL_EXACT, COMP_VISCOUS

TASK_POSITION = 0
TASK_POSE_RPY = 1

_SERIES_LIMIT = 1e-12  # as in opfric.friction.base.relax
_GIMBAL_BAND = 1e-3  # as in pinocchio.rpy.matrixToRpy


@njit(cache=True)
def _rpy(R: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover - compiled
    # Pinocchio's matrixToRpy: R = Rz(yaw) Ry(pitch) Rx(roll)
    m = math.sqrt(R[2, 2] * R[2, 2] + R[2, 1] * R[2, 1])
    p = math.atan2(-R[2, 0], m)
    if abs(abs(p) - 0.5 * math.pi) < _GIMBAL_BAND:
        r = 0.0
        y = math.atan2(-R[0, 1], R[1, 1])
    else:
        y = math.atan2(R[1, 0], R[0, 0])
        r = math.atan2(R[2, 1], R[2, 2])
    out[0] = r
    out[1] = p
    out[2] = y


@njit(cache=True)
def _lu_solve(
    A: np.ndarray, b: np.ndarray, x: np.ndarray, work: np.ndarray
) -> None:  # pragma: no cover
    """x = A^-1 b by Gaussian elimination with partial pivoting (A is not modified)."""
    n = A.shape[0]
    for i in range(n):
        for j in range(n):
            work[i, j] = A[i, j]
        x[i] = b[i]
    for k in range(n):
        p = k
        big = abs(work[k, k])
        for i in range(k + 1, n):
            if abs(work[i, k]) > big:
                big = abs(work[i, k])
                p = i
        if p != k:
            for j in range(n):
                t = work[k, j]
                work[k, j] = work[p, j]
                work[p, j] = t
            t = x[k]
            x[k] = x[p]
            x[p] = t
        piv = work[k, k]
        for i in range(k + 1, n):
            f = work[i, k] / piv
            if f != 0.0:
                for j in range(k + 1, n):
                    work[i, j] -= f * work[k, j]
                x[i] -= f * x[k]
    for i in range(n - 1, -1, -1):
        s = x[i]
        for j in range(i + 1, n):
            s -= work[i, j] * x[j]
        x[i] = s / work[i, i]


@njit(cache=True)
def condition_1(A: np.ndarray, work: np.ndarray) -> float:  # pragma: no cover - compiled
    """The 1-norm condition number ||A||_1 ||A^-1||_1 (inf if A is singular)."""
    n = A.shape[0]
    norm_a = 0.0
    for j in range(n):
        s = 0.0
        for i in range(n):
            s += abs(A[i, j])
        norm_a = max(norm_a, s)
    e = np.zeros(n)
    col = np.empty(n)
    norm_inv = 0.0
    for j in range(n):
        e[:] = 0.0
        e[j] = 1.0
        _lu_solve(A, e, col, work)
        s = 0.0
        for i in range(n):
            s += abs(col[i])
        if not math.isfinite(s):
            return math.inf
        norm_inv = max(norm_inv, s)
    return norm_a * norm_inv


@njit(cache=True)
def step_kernel(  # pragma: no cover - compiled; checked against the NumPy path
    task_kind: int,
    rows: np.ndarray,
    position: np.ndarray,
    rotation: np.ndarray,
    J6: np.ndarray,
    dJ6: np.ndarray,
    M: np.ndarray,
    nle: np.ndarray,
    v: np.ndarray,
    y_d: np.ndarray,
    kp: np.ndarray,
    kv: np.ndarray,
    comp_kind: int,
    fv: np.ndarray,
    fc: np.ndarray,
    sigma0: np.ndarray,
    k0: np.ndarray,
    psi_per_speed: np.ndarray,
    x: np.ndarray,
    v_last: np.ndarray,
    dt: float,
    tau: np.ndarray,
    u: np.ndarray,
    y: np.ndarray,
    err: np.ndarray,
    z_hat: np.ndarray,
    Ja: np.ndarray,
    work: np.ndarray,
) -> float:
    """One sample of (7)-(9); writes tau, u, y, err, z_hat, Ja and updates x in place.

    Returns the 1-norm condition number of the geometric Jacobian rows the task uses
    (``Ja`` for a position task, the 6 x 6 frame Jacobian for a pose task).
    """
    n = v.shape[0]
    jdv = np.empty(n)  # Jdot v
    if task_kind == TASK_POSITION:
        for i in range(n):
            r = rows[i]
            y[i] = position[r]
            s = 0.0
            for j in range(n):
                Ja[i, j] = J6[r, j]
                s += dJ6[r, j] * v[j]
            jdv[i] = s
    else:
        rpy = np.empty(3)
        _rpy(rotation, rpy)
        for i in range(3):
            y[i] = position[i]
            y[3 + i] = rpy[i]
        cp, sp = math.cos(rpy[1]), math.sin(rpy[1])
        cy, sy = math.cos(rpy[2]), math.sin(rpy[2])
        e_inv = np.array(
            [[cy / cp, sy / cp, 0.0], [-sy, cy, 0.0], [cy * sp / cp, sy * sp / cp, 1.0]]
        )
        omega = np.zeros(3)
        domega = np.zeros(3)  # dJ_w v
        for i in range(3):
            s = 0.0
            ds = 0.0
            s_lin = 0.0
            for j in range(n):
                Ja[i, j] = J6[i, j]
                s += J6[3 + i, j] * v[j]
                ds += dJ6[3 + i, j] * v[j]
                s_lin += dJ6[i, j] * v[j]
            omega[i] = s
            domega[i] = ds
            jdv[i] = s_lin
        for i in range(3):
            for j in range(n):
                Ja[3 + i, j] = (
                    e_inv[i, 0] * J6[3, j] + e_inv[i, 1] * J6[4, j] + e_inv[i, 2] * J6[5, j]
                )
        rpy_dot = e_inv @ omega
        dp, dy = rpy_dot[1], rpy_dot[2]
        e_dot = np.array(
            [
                [-sy * cp * dy - cy * sp * dp, -cy * dy, 0.0],
                [cy * cp * dy - sy * sp * dp, -sy * dy, 0.0],
                [-cp * dp, 0.0, 0.0],
            ]
        )
        w = domega - e_dot @ rpy_dot
        jdv_w = e_inv @ w
        for i in range(3):
            jdv[3 + i] = jdv_w[i]
    # pose error, angles wrapped to (-pi, pi]
    for i in range(n):
        e = y_d[i] - y[i]
        if task_kind == TASK_POSE_RPY and i >= 3:
            e = e - 2.0 * math.pi * np.rint(e / (2.0 * math.pi))
        err[i] = e
    # rhs = Kp e - Kv J v - Jdot v ;  u = J^-1 rhs
    jv = Ja @ v
    rhs = kp @ err - kv @ jv - jdv
    _lu_solve(Ja, rhs, u, work)
    # tau = M u + C v + g + friction term
    for i in range(n):
        s = nle[i]
        for j in range(n):
            s += M[i, j] * u[j]
        tau[i] = s
    if comp_kind == COMP_VISCOUS:
        for i in range(n):
            tau[i] += fv[i] * v[i]
    elif comp_kind == COMP_COULOMB:
        for i in range(n):
            tau[i] += fv[i] * v[i] + fc[i] * np.sign(v[i])
    elif comp_kind == COMP_DAHL_EXACT or comp_kind == COMP_DAHL_EULER:
        for i in range(n):
            k0v = k0[i] * v[i]
            zh = x[i] - k0v
            z_hat[i] = zh
            v_last[i] = v[i]
            tau[i] += fv[i] * v[i] + sigma0[i] * zh
            psi = psi_per_speed[i] * abs(v[i])
            if comp_kind == COMP_DAHL_EXACT:
                neg_ah = -psi * dt
                if neg_ah < -_SERIES_LIMIT:
                    phi = dt * (math.expm1(neg_ah) / neg_ah)
                else:
                    phi = dt * (1.0 + 0.5 * neg_ah)
                b = k0[i] * u[i] + psi * k0v + v[i]
                x[i] = math.exp(neg_ah) * x[i] + phi * b
            else:
                x[i] = x[i] + dt * (k0[i] * u[i] - psi * (x[i] - k0v) + v[i])
    if task_kind == TASK_POSITION:
        return condition_1(Ja, work)
    return condition_1(J6, work)
