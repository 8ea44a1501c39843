"""A simulated run: samples, metrics, and a lossless ``.npz`` file format.

A :class:`Trajectory` checks its arrays when it is built (shapes consistent with ``t``,
numbers where numbers belong, finite where a run cannot produce anything else), so that
a file read by :meth:`Trajectory.load` and a run built by hand are held to the same
rules. Files are written atomically (a temporary name beside the target, then renamed:
:mod:`opfric._files`), and read defensively: sizes come from the zip directory and the
arrays' headers before anything is inflated.
"""

from __future__ import annotations

import json
import math
import os
import zipfile
import zlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._files import atomic_path
from .._validation import FloatArray
from ..exceptions import (
    GainError,
    InvalidInputError,
    NonFiniteError,
    ShapeError,
    TrajectoryFileError,
    WrongTypeError,
)
from ._checks import positive_number

FORMAT = "opfric.trajectory"
FORMAT_VERSION = 1
#: the largest a trajectory file may inflate to by default [bytes] (1 GiB: about 25
#: hours of a 2-joint arm sampled at 1 kHz); ``Trajectory.load(..., max_bytes=...)``
#: raises it for a file you trust
MAX_FILE_BYTES = 1 << 30
_ARRAYS = ("t", "q", "v", "tau", "y", "y_desired", "z", "z_hat", "saturated")
#: arrays that a run cannot fill with anything but finite numbers
_ALWAYS_FINITE = ("t", "q", "v", "y", "y_desired")
#: arrays whose last row may hold the non-finite value that stopped a run
_FINITE_UNLESS_STOPPED = ("tau", "z", "z_hat")


@dataclass(frozen=True)
class Metrics:
    """Summary numbers of a run (window = the trailing ``window`` seconds).

    The *motion* is the part of the run while the reference moves: from the first to the
    last time of the reference's points (``settings["reference"]["times"]``, as
    :func:`~opfric.simulate` records them), or for a run without them the samples from
    the last one before ``y_desired`` first changes to the last one where it changes. A
    constant target has no motion.

    Attributes:
        final_error: |y_d - y| at the last sample [m, rad] (norm over components).
        y_ss: mean output over the window, per component.
        rel_err: |y_d - y_ss| / |y_d| per component (a fraction; inf where y_d = 0).
        ripple: peak-to-peak output over the window, per component.
        settling_time: first time after which |y_d - y| stays below ``band`` [s]
            (``nan`` if the last sample is outside the band).
        peak_torque: largest |tau| per joint [N m].
        saturated_fraction: fraction of samples with any joint torque clipped.
        settled: the run ended inside the band and stayed there for the whole trailing
            window: every sample of the last ``window`` seconds (of the whole run if it
            is shorter) has |y_d - y| < ``band``, so a run that only reaches the band
            near its end has not settled.
        tracking_rms: the root mean square of |y_d(t) - y(t)| over the motion [m, rad]
            (norm over components); ``nan`` without a motion.
        tracking_max: the largest |y_d(t) - y(t)| over the motion; ``nan`` without one.
        joint_limit_time: the first sample time at which a joint was at or past one of its
            position limits [s] (``settings["joint_limits"]``, as
            :func:`~opfric.simulate` records them); ``nan`` if none was, or the run does
            not record its limits.
        joint_limit_joints: the joints that reached a limit, in joint order (empty if
            none did).
    """

    final_error: float
    y_ss: FloatArray
    rel_err: FloatArray
    ripple: FloatArray
    settling_time: float
    peak_torque: FloatArray
    saturated_fraction: float
    settled: bool
    tracking_rms: float = float("nan")
    tracking_max: float = float("nan")
    joint_limit_time: float = float("nan")
    joint_limit_joints: tuple[str, ...] = ()

    @property
    def joint_limit_hit(self) -> bool:
        """Whether a joint reached one of its position limits during the run."""
        return bool(self.joint_limit_joints)

    def as_dict(self) -> dict[str, Any]:
        """Plain data (lists and floats), for JSON."""
        return {
            k: (v.tolist() if isinstance(v, np.ndarray) else list(v) if isinstance(v, tuple) else v)
            for k, v in vars(self).items()
        }


def _numbers(name: str, value: Any, ndim: int) -> FloatArray:
    """``value`` as a float array of ``ndim`` dimensions (real numbers only)."""
    try:
        arr = np.asarray(value)
    except ValueError as exc:  # ragged nested lists
        raise ShapeError(name, (), f"a {ndim}-D array of numbers ({exc})") from None
    if arr.dtype.kind not in "biuf" or (arr.dtype.kind == "b" and name != "saturated"):
        raise WrongTypeError(name, value, f"{ndim}-D array of real numbers")
    if arr.ndim != ndim:
        raise ShapeError(name, arr.shape, "(N,)" if ndim == 1 else "(N, columns)")
    return np.asarray(arr, dtype=float)


@dataclass
class Trajectory:
    """The samples of a closed-loop run, one row per control sample.

    The constructor checks what it is given: every array has ``len(t)`` rows; ``t``
    increases; ``tau`` and ``saturated`` have one column per entry of ``v``, ``y_desired``
    as many as ``y``, and ``q`` at least as many as ``v``; ``t``, ``q``, ``v``, ``y`` and
    ``y_desired`` are finite, and ``tau``, ``z``, ``z_hat`` too except in the last sample
    of a run that did not complete (which keeps the value that stopped it).

    Attributes:
        t: sample times [s], shape (N,).
        q: true configurations, shape (N, nq).
        v: true joint velocities [rad/s], shape (N, nv).
        tau: applied torques (after clipping) [N m], shape (N, nv).
        y: true outputs h(q), shape (N, dim).
        y_desired: targets, shape (N, dim).
        z: the plant's friction state, shape (N, nz) (nz = 0 for static friction).
        z_hat: the controller's estimate of it, shape (N, nz_hat) (0 without observer).
        saturated: where torques were clipped, shape (N, nv), bool.
        settings: the run's settings (robot, controller, friction, sensor, ...), plain data.
        status: ``"complete"`` or why the run stopped early.

    Raises:
        InvalidInputError: an array of the wrong kind, shape or value (the message names
            it), settings that are not a mapping, a status that is not a string.
    """

    t: FloatArray
    q: FloatArray
    v: FloatArray
    tau: FloatArray
    y: FloatArray
    y_desired: FloatArray
    z: FloatArray
    z_hat: FloatArray
    saturated: np.ndarray
    settings: dict[str, Any] = field(default_factory=dict)
    status: str = "complete"

    def __post_init__(self) -> None:
        if not isinstance(self.status, str):
            raise WrongTypeError("status", self.status, "str ('complete' or why the run stopped)")
        if not isinstance(self.settings, Mapping):
            raise WrongTypeError("settings", self.settings, "dict of plain data")
        self.settings = dict(self.settings)
        self.t = _numbers("t", self.t, 1)
        n = self.t.shape[0]
        for name in _ARRAYS[1:]:
            arr = _numbers(name, getattr(self, name), 2)
            if arr.shape[0] != n:
                raise ShapeError(name, arr.shape, f"({n}, columns): one row per entry of t")
            setattr(self, name, arr)
        nv, dim = self.v.shape[1], self.y.shape[1]
        for name, like, columns in (
            ("tau", "v", nv),
            ("saturated", "v", nv),
            ("y_desired", "y", dim),
        ):
            shape = getattr(self, name).shape
            if shape[1] != columns:
                raise ShapeError(name, shape, f"({n}, {columns}), as many columns as {like}")
        if self.q.shape[1] < nv:
            raise ShapeError("q", self.q.shape, f"({n}, nq) with nq >= nv = {nv}")
        for name in _ALWAYS_FINITE:
            _finite(name, getattr(self, name), rows=n)
        rows = n if self.status == "complete" else n - 1
        for name in _FINITE_UNLESS_STOPPED:
            _finite(name, getattr(self, name), rows=rows)
        if n > 1 and not np.all(np.diff(self.t) > 0):
            k = int(np.flatnonzero(np.diff(self.t) <= 0)[0])
            raise InvalidInputError(
                f"t must increase: t[{k}] = {float(self.t[k])!r} >= "
                f"t[{k + 1}] = {float(self.t[k + 1])!r}"
            )
        if not np.all((self.saturated == 0) | (self.saturated == 1)):
            raise InvalidInputError("saturated must hold booleans (or 0 and 1)")
        self.saturated = self.saturated.astype(bool)
        angular = self.settings.get("angular", [])
        if not isinstance(angular, list | tuple) or not all(
            isinstance(i, int) and not isinstance(i, bool) and 0 <= i < dim for i in angular
        ):
            raise InvalidInputError(
                f"settings['angular'] must list output indices in 0..{dim - 1} "
                f"(the angular components of y); got {angular!r}"
            )

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def duration(self) -> float:
        """Time span of the samples [s]."""
        return float(self.t[-1] - self.t[0]) if len(self) else 0.0

    @property
    def error(self) -> FloatArray:
        """y_d - y per sample (angles wrapped to (-pi, pi] for the components in
        ``settings['angular']``), shape (N, dim)."""
        e = self.y_desired - self.y
        ang = list(self.settings.get("angular", []))
        if ang:
            e[:, ang] = (e[:, ang] + np.pi) % (2 * np.pi) - np.pi
        return e

    def metrics(self, *, window: float = 1.0, band: float = 1e-3) -> Metrics:
        """Summary numbers over the trailing ``window`` [s] (see :class:`Metrics`).

        Args:
            window: the trailing time span [s] of the steady-state numbers, > 0.
            band: the error norm [m, rad] under which the run counts as on target, > 0.

        Raises:
            GainError: ``window`` or ``band`` is not a positive, finite number.
        """
        window = positive_number("window", window)
        band = positive_number("band", band)
        if len(self) == 0:
            nan = np.full(self.y.shape[1], np.nan)
            peak = np.full(self.tau.shape[1], np.nan)
            return Metrics(np.nan, nan, nan, nan, np.nan, peak, 0.0, False)
        tail = self.t >= self.t[-1] - window
        y_tail = self.y[tail]
        y_ss = y_tail.mean(axis=0)
        y_d = self.y_desired[-1]
        with np.errstate(divide="ignore", invalid="ignore"):
            rel = np.abs(y_d - y_ss) / np.abs(y_d)
        err_norm = np.linalg.norm(self.error, axis=1)
        outside = np.flatnonzero(err_norm >= band)
        if outside.size == 0:
            settling = float(self.t[0])
        elif outside[-1] == len(self) - 1:
            settling = float("nan")
        else:
            settling = float(self.t[outside[-1] + 1])
        span = min(window, self.duration)  # a run shorter than the window: all of it
        settled = bool(np.isfinite(settling) and settling <= self.t[-1] - span + 1e-12)
        peak = np.abs(self.tau).max(axis=0)
        moving = self.motion()
        tracking = err_norm[moving]
        limit_time, limit_joints = self._joint_limits()
        return Metrics(
            final_error=float(err_norm[-1]),
            y_ss=y_ss,
            rel_err=rel,
            ripple=y_tail.max(axis=0) - y_tail.min(axis=0),
            settling_time=settling,
            peak_torque=peak,
            saturated_fraction=float(self.saturated.any(axis=1).mean()),
            settled=settled,
            tracking_rms=float(np.sqrt(np.mean(tracking**2))) if tracking.size else math.nan,
            tracking_max=float(tracking.max()) if tracking.size else math.nan,
            joint_limit_time=limit_time,
            joint_limit_joints=limit_joints,
        )

    def motion(self) -> np.ndarray:
        """Which samples are in the motion (see :class:`Metrics`), shape (N,), bool."""
        times = self.settings.get("reference", {})
        times = times.get("times") if isinstance(times, Mapping) else None
        if isinstance(times, list | tuple) and len(times) >= 2:
            try:
                start, end = float(times[0]), float(times[-1])
            except (TypeError, ValueError):
                start, end = math.nan, math.nan
            if math.isfinite(start) and math.isfinite(end):
                return np.asarray((self.t >= start - 1e-12) & (self.t <= end + 1e-12))
        mask = np.zeros(len(self), dtype=bool)
        changes = np.flatnonzero(np.any(np.diff(self.y_desired, axis=0) != 0, axis=1))
        if changes.size:
            mask[changes[0] : changes[-1] + 2] = True
        return mask

    def _joint_limits(self) -> tuple[float, tuple[str, ...]]:
        """When a joint first reached a limit, and which did (``settings["joint_limits"]``:
        ``names``, ``q_index``, ``lower``, ``upper`` of the bounded joints)."""
        limits = self.settings.get("joint_limits")
        if not isinstance(limits, Mapping) or not len(self):
            return math.nan, ()
        try:
            names = [str(n) for n in limits["names"]]
            index = np.asarray(limits["q_index"], dtype=int)
            lower = np.asarray(limits["lower"], dtype=float)
            upper = np.asarray(limits["upper"], dtype=float)
            angles = self.q[:, index]
        except (KeyError, TypeError, ValueError, IndexError):
            return math.nan, ()
        if not len(names) == index.size == lower.size == upper.size:
            return math.nan, ()
        at_limit = (angles <= lower) | (angles >= upper)  # (N, bounded joints)
        rows = np.flatnonzero(at_limit.any(axis=1))
        if not rows.size:
            return math.nan, ()
        hits = np.asarray(at_limit.any(axis=0)).tolist()
        joints = tuple(name for name, hit in zip(names, hits, strict=True) if hit)
        return float(self.t[rows[0]]), joints

    # --- files --------------------------------------------------------------------------

    def save(self, path: str | Path) -> Path:
        """Write to ``path`` (``.npz``), arrays and settings together; returns the path.

        The file is written under a temporary name beside ``path`` and renamed onto it,
        so ``path`` is either its old content or this complete trajectory, whatever
        happens during the write (a full disk, a Ctrl-C).

        Raises:
            InvalidInputError: the settings are not plain data (JSON).
            OutputPathError: ``path`` cannot be written (the message says why).
        """
        meta = {
            "format": FORMAT,
            "version": FORMAT_VERSION,
            "settings": self.settings,
            "status": self.status,
        }
        try:
            text = json.dumps(meta, allow_nan=True)
        except (TypeError, ValueError) as exc:
            raise InvalidInputError(
                f"the trajectory's settings must be plain data (JSON) to be saved: {exc}"
            ) from None
        arrays = {name: getattr(self, name) for name in _ARRAYS}
        with atomic_path(path, what="trajectory") as tmp, tmp.open("wb") as f:
            np.savez_compressed(f, meta=np.array(text), **arrays)
        return Path(path)

    @classmethod
    def load(cls, path: str | Path, *, max_bytes: int = MAX_FILE_BYTES) -> Trajectory:
        """Read a file written by :meth:`save`.

        Args:
            path: the ``.npz`` file.
            max_bytes: the most the file's arrays may inflate to [bytes] (default
                :data:`MAX_FILE_BYTES`, 1 GiB); the sizes are read from the zip directory
                and the array headers before anything is inflated.

        Raises:
            TrajectoryFileError: missing, corrupt, too large, or not an opfric trajectory;
                the message names the path and the defect.
            WrongTypeError: ``path`` is not a str or a path.
        """
        if not isinstance(path, str | os.PathLike):
            raise WrongTypeError("path", path, "file path (str or pathlib.Path)")
        if isinstance(max_bytes, bool) or not isinstance(max_bytes, int) or max_bytes <= 0:
            raise GainError("max_bytes", max_bytes, "a positive whole number of bytes")
        p = Path(path)
        if not p.is_file():
            raise TrajectoryFileError(str(p), "no such file")
        if not zipfile.is_zipfile(p):
            raise TrajectoryFileError(str(p), "not an .npz file (corrupt, or another format)")
        try:
            _check_sizes(p, max_bytes)
            with np.load(p, allow_pickle=False) as npz:
                files = set(npz.files)
                if "meta" not in files:
                    raise TrajectoryFileError(
                        str(p), f"not an opfric trajectory (arrays: {sorted(files)})"
                    )
                meta = _meta(p, npz["meta"])
                missing = [a for a in _ARRAYS if a not in files]
                if missing:
                    raise TrajectoryFileError(str(p), f"missing arrays {missing}")
                arrays = {a: np.array(npz[a]) for a in _ARRAYS}
        except TrajectoryFileError:
            raise
        except (
            OSError,
            ValueError,
            KeyError,
            EOFError,
            zipfile.BadZipFile,
            zlib.error,
            NotImplementedError,  # a compression method zipfile does not know
        ) as exc:
            raise TrajectoryFileError(
                str(p), f"corrupt file ({type(exc).__name__}: {exc})"
            ) from None
        try:
            return cls(**arrays, settings=meta["settings"], status=meta["status"])
        except InvalidInputError as exc:
            raise TrajectoryFileError(str(p), f"inconsistent contents: {exc}") from None


def _finite(name: str, arr: FloatArray, *, rows: int) -> None:
    head = arr[: max(rows, 0)]
    if not np.all(np.isfinite(head)):
        k = int(np.flatnonzero(~np.isfinite(head).all(axis=tuple(range(1, head.ndim))))[0])
        raise NonFiniteError(f"{name}[{k}]", arr[k].tolist())


def _check_sizes(path: Path, max_bytes: int) -> None:
    """Refuse a file whose members inflate past ``max_bytes``, or whose arrays declare
    more data than their members hold, before any array is read."""
    with zipfile.ZipFile(path) as zf:
        infos = zf.infolist()
        total = sum(info.file_size for info in infos)
        if total > max_bytes:
            raise TrajectoryFileError(
                str(path),
                f"its arrays inflate to {total:,} bytes, past the limit of {max_bytes:,} "
                "(pass Trajectory.load(..., max_bytes=...) to read a file you trust)",
            )
        for info in infos:
            with zf.open(info) as member:
                version = np.lib.format.read_magic(member)
                if version == (1, 0):
                    shape, _, dtype = np.lib.format.read_array_header_1_0(member)
                elif version == (2, 0):
                    shape, _, dtype = np.lib.format.read_array_header_2_0(member)
                else:
                    raise TrajectoryFileError(
                        str(path), f"array {info.filename!r} has .npy format {version}"
                    )
            if dtype.hasobject:
                raise TrajectoryFileError(str(path), f"array {info.filename!r} holds objects")
            declared = math.prod(shape) * dtype.itemsize
            if declared > info.file_size:
                raise TrajectoryFileError(
                    str(path),
                    f"corrupt file: array {info.filename!r} declares shape {shape} "
                    f"({declared:,} bytes) but holds {info.file_size:,} bytes",
                )


def _meta(path: Path, raw: np.ndarray) -> dict[str, Any]:
    """The file's ``meta`` entry, checked: format tag, version, settings, status."""
    if raw.ndim != 0 or raw.dtype.kind != "U":
        raise TrajectoryFileError(str(path), "its 'meta' entry is not a JSON string")
    meta = json.loads(str(raw))
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise TrajectoryFileError(str(path), "not an opfric trajectory (wrong format tag)")
    version = meta.get("version")
    if not isinstance(version, int) or isinstance(version, bool):
        raise TrajectoryFileError(
            str(path),
            f"its format version is {version!r} ({type(version).__name__}), not a whole "
            f"number: opfric writes the number {FORMAT_VERSION} (the file was edited, or "
            "written by another program)",
        )
    if version != FORMAT_VERSION:
        newer = "a newer opfric" if version > FORMAT_VERSION else "an older opfric"
        raise TrajectoryFileError(
            str(path),
            f"format version {version}, written by {newer}; this opfric reads version "
            f"{FORMAT_VERSION} only",
        )
    settings = meta.get("settings", {})
    if not isinstance(settings, dict):
        raise TrajectoryFileError(
            str(path), f"its settings are a {type(settings).__name__}, not a JSON object"
        )
    status = meta.get("status", "complete")
    if not isinstance(status, str):
        raise TrajectoryFileError(
            str(path), f"its status is a {type(status).__name__}, not a string"
        )
    return {"settings": settings, "status": status}
