"""Warnings attributed to the user's line, however deep inside opfric they are raised.

``warnings.warn(..., stacklevel=2)`` points at the direct caller, which is often another
module of opfric (a scenario calling :func:`~opfric.simulate`, the CLI calling a
scenario). :func:`warn` walks up the stack to the first frame outside this package and
gives the warning that frame's file and line, so that a filter by module and the
message's location both name the code the user wrote.
"""

from __future__ import annotations

import os
import sys
import warnings

__all__ = ["warn"]

_PACKAGE = os.path.dirname(os.path.realpath(__file__)) + os.sep


def _inside_package(filename: str) -> bool:
    return os.path.realpath(filename).startswith(_PACKAGE)


def warn(warning: Warning) -> None:
    """Issue ``warning`` at the first frame of the call stack outside opfric."""
    level = 2  # the caller of this function
    frame = sys._getframe(1)
    while frame.f_back is not None and _inside_package(frame.f_code.co_filename):
        frame = frame.f_back
        level += 1
    warnings.warn(warning, stacklevel=level)
