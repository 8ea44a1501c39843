"""A constant reference: the regulation target of the paper as a special case."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .._validation import as_vector
from .base import Reference


class Constant(Reference):
    """``y_d(t) = y`` at all times, with zero derivatives.

    Args:
        y: the target in the task's coordinates [m, rad], (dim,).
    """

    def __init__(self, y: ArrayLike) -> None:
        super().__init__(as_vector("y", y)[None, :], np.zeros(1))

    def __repr__(self) -> str:
        return f"Constant({np.round(self.points[0], 6).tolist()})"
