"""Files the library writes: always to a temporary name beside the target, then renamed.

A target is therefore either its old content or the complete new one, never a truncated
file: a full disk, an exception in the writer or a second Ctrl-C during the write leaves
the old file in place (``os.replace`` is atomic on POSIX and Windows within one folder).
Every writer of opfric (trajectories, figures, HTML, JSON, TOML, CSV) goes through
:func:`atomic_path` or the two helpers built on it.

:func:`check_output_path` is the check a long run makes *before* it starts, so that a
run is not computed only to find that its result cannot be saved.
"""

from __future__ import annotations

import contextlib
import os
import secrets
import stat
import tempfile
from collections.abc import Iterator
from pathlib import Path

from .exceptions import OutputPathError, WrongTypeError

__all__ = ["atomic_path", "check_output_path", "write_bytes", "write_text"]


def check_output_path(path: str | Path, *, what: str = "output") -> Path:
    """Check that a file can be written at ``path`` (its folder is created if needed).

    Args:
        path: The file to be written later.
        what: What the file is, for the message (``"trajectory"``, ``"figure"``, ...).

    Returns:
        ``path`` as a :class:`~pathlib.Path`.

    Raises:
        WrongTypeError: ``path`` is not a str or a path.
        OutputPathError: the path is a folder or not a regular file (a device such as
            ``/dev/full``), its folder cannot be created, or a file cannot be created in it
            (read-only, no such device, ...).
    """
    if not isinstance(path, str | os.PathLike):
        raise WrongTypeError(f"the {what} path", path, "file path (str or pathlib.Path)")
    p = Path(path)
    if p.name in ("", ".", ".."):
        raise OutputPathError(str(path), f"the {what} path names no file")
    try:
        mode = p.stat().st_mode if p.exists() else None
    except OSError as exc:  # a name too long for the file system, a loop of links, ...
        raise OutputPathError(str(path), f"unusable path: {exc.strerror or exc}") from None
    if mode is not None and stat.S_ISDIR(mode):
        raise OutputPathError(str(path), f"the {what} path is a folder; give a file name")
    if mode is not None and not stat.S_ISREG(mode):
        # a device (/dev/full), a pipe or a socket: renaming onto it would replace it
        raise OutputPathError(
            str(path), f"it is not a regular file (a device or a pipe); give a file for the {what}"
        )
    folder = p.parent
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputPathError(
            str(path), f"cannot create its folder {str(folder)!r}: {exc}"
        ) from None
    if not folder.is_dir():
        raise OutputPathError(str(path), f"{str(folder)!r} is not a folder")
    try:
        fd, probe = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".probe", dir=folder)
    except OSError as exc:
        raise OutputPathError(
            str(path), f"cannot write in {str(folder)!r}: {exc.strerror or exc}"
        ) from None
    os.close(fd)
    with contextlib.suppress(OSError):
        os.unlink(probe)
    return p


@contextlib.contextmanager
def atomic_path(path: str | Path, *, what: str = "output") -> Iterator[Path]:
    """A temporary path beside ``path``, renamed onto it when the block ends cleanly.

    Write the file at the yielded path; if the block raises (or is interrupted), the
    temporary file is removed and ``path`` keeps its old content. The new file gets the
    permissions of the file it replaces, or those a plain ``open()`` would give it
    (``0o666`` less the umask), not the private ``0o600`` of a temporary file.

    Raises:
        OutputPathError: the folder cannot be written, or writing or renaming failed
            (``ENOSPC``, ``EIO``, ...); the message names the target.
    """
    target = check_output_path(path, what=what)
    tmp = _new_temporary(target)
    try:
        yield tmp
        _fsync(tmp)
        with contextlib.suppress(FileNotFoundError):
            os.chmod(tmp, stat.S_IMODE(os.stat(target).st_mode))  # keep the old file's mode
        os.replace(tmp, target)
    except OSError as exc:
        raise OutputPathError(
            str(target), f"writing the {what} failed: {exc.strerror or exc}"
        ) from None
    finally:
        with contextlib.suppress(OSError):
            tmp.unlink()


def _new_temporary(target: Path) -> Path:
    """An empty file beside ``target`` with a fresh name, created as ``open()`` would
    (mode ``0o666`` less the umask)."""
    for _ in range(100):
        tmp = target.with_name(f".{target.name}.{secrets.token_hex(4)}.tmp")
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        except FileExistsError:
            continue
        except OSError as exc:
            raise OutputPathError(
                str(target), f"cannot write in {str(target.parent)!r}: {exc.strerror or exc}"
            ) from None
        os.close(fd)
        return tmp
    raise OutputPathError(str(target), "no free temporary name beside it")  # pragma: no cover


def _fsync(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_bytes(path: str | Path, data: bytes, *, what: str = "output") -> Path:
    """Write ``data`` to ``path`` atomically (see :func:`atomic_path`); returns the path."""
    with atomic_path(path, what=what) as tmp:
        tmp.write_bytes(data)
    return Path(path)


def write_text(path: str | Path, text: str, *, what: str = "output") -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically (see :func:`atomic_path`)."""
    return write_bytes(path, text.encode("utf-8"), what=what)
