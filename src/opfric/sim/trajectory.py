"""A simulated run: samples, metrics, and a lossless ``.npz`` file format."""

from __future__ import annotations

import json
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._validation import FloatArray
from ..exceptions import TrajectoryFileError

FORMAT = "opfric.trajectory"
FORMAT_VERSION = 1
_ARRAYS = ("t", "q", "v", "tau", "y", "y_desired", "z", "z_hat", "saturated")


@dataclass(frozen=True)
class Metrics:
    """Summary numbers of a run (window = the trailing ``window`` seconds).

    Attributes:
        final_error: |y_d - y| at the last sample [m, rad] (norm over components).
        y_ss: mean output over the window, per component.
        rel_err: |y_d - y_ss| / |y_d| per component (a fraction; inf where y_d = 0).
        ripple: peak-to-peak output over the window, per component.
        settling_time: first time after which |y_d - y| stays below ``band`` [s]
            (``nan`` if it never settles).
        peak_torque: largest |tau| per joint [N m].
        saturated_fraction: fraction of samples with any joint torque clipped.
    """

    final_error: float
    y_ss: FloatArray
    rel_err: FloatArray
    ripple: FloatArray
    settling_time: float
    peak_torque: FloatArray
    saturated_fraction: float

    def as_dict(self) -> dict[str, Any]:
        """Plain data (lists and floats), for JSON."""
        return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in vars(self).items()}


@dataclass
class Trajectory:
    """The samples of a closed-loop run, one row per control sample.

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
        """Summary numbers over the trailing ``window`` [s] (see :class:`Metrics`)."""
        if len(self) == 0:
            nan = np.full(self.y.shape[1], np.nan)
            return Metrics(np.nan, nan, nan, nan, np.nan, np.full(self.tau.shape[1], np.nan), 0.0)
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
        return Metrics(
            final_error=float(err_norm[-1]),
            y_ss=y_ss,
            rel_err=rel,
            ripple=y_tail.max(axis=0) - y_tail.min(axis=0),
            settling_time=settling,
            peak_torque=np.abs(self.tau).max(axis=0),
            saturated_fraction=float(self.saturated.any(axis=1).mean()),
        )

    # --- files --------------------------------------------------------------------------

    def save(self, path: str | Path) -> Path:
        """Write to ``path`` (``.npz``), arrays and settings together; returns the path."""
        p = Path(path)
        p.parent.mkdir(parents=True, exist_ok=True)
        meta = {
            "format": FORMAT,
            "version": FORMAT_VERSION,
            "settings": self.settings,
            "status": self.status,
        }
        arrays = {name: getattr(self, name) for name in _ARRAYS}
        with p.open("wb") as f:
            np.savez_compressed(f, meta=np.array(json.dumps(meta)), **arrays)
        return p

    @classmethod
    def load(cls, path: str | Path) -> Trajectory:
        """Read a file written by :meth:`save`.

        Raises:
            TrajectoryFileError: missing, corrupt, or not an opfric trajectory.
        """
        p = Path(path)
        if not p.is_file():
            raise TrajectoryFileError(str(p), "no such file")
        if not zipfile.is_zipfile(p):
            raise TrajectoryFileError(str(p), "not an .npz file (corrupt, or another format)")
        try:
            with np.load(p, allow_pickle=False) as npz:
                files = set(npz.files)
                if "meta" not in files:
                    raise TrajectoryFileError(
                        str(p), f"not an opfric trajectory (arrays: {sorted(files)})"
                    )
                meta = json.loads(str(npz["meta"]))
                if not isinstance(meta, dict) or meta.get("format") != FORMAT:
                    raise TrajectoryFileError(str(p), "not an opfric trajectory (wrong format tag)")
                if meta.get("version") != FORMAT_VERSION:
                    raise TrajectoryFileError(
                        str(p),
                        f"format version {meta.get('version')}; this opfric reads {FORMAT_VERSION}",
                    )
                missing = [a for a in _ARRAYS if a not in files]
                if missing:
                    raise TrajectoryFileError(str(p), f"missing arrays {missing}")
                arrays = {a: np.array(npz[a]) for a in _ARRAYS}
        except TrajectoryFileError:
            raise
        except (OSError, ValueError, zipfile.BadZipFile, json.JSONDecodeError, EOFError) as exc:
            raise TrajectoryFileError(
                str(p), f"corrupt file ({type(exc).__name__}: {exc})"
            ) from None
        n = arrays["t"].shape[0]
        bad = [a for a in _ARRAYS if arrays[a].shape[:1] != (n,)]
        if bad:
            raise TrajectoryFileError(str(p), f"arrays {bad} do not have {n} rows like t")
        return cls(
            **arrays, settings=dict(meta.get("settings", {})), status=str(meta.get("status"))
        )
