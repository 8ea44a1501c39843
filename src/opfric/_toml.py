"""A small TOML writer for the files opfric writes (friction files, gains files).

Python reads TOML (``tomllib``) but does not write it. The files opfric writes hold
tables of strings, numbers, booleans and (nested) lists of them, which this module
renders; reading them back with ``tomllib`` gives the same data (tested). Files are
written atomically (:func:`opfric._files.write_text`).
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ._files import write_text
from .exceptions import InvalidInputError

__all__ = ["dump_toml", "write_toml"]

_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def _key(key: str) -> str:
    if not isinstance(key, str) or not key:
        raise InvalidInputError(f"TOML keys are non-empty strings; got {key!r}")
    return key if _BARE_KEY.match(key) else _string(key)


def _string(s: str) -> str:
    escaped = s.replace("\\", "\\\\").replace('"', '\\"')
    escaped = escaped.replace("\n", "\\n").replace("\t", "\\t").replace("\r", "\\r")
    return f'"{escaped}"'


def _value(value: Any, where: str) -> str:
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, bool | np.bool_):
        return "true" if value else "false"
    if isinstance(value, int | np.integer):
        return str(int(value))
    if isinstance(value, float | np.floating):
        x = float(value)
        if math.isnan(x):
            return "nan"
        if math.isinf(x):
            return "inf" if x > 0 else "-inf"
        return repr(x)
    if isinstance(value, str):
        return _string(value)
    if isinstance(value, Sequence):
        return "[" + ", ".join(_value(v, where) for v in value) + "]"
    raise InvalidInputError(
        f"cannot write {where} = {value!r} ({type(value).__name__}) to TOML: "
        "strings, numbers, booleans and lists of them only"
    )


def dump_toml(data: Mapping[str, Any], *, header: str = "") -> str:
    """TOML text of ``data``: top-level values first, then one ``[table]`` per mapping.

    Args:
        data: Keys to values; a value that is a mapping becomes a table (nested mappings
            become dotted tables ``[a.b]``).
        header: Comment lines written at the top (each prefixed with ``#``).
    """
    lines = [f"# {line}".rstrip() for line in header.splitlines()]
    _table(data, [], lines)
    return "\n".join(lines).strip("\n") + "\n"


def _table(data: Mapping[str, Any], path: list[str], lines: list[str]) -> None:
    plain = [(k, v) for k, v in data.items() if not isinstance(v, Mapping)]
    tables = [(k, v) for k, v in data.items() if isinstance(v, Mapping)]
    if path and (plain or not tables):
        lines.append("")
        lines.append("[" + ".".join(_key(p) for p in path) + "]")
    for k, v in plain:
        lines.append(f"{_key(k)} = {_value(v, '.'.join([*path, k]))}")
    for k, v in tables:
        _table(v, [*path, k], lines)


def write_toml(
    path: str | Path, data: Mapping[str, Any], *, header: str = "", what: str = "TOML file"
) -> Path:
    """Write ``data`` as TOML to ``path``, atomically; returns the path."""
    return write_text(path, dump_toml(data, header=header), what=what)
