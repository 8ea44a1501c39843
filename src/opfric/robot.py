"""The robot: one Pinocchio model and data, loading, and the dynamics terms of (1).

A :class:`Robot` owns the ``pin.Model`` and its ``pin.Data``. Everything a control step
needs (mass matrix, Coriolis + gravity, frame placement, frame Jacobian and its time
variation) comes from one call, :meth:`Robot.compute_terms`, and tasks and controllers read
the returned :class:`DynamicsTerms` instead of running their own Pinocchio passes.
"""

from __future__ import annotations

import difflib
import math
import os
import tomllib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from functools import cache, cached_property
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ._chains import default_tip, is_serial_arm
from ._urdf import MAX_JOINTS, check_model, check_urdf
from ._validation import FloatArray, as_vector, integer, positive_scalar, real_array
from .exceptions import (
    FixedFrameError,
    FrameNotFoundError,
    InvalidInputError,
    JointNotFoundError,
    NonFiniteError,
    RobotNotFoundError,
    ShapeError,
    UnsupportedJointError,
    URDFError,
    WrongTypeError,
)

if TYPE_CHECKING:
    from .friction import ViscousCoulombFriction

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


@cache
def example_robot_data_arms() -> tuple[str, ...]:
    """The fixed-base arms among :func:`example_robot_data_names` (``_chains.is_serial_arm``
    on each description; read once, about 0.2 s)."""
    arms = []
    for name in example_robot_data_names():
        try:
            urdf, _ = _example_robot_data_urdf(name)
            if is_serial_arm(pin.buildModelFromUrdf(str(urdf))):
                arms.append(name)
        except Exception:  # an entry that does not load is not an arm
            continue
    return tuple(arms)


def _not_found(name: str) -> RobotNotFoundError:
    """The error for an unknown name: the closest known names, arms listed apart."""
    bundled, erd = bundled_robot_names(), example_robot_data_names()
    known = bundled + erd
    same_case = [k for k in known if k.lower() == name.lower()]
    close = difflib.get_close_matches(name.lower(), known, n=3, cutoff=0.6)
    suggestions = list(dict.fromkeys(same_case + close))
    return RobotNotFoundError(
        name, bundled, erd, arms=example_robot_data_arms() if erd else None,
        suggestions=suggestions,
    )  # fmt: skip


def bundled_robot_data(name: str) -> dict[str, Any]:
    """The data file (``robots/NAME/NAME.toml``) of a bundled robot, as a dict."""
    path = bundled_robots_dir() / name / f"{name}.toml"
    if not path.is_file():
        raise _not_found(name)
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


def _is_file(path: Path) -> bool:
    try:
        return path.is_file()
    except (OSError, ValueError):  # a name too long for the file system, a NUL byte
        return False


def _folders(value: Any) -> list[str]:
    """``package_dirs`` as a list of folder names (one string or path is one folder)."""
    if isinstance(value, str | os.PathLike):
        return [os.fspath(value)]
    if isinstance(value, bytes) or not isinstance(value, Iterable):
        raise WrongTypeError("package_dirs", value, "sequence of folder paths")
    folders = list(value)
    for item in folders:
        if not isinstance(item, str | os.PathLike):
            raise WrongTypeError("package_dirs", value, "sequence of folder paths (str or Path)")
    return [os.fspath(p) for p in folders]


def _lock_spec(locked_joints: Any) -> dict[str, float | None]:
    """``locked_joints`` as ``{name: position or None}``, checked.

    One string is one joint name (``"elbow"``, not five letters); a mapping gives each
    joint its position [rad or m], ``None`` for the neutral one; ``None`` locks nothing.

    Raises:
        WrongTypeError: not names, or a name that is not a string.
        InvalidInputError: a name given twice.
        NonFiniteError: a position that is not a finite number.
    """
    if locked_joints is None:
        return {}
    if isinstance(locked_joints, str):
        return {locked_joints: None}
    if isinstance(locked_joints, Mapping):
        spec: dict[str, float | None] = {}
        for key, value in locked_joints.items():
            if not isinstance(key, str):
                raise WrongTypeError("locked_joints", locked_joints, "mapping of joint names")
            if value is None:
                spec[key] = None
                continue
            arr = real_array(f"locked_joints[{key!r}]", value, "a number [rad or m]")
            if arr.ndim != 0:
                raise ShapeError(f"locked_joints[{key!r}]", arr.shape, "a number [rad or m]")
            if not math.isfinite(float(arr)):
                raise NonFiniteError(f"locked_joints[{key!r}]", value)
            spec[key] = float(arr)
        return spec
    if isinstance(locked_joints, bytes) or not isinstance(locked_joints, Iterable):
        raise WrongTypeError(
            "locked_joints", locked_joints, "joint name, a list of them, or a name -> position map"
        )
    names = list(locked_joints)
    for item in names:
        if not isinstance(item, str):
            raise WrongTypeError("locked_joints", locked_joints, "list of joint names (str)")
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise InvalidInputError(
            f"locked_joints {names} names {', '.join(map(repr, twice))} more than once: "
            "name each joint to lock once"
        )
    return dict.fromkeys(names)


def load_robot(
    name_or_path: str | os.PathLike[str],
    *,
    tip: str | None = None,
    locked_joints: Iterable[str] | Mapping[str, float | None] | str = (),
    package_dirs: Sequence[str | os.PathLike[str]] = (),
    max_joints: int = MAX_JOINTS,
) -> Robot:
    """Load a robot arm.

    Args:
        name_or_path: a bundled name (``"pelican"``), an example-robot-data name
            (``"ur5"``, ``"ur10"``, ...; read from the installed package, no network), or the
            path of a URDF file.
        tip: name of the end-effector frame; defaults to the bundled data file's ``tip``,
            else the rule of :mod:`opfric._chains`: a frame named like ``tool0``,
            ``end_effector``, ``eef``, ``tcp``, ``flange``, ``ee`` or ``tip`` on the last
            joint of the arm's longest serial chain (before any finger or gripper joint),
            else that joint's last body frame.
        locked_joints: joints removed from the model (grippers, ...): one name, names
            (locked at the neutral position) or a mapping name -> position [rad or m]
            (an angle for a continuous joint), within the joint's limits.
        package_dirs: extra folders against which ``package://`` mesh paths are resolved.
        max_joints: the most joints accepted: ``<joint>`` elements of the file (checked
            before Pinocchio parses it) and degrees of freedom after locking (before its
            data is built; that memory grows as nv^3).

    Returns:
        The :class:`Robot`.

    Raises:
        RobotNotFoundError: the name is not bundled, not in example-robot-data, not a file;
            it lists the closest names, and the arms apart from other robots.
        URDFError: the file is missing, malformed, too large, or not physical (see
            :mod:`opfric._urdf`), or Pinocchio cannot remove the locked joints from it.
        FrameNotFoundError, JointNotFoundError: ``tip`` or a locked joint is not in the model.
        WrongTypeError: an argument of the wrong type.
    """
    if not isinstance(name_or_path, str | os.PathLike):
        raise WrongTypeError("name_or_path", name_or_path, "robot name or the path of a URDF file")
    name = os.fspath(name_or_path)
    if not isinstance(name, str):
        raise WrongTypeError("name_or_path", name_or_path, "robot name or the path of a URDF file")
    dirs = _folders(package_dirs)
    data: dict[str, Any] = {}
    if name in bundled_robot_names():
        data = bundled_robot_data(name)
        urdf = bundled_robots_dir() / name / data["robot"]["urdf"]
        dirs += [str(urdf.parent)]
        tip = tip if tip is not None else data["robot"].get("tip")
    elif Path(name).suffix.lower() in {".urdf", ".xml"} or _is_file(Path(name)):
        urdf = Path(name)
        if not _is_file(urdf):
            raise URDFError(name, "no such file")
        dirs += _default_package_dirs(urdf)
    elif name in example_robot_data_names():
        urdf, erd_dirs = _example_robot_data_urdf(name)
        dirs += erd_dirs
    else:
        raise _not_found(name)
    return Robot.from_urdf(
        urdf, tip=tip, locked_joints=locked_joints, package_dirs=dirs, name=name, data=data,
        max_joints=max_joints,
    )  # fmt: skip


class Robot:
    """A fixed-base arm: a Pinocchio model and data, its tip frame, and its dynamics terms.

    Build one with :func:`load_robot`. ``q`` is Pinocchio's configuration vector (``nq``
    entries; a continuous joint takes two, cos and sin) and ``v`` has ``nv`` entries.

    Args:
        model: the Pinocchio model; it must have joints, physical bodies (masses >= 0,
            inertias positive semi-definite, everything finite) and ``nv <= max_joints``.
        tip: the end-effector frame (default: the rule of :func:`load_robot`).
        name: a name for messages and files.
        urdf_path: the description the model was built from (for the visual model).
        package_dirs: folders against which mesh paths are resolved.
        data: the bundled data file's contents, if any.
        locked_joints: the joints removed from the description, and their positions.
        max_joints: the most degrees of freedom accepted (see :func:`load_robot`).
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
        max_joints: int = MAX_JOINTS,
    ) -> None:
        if not isinstance(model, pin.Model):
            raise WrongTypeError("model", model, "pinocchio.Model")
        if tip is not None and not isinstance(tip, str):
            raise WrongTypeError("tip", tip, "frame name (str) or None")
        check_model(model, str(name), max_joints=integer("max_joints", max_joints, minimum=1))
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
        self.tip: str = tip if tip is not None else default_tip(model)
        self.tip_id = self.check_moving_frame(self.tip, "tip")
        self._continuous = [
            model.joints[i].idx_q for i in range(1, model.njoints) if model.joints[i].nq == 2
        ]
        # Pinocchio (eigenpy) returns a one-column Jacobian as a vector: kept as (6, nv)
        self._jacobian_shape = (6, model.nv)

    @classmethod
    def from_urdf(
        cls,
        urdf: str | Path,
        *,
        tip: str | None = None,
        locked_joints: Iterable[str] | Mapping[str, float | None] | str = (),
        package_dirs: Sequence[str] = (),
        name: str | None = None,
        data: Mapping[str, Any] | None = None,
        max_joints: int = MAX_JOINTS,
    ) -> Robot:
        """Build from a URDF file, removing ``locked_joints`` (see :func:`load_robot`)."""
        path = Path(urdf)
        if not _is_file(path):
            raise URDFError(str(urdf), "no such file")
        if tip is not None and not isinstance(tip, str):
            raise WrongTypeError("tip", tip, "frame name (str) or None")
        locks = _lock_spec(locked_joints)
        limit = integer("max_joints", max_joints, minimum=1)
        check_urdf(path, max_joints=limit)
        try:
            model = pin.buildModelFromUrdf(str(path))
        except Exception as exc:  # Pinocchio raises ValueError or RuntimeError
            raise URDFError(str(urdf), f"{type(exc).__name__}: {exc}") from None
        if model.njoints <= 1:
            raise URDFError(str(urdf), "the model has no joints")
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
            max_joints=limit,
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

    @property
    def urdf_dynamics(self) -> tuple[FloatArray, FloatArray]:
        """The description's ``<dynamics damping="..." friction="..."/>`` per joint:
        ``(damping, friction)``, the viscous coefficient [N m s/rad] and the Coulomb level
        [N m], each (nv,), 0 where a joint gives none (Pinocchio's ``model.damping`` and
        ``model.friction``)."""
        return (
            np.array(self.model.damping, dtype=float),
            np.array(self.model.friction, dtype=float),
        )

    @property
    def urdf_friction(self) -> ViscousCoulombFriction | None:
        """The joint friction the description gives, or ``None`` if it gives none.

        A URDF's ``<dynamics damping="..." friction="..."/>`` is the viscous coefficient
        [N m s/rad] and the Coulomb level [N m] of a joint (:attr:`urdf_dynamics`). When
        every joint has a Coulomb level > 0 this is :class:`~opfric.ViscousCoulombFriction`
        ``(fv=damping, fc=friction)``; when some joints lack one, ``None`` (the per-joint
        values stay readable in :attr:`urdf_dynamics`).
        """
        from .friction import ViscousCoulombFriction

        fv, fc = self.urdf_dynamics
        if fc.size == 0 or not np.all(fc > 0):
            return None
        return ViscousCoulombFriction(fv, fc)

    def frame_id(self, frame: str) -> int:
        """Index of a frame; :class:`FrameNotFoundError` lists the frames if absent.

        Where a URDF gives a link and a fixed joint the same name, the link's body frame
        is the one meant.
        """
        if not isinstance(frame, str):
            raise WrongTypeError("frame", frame, "frame name (str)")
        found = [i for i, f in enumerate(self.model.frames) if f.name == frame]
        if not found:
            raise FrameNotFoundError(frame, self.frame_names)
        bodies = [i for i in found if self.model.frames[i].type == pin.FrameType.BODY]
        return (bodies or found)[0]

    def check_moving_frame(self, frame: str, name: str = "frame") -> int:
        """The index of ``frame``, a frame that a joint moves (the frame to control).

        Raises:
            FrameNotFoundError: no such frame.
            FixedFrameError: the frame is fixed to the base (``"universe"``, a base link):
                no joint moves it.
        """
        fid = self.frame_id(frame)
        if int(self.model.frames[fid].parentJoint) == 0:
            raise FixedFrameError(name, frame, self.name, default_tip(self.model))
        return fid

    def neutral(self) -> FloatArray:
        """Pinocchio's neutral configuration (all joint angles zero)."""
        return np.array(pin.neutral(self.model), dtype=float)

    def random_configuration(self, rng: np.random.Generator, *, margin: float = 0.0) -> FloatArray:
        """A configuration drawn uniformly in the joint limits shrunk by ``margin`` [rad].

        Unbounded or continuous joints are drawn in ``[-pi, pi]``.
        """
        if not isinstance(rng, np.random.Generator):
            raise WrongTypeError("rng", rng, "numpy.random.Generator (np.random.default_rng(seed))")
        margin = positive_scalar("margin", margin, allow_zero=True)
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
        arr = real_array(name, q, f"a configuration of ({self.nq},) numbers")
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
        J = _frame_jacobian(model, data, fid, _LWA)
        dJ = _frame_jacobian_time_variation(model, data, fid, _LWA)
        if J.ndim == 1:  # one joint (a view, no copy)
            J, dJ = J.reshape(self._jacobian_shape), dJ.reshape(self._jacobian_shape)
        return (placement.translation, placement.rotation, J, dJ, data.M, data.nle)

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
            jdot = jdot.reshape(self._jacobian_shape)  # one joint: a vector from Pinocchio
        return FrameTerms(
            position=placement.translation.copy(),
            rotation=placement.rotation.copy(),
            jacobian=pin.getFrameJacobian(model, data, fid, _LWA).reshape(self._jacobian_shape),
            jacobian_dot=jdot,
            velocity=v,
        )

    # --- dynamics of (1) ------------------------------------------------------------

    def mass_matrix(self, q: ArrayLike) -> FloatArray:
        """M(q) of (1) [kg m^2], shape (nv, nv), symmetric positive definite."""
        qq = self.check_q(q)
        return _finite("M(q)", np.array(pin.crba(self.model, self.data, qq), dtype=float), qq)

    def coriolis_matrix(self, q: ArrayLike, v: ArrayLike) -> FloatArray:
        """C(q, v) of (1), the Christoffel-symbol choice: dM/dt - 2 C is skew-symmetric."""
        qq, vv = self.check_q(q), self.check_v(v)
        C = np.array(pin.computeCoriolisMatrix(self.model, self.data, qq, vv), dtype=float)
        return _finite("C(q, v)", C, qq, vv)

    def gravity(self, q: ArrayLike) -> FloatArray:
        """g(q) of (1) [N m], shape (nv,)."""
        qq = self.check_q(q)
        g = np.array(pin.computeGeneralizedGravity(self.model, self.data, qq), dtype=float)
        return _finite("g(q)", g, qq)

    def nonlinear_effects(self, q: ArrayLike, v: ArrayLike) -> FloatArray:
        """C(q, v) v + g(q) [N m], shape (nv,)."""
        qq, vv = self.check_q(q), self.check_v(v)
        nle = np.array(pin.nonLinearEffects(self.model, self.data, qq, vv), dtype=float)
        return _finite("C(q, v) v + g(q)", nle, qq, vv)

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
            q_ref = _locked_configuration(full, self.locked_joints)
            _, geoms = pin.buildReducedModel(full, [geom], locked, q_ref)
            geom = geoms[0]
        return geom

    def __repr__(self) -> str:
        return f"Robot({self.name!r}, nq={self.nq}, nv={self.nv}, tip={self.tip!r})"


def _finite(
    what: str, result: FloatArray, q: FloatArray, v: FloatArray | None = None
) -> FloatArray:
    """``result``, if finite: finite inputs so large that the dynamics overflow are refused."""
    if not np.all(np.isfinite(result)):
        size = f"|q| = {np.abs(q).max():.3g}" + (
            f", |v| = {np.abs(v).max():.3g}" if v is not None else ""
        )
        raise InvalidInputError(
            f"{what} overflows float64 at {size}: far beyond any physical configuration or speed"
        )
    return result


def _locked_configuration(model: pin.Model, locks: Mapping[str, float | None]) -> FloatArray:
    """The configuration at which ``locks`` hold their joints (neutral for the others).

    Raises:
        JointNotFoundError: a name is not a joint of ``model``.
        InvalidInputError: a position outside the joint's limits.
    """
    names = [str(n) for n in list(model.names)[1:]]
    q_ref: FloatArray = np.array(pin.neutral(model), dtype=float)
    for jname, value in locks.items():
        if not model.existJointName(jname):
            raise JointNotFoundError(jname, names)
        joint = model.joints[model.getJointId(jname)]
        if value is None:
            continue
        if joint.nv != 1:
            raise ShapeError(
                f"locked_joints[{jname!r}]", (), f"None: a {joint.shortname()} joint has "
                f"{joint.nq} coordinates and is locked at its neutral configuration",
            )  # fmt: skip
        if joint.nq == 2:  # continuous: the angle as (cos, sin)
            q_ref[joint.idx_q : joint.idx_q + 2] = math.cos(value), math.sin(value)
            continue
        lo, hi = model.lowerPositionLimit[joint.idx_q], model.upperPositionLimit[joint.idx_q]
        if lo < hi and not lo <= value <= hi:  # equal limits: the URDF gives none
            raise InvalidInputError(
                f"locked_joints[{jname!r}] = {value:g} is outside the joint's limits "
                f"[{lo:g}, {hi:g}]"
            )
        q_ref[joint.idx_q] = value
    return q_ref


def _lock_joints(model: pin.Model, locks: Mapping[str, float | None]) -> pin.Model:
    """``model`` reduced by the joints of ``locks``, each held at its given position."""
    q_ref = _locked_configuration(model, locks)
    ids = [model.getJointId(name) for name in locks]
    try:
        return pin.buildReducedModel(model, ids, q_ref)
    except (ValueError, RuntimeError) as exc:  # e.g. z1: two frames of one name after locking
        raise URDFError(
            str(model.name), f"Pinocchio cannot lock the joints {sorted(locks)}: {exc}"
        ) from None
