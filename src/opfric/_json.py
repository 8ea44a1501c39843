"""Strict JSON text for what opfric prints (``--json``).

Python's :func:`json.dumps` writes ``NaN`` and ``Infinity``, which are not JSON: other
parsers (``jq``, JavaScript's ``JSON.parse``) refuse them. opfric's plain data holds such
floats where a number does not exist (a bound on a redundant arm, a standard error the
fit could not give); :func:`json_text` writes them as ``null``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import Any

__all__ = ["json_text", "strict"]


def strict(data: Any) -> Any:
    """``data`` with every NaN or infinite float (also inside dicts, lists and tuples)
    replaced by ``None``."""
    if isinstance(data, float):
        return data if math.isfinite(data) else None
    if isinstance(data, Mapping):
        return {key: strict(value) for key, value in data.items()}
    if isinstance(data, list | tuple):
        return [strict(value) for value in data]
    return data


def json_text(data: Any) -> str:
    """``data`` as standard JSON (non-finite floats as ``null``: :func:`strict`)."""
    return json.dumps(strict(data), allow_nan=False)
