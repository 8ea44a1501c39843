"""Input checks shared by every module: shapes, finiteness, signs, gains."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .exceptions import GainError, NonFiniteError, ShapeError

FloatArray = NDArray[np.float64]


def as_vector(name: str, value: ArrayLike, size: int | None = None) -> FloatArray:
    """Return ``value`` as a finite 1-D float array, of length ``size`` if given."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ShapeError(name, (), f"a vector of numbers ({exc})") from None
    if arr.ndim != 1 or (size is not None and arr.shape[0] != size):
        expected = f"({size},)" if size is not None else "a 1-D vector"
        raise ShapeError(name, arr.shape, expected)
    if not np.all(np.isfinite(arr)):
        raise NonFiniteError(name, arr.tolist())
    return arr


def per_joint(name: str, value: ArrayLike, size: int | None = None) -> FloatArray:
    """A per-joint parameter: a scalar is broadcast to ``size``; a vector is checked."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = arr.reshape(1) if size is None else np.full(size, float(arr))
    return as_vector(name, arr, size)


def positive_per_joint(
    name: str, value: ArrayLike, size: int | None = None, *, allow_zero: bool = False
) -> FloatArray:
    """A per-joint parameter that must be > 0 (or >= 0 with ``allow_zero``)."""
    arr = per_joint(name, value, size)
    bad = arr < 0 if allow_zero else arr <= 0
    if np.any(bad):
        raise GainError(name, arr.tolist(), "non-negative" if allow_zero else "positive")
    return arr


def gain_matrix(name: str, value: Any, size: int) -> FloatArray:
    """A symmetric positive-definite ``(size, size)`` gain from a scalar, diagonal or matrix."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0 or arr.ndim == 1:
        diag = per_joint(name, arr, size)
        if np.any(diag <= 0):
            raise GainError(name, diag.tolist(), "positive definite (every diagonal entry > 0)")
        return np.diag(diag)
    if arr.shape != (size, size):
        raise ShapeError(
            name, arr.shape, f"a scalar, a ({size},) diagonal or a ({size}, {size}) matrix"
        )
    if not np.all(np.isfinite(arr)):
        raise NonFiniteError(name, arr.tolist())
    if not np.allclose(arr, arr.T, rtol=1e-12, atol=1e-12):
        raise GainError(name, arr.tolist(), "symmetric")
    eig_min = float(np.linalg.eigvalsh(arr).min())
    if eig_min <= 0:
        raise GainError(
            name, arr.tolist(), f"positive definite (smallest eigenvalue {eig_min:.3g})"
        )
    return arr.copy()


def positive_scalar(name: str, value: float) -> float:
    """A finite number > 0."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise GainError(name, value, "a positive number") from None
    if not np.isfinite(x) or x <= 0:
        raise GainError(name, value, "a positive number")
    return x
