"""TOML for the files opfric writes and reads (friction files, gains files).

Python reads TOML (``tomllib``) but does not write it. The files opfric writes hold
tables of strings, numbers, booleans and (nested) lists of them, which this module
renders; reading them back with ``tomllib`` gives the same data (tested). Files are
written atomically (:func:`opfric._files.write_text`). :func:`read_toml` reads one back,
turning every way a file can be wrong (missing, a folder or a device, too large, not
UTF-8, not TOML, nested past the parser's depth) into one reason in words.
"""

from __future__ import annotations

import math
import os
import re
import tomllib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ._files import write_text
from .exceptions import InvalidInputError, WrongTypeError

__all__ = ["MAX_TOML_BYTES", "TomlReadError", "dump_toml", "read_toml", "write_toml"]

#: the largest TOML file opfric reads [bytes]: its files are a few kilobytes
MAX_TOML_BYTES = 16 << 20


class TomlReadError(Exception):
    """Why a TOML file could not be read (a caller raises its own error with ``reason``)."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


def read_toml(path: str | os.PathLike[str], *, name: str = "path") -> dict[str, Any]:
    """The document of the TOML file ``path``.

    Raises:
        WrongTypeError: ``path`` is not a ``str`` or ``os.PathLike``.
        TomlReadError: no such file, not a regular file, larger than
            :data:`MAX_TOML_BYTES`, unreadable, not UTF-8, not TOML, or nested deeper than
            the parser can follow.
    """
    if not isinstance(path, str | os.PathLike) or isinstance(os.fspath(path), bytes):
        raise WrongTypeError(name, path, "path of a TOML file (str or Path)")
    p = Path(path)
    try:
        if not p.exists():
            raise TomlReadError("no such file")
        if not p.is_file():
            raise TomlReadError("not a regular file (a folder or a device)")
        size = p.stat().st_size
        if size > MAX_TOML_BYTES:
            raise TomlReadError(f"{size} bytes; opfric's TOML files are at most {MAX_TOML_BYTES}")
        data = p.read_bytes()
    except OSError as exc:
        raise TomlReadError(f"cannot read it: {exc.strerror or exc}") from None
    try:
        return tomllib.loads(data.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise TomlReadError(f"not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    except tomllib.TOMLDecodeError as exc:
        raise TomlReadError(f"not a TOML file: {exc}") from None
    except RecursionError:
        raise TomlReadError("its arrays or tables are nested too deeply to read") from None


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
