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
def _lu_factor(A: np.ndarray, lu: np.ndarray, piv: np.ndarray) -> None:  # pragma: no cover
    """LU factorisation with partial pivoting of A into lu (row swaps in piv)."""
    n = A.shape[0]
    for i in range(n):
        for j in range(n):
            lu[i, j] = A[i, j]
    for k in range(n):
        p = k
        big = abs(lu[k, k])
        for i in range(k + 1, n):
            if abs(lu[i, k]) > big:
                big = abs(lu[i, k])
                p = i
        piv[k] = p
        if p != k:
            for j in range(n):
                t = lu[k, j]
                lu[k, j] = lu[p, j]
                lu[p, j] = t
        d = lu[k, k]
        if d != 0.0:
            for i in range(k + 1, n):
                lu[i, k] /= d
                f = lu[i, k]
                if f != 0.0:
                    for j in range(k + 1, n):
                        lu[i, j] -= f * lu[k, j]


@njit(cache=True)
def _lu_solve(
    lu: np.ndarray, piv: np.ndarray, b: np.ndarray, x: np.ndarray
) -> None:  # pragma: no cover
    """x = A^-1 b from the factors of :func:`_lu_factor` (b and x may be the same array)."""
    n = lu.shape[0]
    for i in range(n):
        x[i] = b[i]
    for k in range(n):
        p = piv[k]
        if p != k:
            t = x[k]
            x[k] = x[p]
            x[p] = t
    for i in range(n):
        s = x[i]
        for j in range(i):
            s -= lu[i, j] * x[j]
        x[i] = s
    for i in range(n - 1, -1, -1):
        s = x[i]
        for j in range(i + 1, n):
            s -= lu[i, j] * x[j]
        x[i] = s / lu[i, i]


@njit(cache=True)
def _condition_1(
    A: np.ndarray, lu: np.ndarray, piv: np.ndarray, col: np.ndarray
) -> float:  # pragma: no cover
    """||A||_1 ||A^-1||_1 from the factors of A (inf if A is singular)."""
    n = A.shape[0]
    norm_a = 0.0
    for j in range(n):
        s = 0.0
        for i in range(n):
            s += abs(A[i, j])
        norm_a = max(norm_a, s)
    for k in range(n):
        if lu[k, k] == 0.0:
            return math.inf
    norm_inv = 0.0
    for j in range(n):
        for i in range(n):
            col[i] = 0.0
        col[j] = 1.0
        _lu_solve(lu, piv, col, col)
        s = 0.0
        for i in range(n):
            s += abs(col[i])
        if not math.isfinite(s):
            return math.inf
        norm_inv = max(norm_inv, s)
    return norm_a * norm_inv


def pack_parameters(
    y_d: np.ndarray,
    kp: np.ndarray,
    kv: np.ndarray,
    fv: np.ndarray,
    fc: np.ndarray,
    sigma0: np.ndarray,
    k0: np.ndarray,
    psi_per_speed: np.ndarray,
    dt: float,
) -> np.ndarray:
    """The constant inputs of :func:`step_kernel` as one flat array (unused ones zero)."""
    n = y_d.shape[0]

    def vec(a: np.ndarray) -> np.ndarray:
        return a if a.shape == (n,) else np.zeros(n)

    parts = [
        y_d,
        kp.ravel(),
        kv.ravel(),
        vec(fv),
        vec(fc),
        vec(sigma0),
        vec(k0),
        vec(psi_per_speed),
    ]
    return np.ascontiguousarray(np.concatenate([*parts, [dt]]), dtype=np.float64)


@njit(cache=True)
def step_kernel(  # pragma: no cover - compiled; checked against the NumPy path
    task_kind: int,
    comp_kind: int,
    rows: np.ndarray,
    position: np.ndarray,
    rotation: np.ndarray,
    J6: np.ndarray,
    dJ6: np.ndarray,
    M: np.ndarray,
    nle: np.ndarray,
    v: np.ndarray,
    params: np.ndarray,
    state: np.ndarray,
    out: np.ndarray,
    mats: np.ndarray,
    piv: np.ndarray,
) -> float:
    """One sample of (7)-(9).

    Args:
        task_kind: TASK_POSITION or TASK_POSE_RPY.
        comp_kind: one of the COMP_* constants of :mod:`opfric.control.compensation`.
        rows: the world axes of a position task.
        position: tip position [m], (3,).
        rotation: tip rotation, (3, 3).
        J6: frame Jacobian (LOCAL_WORLD_ALIGNED), (6, n).
        dJ6: its time variation, (6, n).
        M: mass matrix, (n, n).
        nle: C(q, v) v + g(q), (n,).
        v: measured joint velocity.
        params: :func:`pack_parameters`.
        state: (2, n), the observer's x and v_last, updated in place.
        out: (8, n) outputs and scratch: tau, u, y, err, z_hat, then scratch rows.
        mats: (3, n, n): the analytical Jacobian, then two LU work matrices.
        piv: (n,) int64 pivots.

    Returns:
        The 1-norm condition number of the geometric Jacobian rows the task uses
        (``Ja`` for a position task, the 6 x 6 frame Jacobian for a pose task).
    """
    n = v.shape[0]
    nn = n * n
    y_d = params[:n]
    kp = params[n : n + nn]
    kv = params[n + nn : n + 2 * nn]
    base = n + 2 * nn
    fv = params[base : base + n]
    fc = params[base + n : base + 2 * n]
    sigma0 = params[base + 2 * n : base + 3 * n]
    k0 = params[base + 3 * n : base + 4 * n]
    psi_per_speed = params[base + 4 * n : base + 5 * n]
    dt = params[base + 5 * n]
    x = state[0]
    v_last = state[1]
    tau, u, y, err, z_hat, jdv, rhs, jv = (
        out[0],
        out[1],
        out[2],
        out[3],
        out[4],
        out[5],
        out[6],
        out[7],
    )
    Ja, lu, lu2 = mats[0], mats[1], mats[2]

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
        m = math.sqrt(rotation[2, 2] * rotation[2, 2] + rotation[2, 1] * rotation[2, 1])
        p = math.atan2(-rotation[2, 0], m)
        if abs(abs(p) - 0.5 * math.pi) < _GIMBAL_BAND:  # as pinocchio.rpy.matrixToRpy
            roll = 0.0
            yaw = math.atan2(-rotation[0, 1], rotation[1, 1])
        else:
            yaw = math.atan2(rotation[1, 0], rotation[0, 0])
            roll = math.atan2(rotation[2, 1], rotation[2, 2])
        y[0], y[1], y[2] = position[0], position[1], position[2]
        y[3], y[4], y[5] = roll, p, yaw
        cp, sp = math.cos(p), math.sin(p)
        cy, sy = math.cos(yaw), math.sin(yaw)
        # E^-1 (closed form), rows e0, e1, e2
        e00, e01 = cy / cp, sy / cp
        e10, e11 = -sy, cy
        e20, e21 = cy * sp / cp, sy * sp / cp
        w0 = w1 = w2 = 0.0  # omega = J_w v
        d0 = d1 = d2 = 0.0  # dJ_w v
        for j in range(n):
            vj = v[j]
            w0 += J6[3, j] * vj
            w1 += J6[4, j] * vj
            w2 += J6[5, j] * vj
            d0 += dJ6[3, j] * vj
            d1 += dJ6[4, j] * vj
            d2 += dJ6[5, j] * vj
        for i in range(3):
            s = 0.0
            for j in range(n):
                Ja[i, j] = J6[i, j]
                s += dJ6[i, j] * v[j]
            jdv[i] = s
        for j in range(n):
            a, b, c = J6[3, j], J6[4, j], J6[5, j]
            Ja[3, j] = e00 * a + e01 * b
            Ja[4, j] = e10 * a + e11 * b
            Ja[5, j] = e20 * a + e21 * b + c
        dp = e10 * w0 + e11 * w1  # d(pitch)/dt
        dy = e20 * w0 + e21 * w1 + w2  # d(yaw)/dt
        dr = e00 * w0 + e01 * w1  # d(roll)/dt
        # dE/dt times d(rpy)/dt
        g0 = (-sy * cp * dy - cy * sp * dp) * dr - cy * dy * dp
        g1 = (cy * cp * dy - sy * sp * dp) * dr - sy * dy * dp
        g2 = -cp * dp * dr
        h0, h1, h2 = d0 - g0, d1 - g1, d2 - g2
        jdv[3] = e00 * h0 + e01 * h1
        jdv[4] = e10 * h0 + e11 * h1
        jdv[5] = e20 * h0 + e21 * h1 + h2
    # pose error, angles wrapped to (-pi, pi]
    for i in range(n):
        e = y_d[i] - y[i]
        if task_kind == TASK_POSE_RPY and i >= 3:
            e = e - 2.0 * math.pi * np.rint(e / (2.0 * math.pi))
        err[i] = e
    # rhs = Kp e - Kv J v - Jdot v ;  u = J^-1 rhs
    for i in range(n):
        s = 0.0
        for j in range(n):
            s += Ja[i, j] * v[j]
        jv[i] = s
    for i in range(n):
        s = -jdv[i]
        for j in range(n):
            s += kp[i * n + j] * err[j] - kv[i * n + j] * jv[j]
        rhs[i] = s
    _lu_factor(Ja, lu, piv)
    _lu_solve(lu, piv, rhs, u)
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
        return _condition_1(Ja, lu, piv, jv)
    _lu_factor(J6, lu2, piv)
    return _condition_1(J6, lu2, piv, jv)
