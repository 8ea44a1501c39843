"""The robot: one Pinocchio model and data, loading, and the dynamics terms of (1).

A :class:`Robot` owns the ``pin.Model`` and its ``pin.Data``. Everything a control step
needs (mass matrix, Coriolis + gravity, frame placement, frame Jacobian and its time
variation) comes from one call, :meth:`Robot.compute_terms`, and tasks and controllers read
the returned :class:`DynamicsTerms` instead of running their own Pinocchio passes.
"""

from __future__ import annotations

import tomllib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ._validation import FloatArray, as_vector
from .exceptions import (
    FrameNotFoundError,
    JointNotFoundError,
    NonFiniteError,
    RobotNotFoundError,
    ShapeError,
    UnsupportedJointError,
    URDFError,
)

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
# the hot path's Pinocchio functions, looked up once
_jacobians_time_variation = pin.computeJointJacobiansTimeVariation
_crba = pin.crba
_nonlinear_effects = pin.nonLinearEffects
_update_frame_placement = pin.updateFramePlacement
_frame_jacobian = pin.getFrameJacobian
_frame_jacobian_time_variation = pin.getFrameJacobianTimeVariation


@dataclass(frozen=True)
class FrameTerms:
    """Kinematics of the tip frame at one ``(q, v)``, in the world-aligned frame.

    Attributes:
        position: tip position in the world frame [m], shape (3,).
        rotation: rotation from tip frame to world frame, shape (3, 3).
        jacobian: geometric Jacobian, rows (linear [m/rad], angular [1]) expressed in the
            world-aligned tip frame (Pinocchio's ``LOCAL_WORLD_ALIGNED``), shape (6, nv).
        jacobian_dot: its time derivative dJ/dt along ``v``, shape (6, nv); ``None`` when no
            velocity was given.
        velocity: the joint velocity ``v`` the terms were computed at, or ``None``.
    """

    position: FloatArray
    rotation: FloatArray
    jacobian: FloatArray
    jacobian_dot: FloatArray | None
    velocity: FloatArray | None


@dataclass(frozen=True)
class DynamicsTerms(FrameTerms):
    """Everything one control step needs, from one Pinocchio pass.

    Attributes:
        mass_matrix: M(q) of (1) [kg m^2], shape (nv, nv).
        nonlinear: C(q, v) v + g(q) of (1) [N m], shape (nv,).
        gravity: g(q) of (1) [N m], shape (nv,), when asked for (else ``None``).
    """

    mass_matrix: FloatArray
    nonlinear: FloatArray
    gravity: FloatArray | None = None


def bundled_robots_dir() -> Path:
    """The folder of bundled robot descriptions (inside the installed package, or the repo)."""
    packaged = Path(str(resources.files("opfric"))) / "robots"
    if packaged.is_dir():
        return packaged
    return Path(__file__).resolve().parents[2] / "robots"


def bundled_robot_names() -> list[str]:
    """Names of the robots shipped with opfric (folders of ``robots/`` with a data file)."""
    root = bundled_robots_dir()
    if not root.is_dir():
        return []
    return sorted(p.parent.name for p in root.glob("*/*.toml") if p.stem == p.parent.name)


def example_robot_data_names() -> list[str]:
    """Names that example-robot-data can load, or ``[]`` if it is not installed."""
    try:
        from example_robot_data.robots_loader import ROBOTS
    except ImportError:
        return []
    return sorted(ROBOTS)


def bundled_robot_data(name: str) -> dict[str, Any]:
    """The data file (``robots/NAME/NAME.toml``) of a bundled robot, as a dict."""
    path = bundled_robots_dir() / name / f"{name}.toml"
    if not path.is_file():
        raise RobotNotFoundError(name, bundled_robot_names(), example_robot_data_names())
    with path.open("rb") as f:
        return tomllib.load(f)


def _example_robot_data_urdf(name: str) -> tuple[Path, list[str]]:
    from example_robot_data.robots_loader import ROBOTS
    from example_robot_data.utils import getModelPath

    loader = ROBOTS[name]
    if not loader.urdf_filename:
        raise URDFError(name, "this example-robot-data entry has no URDF (only SDF)")
    subpath = str(Path(loader.path) / loader.urdf_subpath / loader.urdf_filename)
    model_dir = Path(getModelPath(subpath))
    return model_dir / subpath, [str(model_dir.parent.parent), str(model_dir)]


def _default_package_dirs(urdf: Path) -> list[str]:
    # `package://pkg/...` is resolved against the folders above the URDF (pkg is one of them)
    return [str(p) for p in list(urdf.resolve().parents)[:6]]


def load_robot(
    name_or_path: str | Path,
    *,
    tip: str | None = None,
    locked_joints: Iterable[str] | Mapping[str, float] = (),
    package_dirs: Sequence[str | Path] = (),
) -> Robot:
    """Load a robot arm.

    Args:
        name_or_path: a bundled name (``"pelican"``), an example-robot-data name
            (``"ur5"``, ``"ur10"``, ...; read from the installed package, no network), or the
            path of a URDF file.
        tip: name of the end-effector frame; defaults to the bundled data file's ``tip``,
            else the model's last frame.
        locked_joints: joints removed from the model (grippers, ...): names (locked at the
            neutral position) or a mapping name -> position [rad or m].
        package_dirs: extra folders against which ``package://`` mesh paths are resolved.

    Returns:
        The :class:`Robot`.

    Raises:
        RobotNotFoundError: the name is not bundled, not in example-robot-data, not a file.
        URDFError: the file is missing or malformed.
        FrameNotFoundError, JointNotFoundError: ``tip`` or a locked joint is not in the model.
    """
    name = str(name_or_path)
    dirs = [str(p) for p in package_dirs]
    data: dict[str, Any] = {}
    if name in bundled_robot_names():
        data = bundled_robot_data(name)
        urdf = bundled_robots_dir() / name / data["robot"]["urdf"]
        dirs += [str(urdf.parent)]
        tip = tip or data["robot"].get("tip")
    elif Path(name).suffix.lower() in {".urdf", ".xml"} or Path(name).is_file():
        urdf = Path(name)
        if not urdf.is_file():
            raise URDFError(name, "no such file")
        dirs += _default_package_dirs(urdf)
    elif name in example_robot_data_names():
        urdf, erd_dirs = _example_robot_data_urdf(name)
        dirs += erd_dirs
    else:
        raise RobotNotFoundError(name, bundled_robot_names(), example_robot_data_names())
    return Robot.from_urdf(
        urdf, tip=tip, locked_joints=locked_joints, package_dirs=dirs, name=name, data=data
    )


class Robot:
    """A fixed-base arm: a Pinocchio model and data, its tip frame, and its dynamics terms.

    Build one with :func:`load_robot`. ``q`` is Pinocchio's configuration vector (``nq``
    entries; a continuous joint takes two, cos and sin) and ``v`` has ``nv`` entries.
    """

    def __init__(
        self,
        model: pin.Model,
        *,
        tip: str | None = None,
        name: str = "robot",
        urdf_path: Path | None = None,
        package_dirs: Sequence[str] = (),
        data: Mapping[str, Any] | None = None,
        locked_joints: Mapping[str, float | None] | None = None,
    ) -> None:
        bad = [
            (model.names[i], model.joints[i].shortname())
            for i in range(1, model.njoints)
            if model.joints[i].nv != 1
        ]
        if bad:
            raise UnsupportedJointError(bad)
        self.name = name
        self.model: pin.Model = model
        self.data: pin.Data = model.createData()
        self.urdf_path = urdf_path
        self.package_dirs = list(package_dirs)
        self.info: dict[str, Any] = dict(data or {})
        self.locked_joints: dict[str, float | None] = dict(locked_joints or {})
        frames = [f.name for f in model.frames]
        self.tip: str = tip if tip is not None else frames[-1]
        self.tip_id = self.frame_id(self.tip)
        self._continuous = [
            model.joints[i].idx_q for i in range(1, model.njoints) if model.joints[i].nq == 2
        ]

    @classmethod
    def from_urdf(
        cls,
        urdf: str | Path,
        *,
        tip: str | None = None,
        locked_joints: Iterable[str] | Mapping[str, float] = (),
        package_dirs: Sequence[str] = (),
        name: str | None = None,
        data: Mapping[str, Any] | None = None,
    ) -> Robot:
        """Build from a URDF file, removing ``locked_joints`` (see :func:`load_robot`)."""
        path = Path(urdf)
        if not path.is_file():
            raise URDFError(str(urdf), "no such file")
        try:
            model = pin.buildModelFromUrdf(str(path))
        except Exception as exc:  # Pinocchio raises ValueError or RuntimeError
            raise URDFError(str(urdf), f"{type(exc).__name__}: {exc}") from None
        if model.njoints <= 1:
            raise URDFError(str(urdf), "the model has no joints")
        locks: dict[str, float | None] = (
            dict(locked_joints)
            if isinstance(locked_joints, Mapping)
            else dict.fromkeys(locked_joints)
        )
        if locks:
            model = _lock_joints(model, locks)
        return cls(
            model,
            tip=tip,
            name=name or path.stem,
            urdf_path=path,
            package_dirs=package_dirs,
            data=data,
            locked_joints=locks,
        )

    # --- description ----------------------------------------------------------------

    @property
    def nq(self) -> int:
        """Size of the configuration vector ``q``."""
        return int(self.model.nq)

    @property
    def nv(self) -> int:
        """Number of joint velocities (degrees of freedom)."""
        return int(self.model.nv)

    @property
    def joint_names(self) -> list[str]:
        """Names of the joints, in the order of ``v``."""
        return [str(n) for n in list(self.model.names)[1:]]

    @property
    def frame_names(self) -> list[str]:
        """Names of every frame of the model."""
        return [str(f.name) for f in self.model.frames]

    @property
    def effort_limit(self) -> FloatArray:
        """Joint torque limits [N m] (or force [N] for prismatic joints), shape (nv,)."""
        return np.array(self.model.effortLimit, dtype=float)

    @property
    def velocity_limit(self) -> FloatArray:
        """Joint speed limits [rad/s] (or [m/s]), shape (nv,)."""
        return np.array(self.model.velocityLimit, dtype=float)

    @property
    def position_limits(self) -> tuple[FloatArray, FloatArray]:
        """Lower and upper limits on ``q``, shape (nq,) each (as in Pinocchio)."""
        return (
            np.array(self.model.lowerPositionLimit, dtype=float),
            np.array(self.model.upperPositionLimit, dtype=float),
        )

    def frame_id(self, frame: str) -> int:
        """Index of a frame; :class:`FrameNotFoundError` lists the frames if absent."""
        if not self.model.existFrame(frame):
            raise FrameNotFoundError(frame, self.frame_names)
        return int(self.model.getFrameId(frame))

    def neutral(self) -> FloatArray:
        """Pinocchio's neutral configuration (all joint angles zero)."""
        return np.array(pin.neutral(self.model), dtype=float)

    def random_configuration(self, rng: np.random.Generator, *, margin: float = 0.0) -> FloatArray:
        """A configuration drawn uniformly in the joint limits shrunk by ``margin`` [rad].

        Unbounded or continuous joints are drawn in ``[-pi, pi]``.
        """
        lower, upper = self.position_limits
        angles = np.empty(self.nv)
        for i in range(1, self.model.njoints):
            joint = self.model.joints[i]
            lo, hi = -np.pi, np.pi
            if joint.nq == 1 and lower[joint.idx_q] < upper[joint.idx_q]:
                lo = max(lo, float(lower[joint.idx_q]))
                hi = min(hi, float(upper[joint.idx_q]))
            # equal limits (a URDF's way of giving none) count as unbounded
            if hi - lo <= 2 * margin:
                angles[joint.idx_v] = 0.5 * (lo + hi)
            else:
                angles[joint.idx_v] = rng.uniform(lo + margin, hi - margin)
        return self.q_from_angles(angles)

    def q_from_angles(self, angles: ArrayLike) -> FloatArray:
        """Configuration vector from one angle (or displacement) per joint, shape (nv,)."""
        theta = as_vector("angles", angles, self.nv)
        return np.array(pin.integrate(self.model, pin.neutral(self.model), theta), dtype=float)

    def angles_from_q(self, q: ArrayLike) -> FloatArray:
        """One angle (or displacement) per joint from a configuration vector."""
        qq = self.check_q(q)
        return np.array(pin.difference(self.model, pin.neutral(self.model), qq), dtype=float)

    # --- input checks ---------------------------------------------------------------

    def check_q(self, q: ArrayLike, name: str = "q") -> FloatArray:
        """``q`` as a float array of shape (nq,), finite, continuous joints on the circle."""
        arr = np.asarray(q, dtype=float)
        if arr.shape != (self.nq,):
            hint = f" ({self.nv} angles: use robot.q_from_angles)" if self.nq != self.nv else ""
            raise ShapeError(name, arr.shape, f"({self.nq},) for robot {self.name!r}{hint}")
        if not np.all(np.isfinite(arr)):
            raise NonFiniteError(name, arr.tolist())
        for i in self._continuous:
            norm = float(np.hypot(arr[i], arr[i + 1]))
            if abs(norm - 1.0) > 1e-6:
                raise ShapeError(
                    f"{name}[{i}:{i + 2}] (cos, sin of a continuous joint, norm {norm:.6g})",
                    (2,),
                    "a unit vector",
                )
        return arr

    def check_v(self, v: ArrayLike, name: str = "v") -> FloatArray:
        """``v`` as a finite float array of shape (nv,)."""
        return as_vector(name, v, self.nv)

    # --- one Pinocchio pass ---------------------------------------------------------

    def compute_terms(
        self,
        q: FloatArray,
        v: FloatArray,
        frame_id: int | None = None,
        *,
        gravity: bool = False,
    ) -> DynamicsTerms:
        """The single Pinocchio pass of a control step (inputs are not checked).

        Computes M(q), C(q, v) v + g(q), the placement of frame ``frame_id`` (default: the
        tip), its LOCAL_WORLD_ALIGNED Jacobian and that Jacobian's time variation along v;
        with ``gravity``, also g(q) alone.
        """
        position, rotation, J, dJ, M, nle = self.compute_terms_raw(q, v, frame_id)
        g = None
        if gravity:
            g = np.array(pin.computeGeneralizedGravity(self.model, self.data, q), dtype=float)
        return DynamicsTerms(
            position=position,
            rotation=rotation,
            jacobian=J,
            jacobian_dot=dJ,
            velocity=v,
            mass_matrix=M.copy(),
            nonlinear=nle.copy(),
            gravity=g,
        )

    def compute_terms_raw(
        self, q: FloatArray, v: FloatArray, frame_id: int | None = None
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        """:meth:`compute_terms` as a plain tuple ``(p, R, J, dJ, M, nle)``, for the hot path.

        ``M`` and ``nle`` are views of ``robot.data``: valid until the next pass.
        """
        model, data = self.model, self.data
        fid = self.tip_id if frame_id is None else frame_id
        _jacobians_time_variation(model, data, q, v)
        _crba(model, data, q)
        _nonlinear_effects(model, data, q, v)
        placement = _update_frame_placement(model, data, fid)
        return (
            placement.translation,
            placement.rotation,
            _frame_jacobian(model, data, fid, _LWA),
            _frame_jacobian_time_variation(model, data, fid, _LWA),
            data.M,
            data.nle,
        )

    def frame_terms(
        self, q: FloatArray, v: FloatArray | None = None, frame_id: int | None = None
    ) -> FrameTerms:
        """Kinematics of one frame (default: the tip), no dynamics; with ``v``, also dJ/dt."""
        model, data = self.model, self.data
        fid = self.tip_id if frame_id is None else frame_id
        if v is None:
            pin.computeJointJacobians(model, data, q)
        else:
            pin.computeJointJacobiansTimeVariation(model, data, q, v)
        placement = pin.updateFramePlacement(model, data, fid)
        jdot = None
        if v is not None:
            jdot = pin.getFrameJacobianTimeVariation(model, data, fid, _LWA)
        return FrameTerms(
            position=placement.translation.copy(),
            rotation=placement.rotation.copy(),
            jacobian=pin.getFrameJacobian(model, data, fid, _LWA),
            jacobian_dot=jdot,
            velocity=v,
        )

    # --- dynamics of (1) ------------------------------------------------------------

    def mass_matrix(self, q: ArrayLike) -> FloatArray:
        """M(q) of (1) [kg m^2], shape (nv, nv), symmetric positive definite."""
        qq = self.check_q(q)
        return np.array(pin.crba(self.model, self.data, qq), dtype=float)

    def coriolis_matrix(self, q: ArrayLike, v: ArrayLike) -> FloatArray:
        """C(q, v) of (1), the Christoffel-symbol choice: dM/dt - 2 C is skew-symmetric."""
        qq, vv = self.check_q(q), self.check_v(v)
        return np.array(pin.computeCoriolisMatrix(self.model, self.data, qq, vv), dtype=float)

    def gravity(self, q: ArrayLike) -> FloatArray:
        """g(q) of (1) [N m], shape (nv,)."""
        qq = self.check_q(q)
        return np.array(pin.computeGeneralizedGravity(self.model, self.data, qq), dtype=float)

    def nonlinear_effects(self, q: ArrayLike, v: ArrayLike) -> FloatArray:
        """C(q, v) v + g(q) [N m], shape (nv,)."""
        qq, vv = self.check_q(q), self.check_v(v)
        return np.array(pin.nonLinearEffects(self.model, self.data, qq, vv), dtype=float)

    def forward_dynamics(self, q: FloatArray, v: FloatArray, tau: FloatArray) -> FloatArray:
        """Joint accelerations of (1) without friction (inputs not checked): ABA."""
        return np.asarray(pin.aba(self.model, self.data, q, v, tau))

    def integrate(self, q: FloatArray, dq: FloatArray) -> FloatArray:
        """``q (+) dq`` on the configuration manifold (handles continuous joints)."""
        if not self._continuous:
            return q + dq
        return np.asarray(pin.integrate(self.model, q, dq))

    @cached_property
    def visual_model(self) -> pin.GeometryModel:
        """The visual geometry (loaded on first use; meshes found through package_dirs)."""
        if self.urdf_path is None:
            raise URDFError(self.name, "robot built without a URDF file has no visual model")
        full = pin.buildModelFromUrdf(str(self.urdf_path))
        try:
            geom = pin.buildGeomFromUrdf(
                full, str(self.urdf_path), pin.GeometryType.VISUAL, package_dirs=self.package_dirs
            )
        except ValueError as exc:  # a mesh not found through package_dirs
            raise URDFError(
                str(self.urdf_path),
                f"{exc} (searched package_dirs {self.package_dirs}; pass package_dirs= to "
                "load_robot)",
            ) from None
        if full.nq != self.model.nq or full.njoints != self.model.njoints:
            locked = [
                full.getJointId(n) for n in full.names[1:] if not self.model.existJointName(n)
            ]
            q_ref = pin.neutral(full)
            for jname, value in self.locked_joints.items():
                j = full.joints[full.getJointId(jname)]
                if value is not None and j.nq == 1:
                    q_ref[j.idx_q] = value
            _, geoms = pin.buildReducedModel(full, [geom], locked, q_ref)
            geom = geoms[0]
        return geom

    def __repr__(self) -> str:
        return f"Robot({self.name!r}, nq={self.nq}, nv={self.nv}, tip={self.tip!r})"


def _lock_joints(model: pin.Model, locks: Mapping[str, float | None]) -> pin.Model:
    names = [str(n) for n in list(model.names)[1:]]
    q_ref = pin.neutral(model)
    ids = []
    for jname, value in locks.items():
        if not model.existJointName(jname):
            raise JointNotFoundError(jname, names)
        jid = model.getJointId(jname)
        ids.append(jid)
        joint = model.joints[jid]
        if value is not None:
            if joint.nq != 1:
                raise ShapeError(f"locked_joints[{jname!r}]", (), "None for a continuous joint")
            q_ref[joint.idx_q] = float(value)
    reduced = pin.buildReducedModel(model, ids, q_ref)
    return reduced
