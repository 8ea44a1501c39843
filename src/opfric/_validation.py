"""Input checks shared by every module: numbers, shapes, finiteness, signs, gains.

Every check turns anything that is not real numbers (strings, ``None``, booleans, complex
numbers, ragged nestings, integers too large for a float, arbitrary objects) into an
:class:`~opfric.exceptions.OpfricError` naming the argument, never a NumPy or Python
exception. The checks run at the boundary (constructors, loaders, ``simulate``), never in
a real-time step.
"""

from __future__ import annotations

import numbers
import warnings
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .exceptions import GainError, NonFiniteError, ShapeError, WrongTypeError

FloatArray = NDArray[np.float64]

# not numbers, although NumPy would convert some of them ("1.5", True) without a word
_NOT_NUMBERS = (str, bytes, bool, np.bool_, dict, set, frozenset)


def real_array(name: str, value: Any, expected: str) -> FloatArray:
    """``value`` as a float array of any shape, if it holds real numbers only.

    Args:
        name: The argument's name, for the message.
        value: A number, a (nested) sequence of numbers or an array.
        expected: What would work, for the message (``"a vector of numbers"``).

    Raises:
        WrongTypeError: ``None``, a string, a boolean, a complex number, or an object that
            is not a number (also inside a sequence).
        ShapeError: A ragged nesting (rows of different lengths).
        NonFiniteError: An integer too large for a float (its float would be infinite).
    """
    if value is None or isinstance(value, _NOT_NUMBERS):
        raise WrongTypeError(name, value, expected)
    try:
        with warnings.catch_warnings():  # older NumPy warns before making an object array
            warnings.simplefilter("ignore")
            arr = np.asarray(value)
    except (ValueError, TypeError, OverflowError):  # NumPy >= 1.24 refuses ragged nestings
        raise ShapeError(name, (), expected, got="a ragged nesting") from None
    kind = arr.dtype.kind
    if kind in "iuf":
        return np.asarray(arr, dtype=np.float64)
    if kind == "O":
        elements = arr.ravel().tolist()
        if any(e is None or isinstance(e, _NOT_NUMBERS) for e in elements):
            raise WrongTypeError(name, value, expected)
        if any(isinstance(e, list | tuple | np.ndarray) for e in elements):
            raise ShapeError(name, (), expected, got="a ragged nesting")
        if not all(isinstance(e, numbers.Real) for e in elements):
            raise WrongTypeError(name, value, expected)
        try:
            return np.asarray(arr, dtype=np.float64)
        except OverflowError:  # a Python integer beyond the float range
            raise NonFiniteError(name, value) from None
    raise WrongTypeError(name, value, expected)  # booleans, complex, strings, dates


def as_vector(name: str, value: ArrayLike, size: int | None = None) -> FloatArray:
    """Return ``value`` as a finite 1-D float array, of length ``size`` if given."""
    expected = f"({size},)" if size is not None else "a 1-D vector"
    numbers = f"a vector of {size} numbers" if size is not None else "a 1-D vector of numbers"
    arr = real_array(name, value, numbers)
    if arr.ndim != 1 or (size is not None and arr.shape[0] != size):
        raise ShapeError(name, arr.shape, expected)
    if not np.all(np.isfinite(arr)):
        raise NonFiniteError(name, arr.tolist())
    return arr


def per_joint(name: str, value: ArrayLike, size: int | None = None) -> FloatArray:
    """A per-joint parameter: a scalar is broadcast to ``size``; a vector is checked."""
    arr = real_array(name, value, "a number or a vector of numbers")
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
    forms = f"a scalar, a ({size},) diagonal or a ({size}, {size}) matrix"
    arr = real_array(name, value, f"{forms} of numbers")
    if arr.ndim == 0 or arr.ndim == 1:
        diag = per_joint(name, arr, size)
        if np.any(diag <= 0):
            raise GainError(name, diag.tolist(), "positive definite (every diagonal entry > 0)")
        return np.diag(diag)
    if arr.shape != (size, size):
        raise ShapeError(name, arr.shape, forms)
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


def _scalar(name: str, value: Any, requirement: str) -> float:
    """``value`` as one real number (maybe NaN or infinite); else a :class:`GainError`
    naming ``requirement`` (a string, a boolean, an array, ...).

    Raises:
        GainError: not a real number, or an array.
        NonFiniteError: an integer past float's range.
    """
    if value is None or isinstance(value, _NOT_NUMBERS):
        raise GainError(name, value, requirement)
    try:
        arr = real_array(name, value, requirement)
    except (WrongTypeError, ShapeError):
        raise GainError(name, value, requirement) from None
    if arr.ndim != 0:
        raise GainError(name, value, f"{requirement}, not an array")
    return float(arr)


def positive_scalar(name: str, value: Any, *, allow_zero: bool = False) -> float:
    """A finite number > 0 (or >= 0 with ``allow_zero``): not a string, boolean or sequence."""
    requirement = "a non-negative number" if allow_zero else "a positive number"
    try:
        x = _scalar(name, value, requirement)
    except NonFiniteError:
        raise GainError(name, value, f"{requirement} (finite)") from None
    if not np.isfinite(x) or x < 0 or (x == 0 and not allow_zero):
        raise GainError(name, value, requirement)
    return x


def finite_scalar(name: str, value: Any, expected: str = "a finite number") -> float:
    """A finite real number of any sign (a time, an offset): not a string, boolean or
    sequence.

    Raises:
        GainError: not a real number, or an array.
        NonFiniteError: NaN or an infinity.
    """
    x = _scalar(name, value, expected)
    if not np.isfinite(x):
        raise NonFiniteError(name, value)
    return x


def integer(name: str, value: Any, *, minimum: int, maximum: int | None = None) -> int:
    """An integer (``int`` or a NumPy integer, not a boolean) in ``[minimum, maximum]``."""
    bounds = f">= {minimum}" if maximum is None else f"in [{minimum}, {maximum}]"
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | np.integer):
        raise GainError(name, value, f"an integer {bounds}")
    n = int(value)
    if n < minimum or (maximum is not None and n > maximum):
        raise GainError(name, value, f"an integer {bounds}")
    return n
