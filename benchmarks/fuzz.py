"""Fuzz opfric's public API with random and adversarial arguments; count the outcomes.

    .venv/bin/python benchmarks/fuzz.py --calls 20000 --seed 0 --json fuzz.json
    .venv/bin/python benchmarks/fuzz.py --calls 300 --families robot,tasks
    .venv/bin/python benchmarks/fuzz.py --repro "pelican.check_q('ab')"   # one call, traceback

Every generated call is one Python expression over a namespace of fixtures
(:func:`namespace`: the Pelican, ur5, kinova and a 3-DOF z1; factories of tasks, friction
models and controllers; helpers that write URDF and trajectory files, and ``use_*`` /
``chk_*`` helpers that exercise and check what a constructor accepted). The calls run one
by one in a long-lived worker subprocess (importing Pinocchio per call would be too
slow); the worker is killed and restarted when a call times out or the worker dies. The
generator is seeded and does not depend on the outcomes, so a seed names a fixed list of
calls. Each call ends as one of:

- ``ok``: it returned, every float in the result is finite, and the result checks out;
- ``opfric_error``: it raised an :class:`opfric.OpfricError`;
- ``foreign``: it raised any other exception (grouped by type and by the last line of
  opfric it passed through, with the shortest call as the reproducer);
- ``nonfinite``: it returned a NaN or an infinity without a word;
- ``wrong``: it returned, but the result fails a check (inverse kinematics that misses its
  target, a step that leaves the Dahl bound, a default target below the base, ...) or an
  argument that is invalid by construction was accepted;
- ``hang``: no answer within ``--timeout`` seconds;
- ``crash``: the worker died (segfault, abort, killed).

The worker's address space is limited (``--memory-gib``), so that a runaway allocation
is a ``MemoryError`` (a foreign exception) instead of the machine's out-of-memory killer.

``fuzz_before.json`` and ``fuzz_after.json`` beside this script are the summaries of
``--calls 20000 --seed 0`` with this script, on main at 2290d92 (before the input checks of
issue 10) and on the branch that adds them, rebased on main at f78b4e2.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import io
import json
import math
import os
import resource
import select
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import traceback
import warnings
import zipfile
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

HERE = Path(__file__).resolve().parent
OUTCOMES = ("ok", "opfric_error", "foreign", "nonfinite", "wrong", "hang", "crash")


# ======================================================================================
# Worker side: fixtures, helpers and checks (the names the generated calls use)
# ======================================================================================


class WrongResult(Exception):  # noqa: N818 - an outcome, not an error of the script
    """Raised by a ``chk_*`` / ``use_*`` helper when a returned result is wrong."""


def _tmp() -> Path:
    return Path(os.environ.get("OPFRIC_FUZZ_TMP", tempfile.gettempdir()))


def rng(seed: int) -> np.random.Generator:
    """A seeded generator (shorthand for the generated calls)."""
    return np.random.default_rng(seed)


def tmp_path(name: str) -> str:
    """A path inside the fuzz run's scratch folder."""
    return str(_tmp() / name)


# --- URDF files ---------------------------------------------------------------------------

_LINK = (
    '<link name="{name}"><inertial><origin xyz="0 0 0.05"/><mass value="{mass}"/>'
    '<inertia ixx="{ixx}" iyy="{iyy}" izz="{izz}" ixy="0" ixz="0" iyz="0"/></inertial></link>'
)
_JOINT = (
    '<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
    '<origin xyz="{origin}"/><axis xyz="{axis}"/>'
    '<limit lower="-3" upper="3" effort="{effort}" velocity="3"/>{dynamics}{extra}</joint>'
)
_AXES = ("0 0 1", "0 1 0", "0 1 0", "1 0 0", "0 1 0", "1 0 0")


def chain_urdf(n: int, *, tweak: str = "chain", seed: int = 0) -> str:
    """A serial chain of ``n`` joints (first axis z: a yaw base), with one ``tweak``."""
    r = np.random.default_rng(seed)
    links = [_LINK.format(name="base", mass=2.0, ixx=0.02, iyy=0.02, izz=0.02)]
    joints = []
    for i in range(1, n + 1):
        mass, ixx, iyy, izz = 1.0, 0.01, 0.01, 0.01
        origin, kind, dynamics, extra = "0 0 0.2", "revolute", "", ""
        if i == 1 and tweak == "negative_mass":
            mass = -1.0
        if i == n and tweak == "nan_mass":
            mass = "nan"  # type: ignore[assignment]
        if i == 1 and tweak == "bad_inertia":
            ixx = -0.5
        if i == 1 and tweak == "triangle_inertia":
            ixx, iyy, izz = 0.01, 0.01, 0.05
        if tweak == "zero_mass":
            mass, ixx, iyy, izz = 0.0, 0.0, 0.0, 0.0
        if i == n and tweak == "nan_origin":
            origin = "nan 0 0.2"
        if tweak == "prismatic" and i % 2 == 0:
            kind = "prismatic"
        if tweak == "continuous" and i == 1:
            kind = "continuous"
        if i == 1 and tweak == "floating":
            kind = "floating"
        if i == 1 and tweak == "planar":
            kind = "planar"
        if tweak == "dynamics":
            dynamics = f'<dynamics damping="{0.1 * i:.2f}" friction="{0.5 + 0.1 * i:.2f}"/>'
        if tweak == "negative_dynamics":
            dynamics = '<dynamics damping="-0.3" friction="-1.0"/>'
        if tweak == "nan_dynamics":
            dynamics = '<dynamics damping="nan" friction="0.5"/>'
        if tweak == "mimic" and i == n and n > 1:
            extra = f'<mimic joint="j{n - 1}" multiplier="1" offset="0"/>'
        links.append(_LINK.format(name=f"l{i}", mass=mass, ixx=ixx, iyy=iyy, izz=izz))
        parent = f"l{i - 1}" if i > 1 else "base"
        if tweak == "cycle" and i == n and n > 1:
            parent = f"l{n}"
        if tweak == "missing_parent" and i == n:
            parent = "nowhere"
        joints.append(
            _JOINT.format(
                name="j1" if tweak == "duplicate" and i == n else f"j{i}",
                kind=kind,
                parent=parent,
                child=f"l{i}",
                origin=origin,
                axis=_AXES[(i - 1) % len(_AXES)]
                if tweak != "random_axes"
                else " ".join(f"{x:.3f}" for x in r.normal(size=3)),
                effort="1e400" if tweak == "huge_effort" else "20",
                dynamics=dynamics,
                extra=extra,
            )
        )
    links.append(_LINK.format(name="tool0", mass=0.0, ixx=0.0, iyy=0.0, izz=0.0))
    joints.append(
        f'<joint name="tool0_joint" type="fixed"><parent link="l{n}"/><child link="tool0"/>'
        '<origin xyz="0 0 0.1"/></joint>'
    )
    return (
        '<?xml version="1.0"?>\n<robot name="chain">\n' + "\n".join(links + joints) + "\n</robot>\n"
    )


def urdf(kind: str, n: int = 3, seed: int = 0) -> str:
    """Write a URDF of a given ``kind`` into the scratch folder (once) and return its path.

    Kinds: every ``tweak`` of :func:`chain_urdf` (``chain``, ``negative_mass``, ``nan_mass``,
    ``bad_inertia``, ...) and the broken files ``garbage``, ``truncated``, ``empty``,
    ``not_xml``, ``no_joints``.
    """
    path = _tmp() / "urdf" / f"{kind}_{n}_{seed}.urdf"
    if path.is_file():
        return str(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if kind == "garbage":
        path.write_bytes(np.random.default_rng(seed).bytes(2000))
    elif kind == "truncated":
        text = chain_urdf(n)
        path.write_text(text[: len(text) // 2])
    elif kind == "empty":
        path.write_text("")
    elif kind == "not_xml":
        path.write_text("this is not a robot")
    elif kind == "no_joints":
        path.write_text('<robot name="r"><link name="a"/></robot>')
    else:
        path.write_text(chain_urdf(n, tweak=kind, seed=seed))
    return str(path)


# --- trajectory files ---------------------------------------------------------------------


def _rewrite_npz(path: Path, arrays: dict[str, Any]) -> None:
    with path.open("wb") as f:
        np.savez_compressed(f, **arrays)


def npz(kind: str) -> str:
    """Write a (mostly corrupted) trajectory file of a given ``kind``; return its path."""
    base = _tmp() / "npz" / "valid.npz"
    base.parent.mkdir(parents=True, exist_ok=True)
    if not base.is_file():
        _traj_small().save(base)
    if kind == "valid":
        return str(base)
    path = base.parent / f"{kind}.npz"
    if path.is_file():
        return str(path)
    data = base.read_bytes()
    with np.load(base, allow_pickle=False) as f:
        arrays = {k: np.array(f[k]) for k in f.files}
    meta = json.loads(str(arrays["meta"]))
    if kind == "truncated":
        path.write_bytes(data[: len(data) // 2])
    elif kind == "flipped":  # damage the deflate stream of the first member, keep the zip
        with zipfile.ZipFile(base) as z:
            info = z.infolist()[0]
        start = info.header_offset + 30 + len(info.filename) + len(info.extra) + 4
        damaged = bytearray(data)
        for i in range(start, min(start + 40, len(damaged))):
            damaged[i] ^= 0x5A
        path.write_bytes(bytes(damaged))
    elif kind == "empty":
        path.write_bytes(b"")
    elif kind == "garbage":
        path.write_bytes(np.random.default_rng(1).bytes(5000))
    elif kind == "not_opfric":
        _rewrite_npz(path, {"a": np.arange(3)})
    elif kind in ("version_str", "version_2", "settings_list", "meta_not_json", "format"):
        if kind == "version_str":
            meta["version"] = str(meta["version"])
        elif kind == "version_2":
            meta["version"] = 2
        elif kind == "settings_list":
            meta["settings"] = [1, 2]
        elif kind == "format":
            meta["format"] = "other"
        text = "{not json" if kind == "meta_not_json" else json.dumps(meta)
        _rewrite_npz(path, {**arrays, "meta": np.array(text)})
    elif kind == "meta_2d":
        _rewrite_npz(path, {**arrays, "meta": np.zeros((2, 2))})
    elif kind == "t_0d":
        _rewrite_npz(path, {**arrays, "t": np.array(1.0)})
    elif kind == "rows":
        _rewrite_npz(path, {**arrays, "q": arrays["q"][:-1]})
    elif kind == "nan_values":
        q = arrays["q"].copy()
        q[1] = np.nan
        _rewrite_npz(path, {**arrays, "q": q})
    elif kind == "strings":
        _rewrite_npz(path, {**arrays, "tau": np.array(["a"] * len(arrays["t"]))})
    elif kind == "bomb":  # a small file whose `t` inflates to 1 GiB (the zip says so)
        with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED, compresslevel=1) as z:
            for name, arr in arrays.items():
                if name != "t":
                    buf = io.BytesIO()
                    np.save(buf, arr)
                    z.writestr(name + ".npy", buf.getvalue())
            with z.open("t.npy", "w", force_zip64=True) as member:
                n = (1 << 30) // 8
                header = io.BytesIO()
                np.lib.format.write_array_header_1_0(
                    header, {"descr": "<f8", "fortran_order": False, "shape": (n,)}
                )
                member.write(header.getvalue())
                chunk = bytes(1 << 24)
                for _ in range((n * 8) // len(chunk)):
                    member.write(chunk)
    else:
        raise ValueError(f"unknown npz kind {kind!r}")
    return str(path)


# --- fixtures -------------------------------------------------------------------------------

_CACHE: dict[str, Any] = {}


def _cached(key: str, build: Callable[[], Any]) -> Any:
    if key not in _CACHE:
        _CACHE[key] = build()
    return _CACHE[key]


def _pelican_data() -> dict[str, Any]:
    from opfric.robot import bundled_robot_data

    return _cached("pelican_data", lambda: bundled_robot_data("pelican"))


def pel_task(axes: str = "xz") -> Any:
    """The paper's task on the Pelican."""
    import opfric

    return opfric.PositionTask(_CACHE["pelican"], axes=axes)


def ur5_task(orientation: str = "rpy") -> Any:
    """A pose task on the ur5."""
    import opfric

    return opfric.PoseTask(_CACHE["ur5"], orientation=orientation)


def pel_dahl() -> Any:
    """The Pelican's assumed Dahl friction."""
    import opfric

    f = _pelican_data()["friction"]
    return opfric.DahlFriction(f["sigma0"], f["fc"], f["fv"])


def pel_obs(method: str = "exact") -> Any:
    """The paper's Dahl observer on the Pelican."""
    import opfric

    return opfric.DahlObserver(pel_dahl(), k0=_pelican_data()["experiment"]["k0"], method=method)


def pel_ctrl(compensation: Any = None, backend: str = "auto") -> Any:
    """A fresh resolved-acceleration controller on the Pelican, the paper's target set."""
    import opfric

    exp = _pelican_data()["experiment"]
    ctrl = opfric.ResolvedAccelerationController(
        pel_task(), kp=exp["kp"], kv=exp["kv"], compensation=compensation, backend=backend
    )
    ctrl.set_target(exp["target"], q_guess=_CACHE["pel_q0"])
    return ctrl


def ur5_ctrl(compensation: Any = None, orientation: str = "rpy", backend: str = "auto") -> Any:
    """A fresh pose controller on the ur5, target set."""
    import opfric

    task = ur5_task(orientation)
    ctrl = opfric.ResolvedAccelerationController(
        task, kp=60, kv=25, compensation=compensation, backend=backend
    )
    goal = _CACHE["ur5"].q_from_angles([0.5, -1.0, 1.1, -1.5, -1.2, 0.6])
    ctrl.set_target(task.output(goal), q_guess=goal)
    return ctrl


def ur5_dahl() -> Any:
    """A plausible Dahl friction for the ur5."""
    import opfric

    fc = np.array([3.0, 3.0, 2.0, 0.5, 0.5, 0.5])
    return opfric.DahlFriction(fc / 2e-3, fc, 0.2 * fc)


def _traj_small() -> Any:
    import opfric

    def build() -> Any:  # the NumPy paths: nothing to compile
        return opfric.simulate(
            _CACHE["pelican"],
            pel_ctrl(pel_obs(), "numpy"),
            friction=pel_dahl(),
            q0=_CACHE["pel_q0"],
            duration=0.02,
            backend="numpy",
        )

    return _cached("traj_small", build)


def _warm_up() -> None:
    """Compile the numba paths once, so that no call's timeout is spent compiling."""
    import opfric

    pelican = _CACHE["pelican"]
    ctrl = pel_ctrl(pel_obs())
    opfric.simulate(pelican, ctrl, friction=pel_dahl(), q0=_CACHE["pel_q0"], duration=0.002)


def namespace() -> dict[str, Any]:
    """The names a generated call may use (built once per worker)."""
    import pinocchio as pin

    import opfric
    from opfric.control import discrete_margins, observer_gains_for_rate
    from opfric.experiments import defaults

    ns: dict[str, Any] = {name: getattr(opfric, name) for name in opfric.__all__}
    pelican = _cached("pelican", lambda: opfric.load_robot("pelican"))
    ur5 = _cached("ur5", lambda: opfric.load_robot("ur5"))
    kinova = _cached("kinova", lambda: opfric.load_robot("kinova", tip="j2s6s200_end_effector"))
    z1 = _cached(
        "z1",
        lambda: opfric.load_robot(
            "z1",
            tip="link06",
            locked_joints={"joint4": 0.3, "joint5": -0.2, "joint6": 0.1, "jointGripper": 0.0},
        ),
    )
    exp = _pelican_data()["experiment"]
    _CACHE["pel_q0"] = opfric.PositionTask(pelican, axes="xz").inverse_kinematics(
        exp["start"], [0.5, 1.5]
    )
    ns.update(
        np=np,
        pin=pin,
        opfric=opfric,
        Path=Path,
        nan=math.nan,
        inf=math.inf,
        array=np.array,
        pelican=pelican,
        ur5=ur5,
        kinova=kinova,
        z1=z1,
        pel_q0=_CACHE["pel_q0"],
        ur5_q0=ur5.q_from_angles([0.2, -1.2, 1.4, -1.3, -1.4, 0.3]),
        observer_gains_for_rate=observer_gains_for_rate,
        discrete_margins=discrete_margins,
        default_friction=defaults.default_friction,
        default_task=defaults.default_task,
        default_start=defaults.default_start,
        default_target=defaults.default_target,
        lugre_from_dahl=defaults.lugre_from_dahl,
        traj_small=_traj_small(),
        tmp=str(_tmp()),
    )
    ns.update({name: obj for name, obj in globals().items() if name.startswith(("use_", "chk_"))})
    ns.update(
        rng=rng,
        tmp_path=tmp_path,
        urdf=urdf,
        npz=npz,
        pel_task=pel_task,
        ur5_task=ur5_task,
        pel_dahl=pel_dahl,
        pel_obs=pel_obs,
        pel_ctrl=pel_ctrl,
        ur5_ctrl=ur5_ctrl,
        ur5_dahl=ur5_dahl,
    )
    return ns


# --- helpers that use what a constructor accepted, and checks ---------------------------------


def _finite_or_wrong(what: str, arr: Any) -> None:
    if not np.all(np.isfinite(np.asarray(arr, dtype=float))):
        raise WrongResult(f"{what} is not finite: {np.asarray(arr).tolist()}")


def chk_robot(robot: Any, *, tip_given: bool = False) -> dict[str, Any]:
    """Checks of a loaded robot: positive masses, PSD inertias, a finite mass matrix at
    the neutral configuration, and (when no tip was given) a default tip that is not a
    finger of a gripper."""
    for i in range(1, robot.model.njoints):
        inertia = robot.model.inertias[i]
        mass, rot = float(inertia.mass), np.asarray(inertia.inertia)
        if not (np.isfinite(mass) and mass >= 0 and np.all(np.isfinite(rot))):
            raise WrongResult(f"accepted body {i} with mass {mass}")
        if np.linalg.eigvalsh(0.5 * (rot + rot.T)).min() < -1e-12:
            raise WrongResult(f"accepted body {i} with an inertia that is not PSD: {rot.tolist()}")
    q = robot.neutral()
    M = robot.mass_matrix(q)
    _finite_or_wrong("M(neutral)", M)
    finger_robot = all("finger" in name.lower() for name in robot.joint_names)
    if not tip_given and "finger" in robot.tip.lower() and not finger_robot:
        raise WrongResult(f"default tip {robot.tip!r} is a finger of the gripper")
    return {"nq": robot.nq, "nv": robot.nv, "tip": robot.tip}


def use_load(name: Any, **kwargs: Any) -> dict[str, Any]:
    """``load_robot(name, **kwargs)`` and :func:`chk_robot` on the result."""
    import opfric

    robot = opfric.load_robot(name, **kwargs)
    return chk_robot(robot, tip_given="tip" in kwargs)


def chk_q(result: Any, robot: Any, given: Any) -> Any:
    """``check_q`` returns the given numbers as a float vector of shape (nq,)."""
    if not isinstance(result, np.ndarray) or result.shape != (robot.nq,):
        raise WrongResult(f"check_q returned {type(result).__name__} {np.shape(result)}")
    if not np.allclose(result, np.asarray(given, dtype=float)):
        raise WrongResult("check_q changed the numbers")
    return result


def chk_frame_id(robot: Any, name: Any) -> int:
    """``frame_id(name)`` names the frame it returns."""
    fid = robot.frame_id(name)
    if robot.model.frames[fid].name != name:
        raise WrongResult(f"frame_id({name!r}) = {fid}, frame {robot.model.frames[fid].name!r}")
    return int(fid)


def chk_spd(M: Any) -> Any:
    """A symmetric positive-definite matrix."""
    _finite_or_wrong("matrix", M)
    if not np.allclose(M, M.T, atol=1e-9) or np.linalg.eigvalsh(M).min() <= 0:
        raise WrongResult("mass matrix not symmetric positive definite")
    return M


def chk_angles(robot: Any, angles: Any) -> Any:
    """``q_from_angles`` and ``angles_from_q`` are inverse (angles in (-pi, pi])."""
    q = robot.q_from_angles(angles)
    back = robot.angles_from_q(q)
    given = np.asarray(angles, dtype=float)
    if robot.nq == robot.nv:  # no continuous joint: no wrapping
        same = np.allclose(back, given, rtol=1e-12, atol=1e-12)
    else:
        resolution = 1e-9 + 8 * np.finfo(float).eps * float(np.abs(given).max())
        same = np.allclose(np.angle(np.exp(1j * (back - given))), 0.0, atol=resolution)
    if not same:
        raise WrongResult("angles_from_q(q_from_angles(a)) != a")
    return back


def chk_in_limits(robot: Any, q: Any) -> Any:
    """A random configuration lies within the joint limits (bounded joints)."""
    lower, upper = robot.position_limits
    bounded = (lower < upper) & np.isfinite(lower) & np.isfinite(upper)
    if robot.nq == robot.nv and np.any(
        (q < lower - 1e-12) & bounded | (q > upper + 1e-12) & bounded
    ):
        raise WrongResult(f"random configuration {q.tolist()} outside the limits")
    return q


def chk_jacobian(task: Any, q: Any) -> Any:
    """The task's analytical Jacobian against central differences of its output."""
    robot = task.robot
    J = task.jacobian(q)
    eps = 1e-6
    fd = np.empty_like(J)
    for k in range(robot.nv):
        dq = np.zeros(robot.nv)
        dq[k] = eps
        plus = task.output(robot.integrate(np.asarray(q, dtype=float), dq))
        minus = task.output(robot.integrate(np.asarray(q, dtype=float), -dq))
        fd[:, k] = task.error(plus, minus) / (2 * eps)
    if not np.allclose(J, fd, atol=1e-5 * max(1.0, np.abs(J).max())):
        raise WrongResult(f"Jacobian differs from finite differences by {np.abs(J - fd).max():.3g}")
    return J


def chk_ik(task: Any, y: Any, q_guess: Any = None, **kwargs: Any) -> Any:
    """Inverse kinematics returns a configuration whose output is the target."""
    q = task.inverse_kinematics(y, q_guess, **kwargs)
    try:
        tol = max(1e-6, 10 * float(kwargs.get("tol", 1e-10)))
    except (TypeError, ValueError, OverflowError):
        raise WrongResult(f"accepted tol = {kwargs['tol']!r}") from None
    miss = float(np.linalg.norm(task.error(np.asarray(y, dtype=float), task.output(q))))
    if not miss <= tol:
        raise WrongResult(f"inverse kinematics answer misses the target by {miss:.3g}")
    return q


def chk_rotation(task: Any) -> Any:
    """A rotation-vector task's reference is a proper rotation (det +1)."""
    ref = getattr(task, "reference", None)
    if ref is not None and not np.isclose(np.linalg.det(ref), 1.0, atol=1e-6):
        raise WrongResult(f"accepted a reference with determinant {np.linalg.det(ref):.3g}")
    return repr(task)


def use_friction(model: Any, seed: int = 0, scale: float = 1.0) -> dict[str, Any]:
    """Step a friction model over random held speeds; every result finite and the bristle
    deflection within ``max(|z|, presliding length)`` (the exact update's documented bound)."""
    r = np.random.default_rng(seed)
    n = model.n_joints
    z = model.initial_state()
    bound = getattr(model, "presliding_length", None)
    out: dict[str, Any] = {}
    for h in (1e-3, 0.0, 1.0, 1e-7):
        for v in (np.zeros(n), scale * r.normal(size=n), np.full(n, scale)):
            z_new = model.step(z, v, h)
            if bound is not None:
                limit = np.maximum(np.abs(z), bound) * (1 + 1e-9) + 1e-300
                if np.any(np.abs(z_new) > limit):
                    raise WrongResult(
                        f"step left the bound: |z| {np.abs(z_new).tolist()} > {limit.tolist()}"
                    )
            z = z_new
            out = {
                "z": z,
                "force": model.force(z, v),
                "rate": model.state_rate(z, v),
                "steady": model.steady_state(v),
            }
    return out


def use_comp(comp: Any, seed: int = 0, n: int = 2) -> Any:
    """Reset a compensation at rest, then three torque + advance steps."""
    r = np.random.default_rng(seed)
    nj = comp.n_joints or n
    comp.reset(np.zeros(nj))
    tau = np.zeros(nj)
    for _ in range(3):
        v = r.normal(size=nj)
        tau = comp.torque(v)
        comp.advance(v, r.normal(size=nj), 1e-3)
    return {"tau": tau, "z_hat": comp.z_hat}


def use_sensor(sensor: Any, robot: Any, seed: int = 0) -> Any:
    """Reset a sensor at a random state of ``robot``, then three measurements."""
    r = np.random.default_rng(seed)
    q = robot.random_configuration(r)
    v = r.normal(size=robot.nv)
    sensor.reset(robot, q, v, 1e-3)
    meas = (q, v)
    for _ in range(3):
        v = v + 0.01 * r.normal(size=robot.nv)
        q = robot.integrate(q, 1e-3 * v)
        meas = sensor.measure(q, v)
    return {"q": meas[0], "v": meas[1]}


def use_steps(ctrl: Any, q: Any, v: Any, n: int = 3) -> Any:
    """``n`` control steps at ``(q, v)`` after a reset there; the torques."""
    ctrl.reset(q, v)
    taus = [ctrl.step(np.asarray(q, dtype=float), np.asarray(v, dtype=float)) for _ in range(n)]
    return np.array(taus)


def chk_gains(ctrl: Any) -> Any:
    """Gains accepted by a controller are symmetric positive definite and finite."""
    for name in ("kp", "kv"):
        g = getattr(ctrl, name)
        _finite_or_wrong(name, g)
        if not np.allclose(g, g.T) or np.linalg.eigvalsh(g).min() <= 0:
            raise WrongResult(f"accepted {name} that is not SPD: {g.tolist()}")
    return repr(ctrl)


def chk_certificate(cert: Any) -> Any:
    """The observer rate c2 is positive, and alpha bounds are positive."""
    if not (np.isfinite(cert.c2) and cert.c2 > 0):
        raise WrongResult(f"certificate c2 = {cert.c2}")
    if not (cert.alpha_min > 0 and cert.alpha_max > 0):
        raise WrongResult(f"alpha_min {cert.alpha_min}, alpha_max {cert.alpha_max}")
    return dataclasses.asdict(cert)


def chk_positive(arr: Any) -> Any:
    """Every entry positive and finite."""
    _finite_or_wrong("result", arr)
    if np.any(np.asarray(arr) <= 0):
        raise WrongResult(f"non-positive entries {np.asarray(arr).tolist()}")
    return arr


def chk_sim(traj: Any, robot: Any) -> Any:
    """A complete run started inside the joint limits."""
    if traj.status != "complete":
        raise WrongResult(f"returned a trajectory with status {traj.status!r}")
    lower, upper = robot.position_limits
    q0 = traj.q[0]
    bounded = lower < upper
    if robot.nq == robot.nv and np.any(bounded & ((q0 < lower - 1e-9) | (q0 > upper + 1e-9))):
        raise WrongResult(f"ran from q0 = {q0.tolist()}, outside the joint limits")
    return traj


def use_traj(traj: Any) -> Any:
    """Use a constructed trajectory: metrics, error, duration, a save and a load."""
    import opfric

    metrics = traj.metrics()
    err = traj.error
    p = traj.save(tmp_path("use_traj.npz"))
    back = opfric.Trajectory.load(p)
    if len(back) != len(traj):
        raise WrongResult("saved and loaded trajectory differ in length")
    return {"metrics": metrics, "error": err, "duration": traj.duration}


def chk_roundtrip(traj: Any, path: Any) -> Any:
    """``save`` then ``load`` gives the same arrays."""
    import opfric

    p = traj.save(path)
    back = opfric.Trajectory.load(p)
    for name in ("t", "q", "v", "tau", "y", "z", "z_hat"):
        if not np.array_equal(getattr(back, name), getattr(traj, name)):
            raise WrongResult(f"{name} changed in a save/load round trip")
    return str(p)


def _tip_height(task: Any, y: Any) -> float | None:
    import opfric

    if isinstance(task, opfric.PoseTask):
        return float(y[2])
    axes = getattr(task, "axes", "")
    return float(y[axes.index("z")]) if "z" in axes else None


def _yaw_base(robot: Any) -> bool:
    """Whether the first joint turns about the world's vertical (an arm on a mounting plane)."""
    jac = robot.frame_terms(robot.neutral()).jacobian  # (6, nv)
    axis = jac[3:, 0]
    return bool(np.linalg.norm(axis) > 0.5 and abs(axis[2]) > 0.99 * np.linalg.norm(axis))


def use_defaults(robot: Any) -> dict[str, Any]:
    """The documented defaults of ``robot``: friction, task, start, target; on an arm with
    a yaw base, the target's tip must stay above its mounting plane (world z = 0)."""
    from opfric.experiments import defaults

    friction = defaults.default_friction(robot)
    task = defaults.default_task(robot)
    q0 = defaults.default_start(robot, task)
    y = defaults.default_target(robot, task, q0)
    z = _tip_height(task, y)
    if z is not None and z <= 0 and _yaw_base(robot):
        raise WrongResult(f"default target of {robot.name!r} has its tip at z = {z:.3g} m")
    return {"friction": friction.parameters, "q0": q0, "y": y}


# --- running one call ----------------------------------------------------------------------

# documented: NaN when not settled, without a motion (a constant target), without a limit
_NONFINITE_ALLOWED = {
    ("Metrics", "settling_time"),
    ("Metrics", "tracking_rms"),
    ("Metrics", "tracking_max"),
    ("Metrics", "joint_limit_time"),
}


def find_nonfinite(value: Any, path: str = "result", depth: int = 0) -> str | None:
    """Where the first NaN or infinity in a returned value is, or ``None``."""
    if depth > 6:
        return None
    if isinstance(value, bool | np.bool_ | str | bytes):
        return None
    if isinstance(value, float | np.floating | complex | np.complexfloating):
        return None if np.isfinite(value) else path
    if isinstance(value, np.ndarray):
        if value.dtype.kind in "fc" and not np.all(np.isfinite(value)):
            return path
        return None
    if isinstance(value, dict):
        for k, v in value.items():
            found = find_nonfinite(v, f"{path}[{k!r}]", depth + 1)
            if found:
                return found
        return None
    if isinstance(value, list | tuple):
        for i, v in enumerate(value[:1000]):
            found = find_nonfinite(v, f"{path}[{i}]", depth + 1)
            if found:
                return found
        return None
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        for f in dataclasses.fields(value):
            if (type(value).__name__, f.name) in _NONFINITE_ALLOWED:
                continue
            found = find_nonfinite(getattr(value, f.name), f"{path}.{f.name}", depth + 1)
            if found:
                return found
        return None
    parameters = getattr(value, "parameters", None)  # friction models
    if isinstance(parameters, dict):
        return find_nonfinite(parameters, f"{path}.parameters", depth + 1)
    return None


def _where(tb: Any) -> tuple[str, str]:
    """The last frame in opfric (or this script) and the innermost frame of a traceback."""
    frames = traceback.extract_tb(tb)
    src = str(HERE.parent / "src")
    own = [f for f in frames if f.filename.startswith(src) or "/opfric/" in f.filename]
    mine = [f for f in frames if f.filename == str(Path(__file__).resolve())]

    def fmt(f: traceback.FrameSummary) -> str:
        name = f.filename
        if "/opfric/" in name:
            name = "src/opfric/" + name.split("/opfric/", 1)[1]
        elif name.startswith(str(HERE.parent)):
            name = os.path.relpath(name, HERE.parent)
        return f"{name}:{f.lineno} ({f.name})"

    where = fmt(own[-1]) if own else (fmt(mine[-1]) if mine else "?")
    return where, fmt(frames[-1]) if frames else "?"


def run_call(code: str, ns: dict[str, Any], *, invalid: bool) -> dict[str, Any]:
    """Evaluate one generated call and classify its outcome (see the module docstring)."""
    from opfric import OpfricError

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            with np.errstate(all="warn"):
                result = eval(code, ns)  # the call is an expression over the fixtures
        except WrongResult as exc:
            return {"outcome": "wrong", "detail": str(exc)[:300]}
        except OpfricError as exc:
            return {"outcome": "opfric_error", "type": type(exc).__name__}
        except Exception as exc:
            where, inner = _where(exc.__traceback__)
            return {
                "outcome": "foreign",
                "type": type(exc).__name__,
                "where": where,
                "inner": inner,
                "detail": str(exc)[:300],
            }
    runtime = sorted(
        {w.category.__name__ for w in caught if issubclass(w.category, RuntimeWarning)}
    )
    bad = find_nonfinite(result)
    if bad:
        return {"outcome": "nonfinite", "detail": bad, "warnings": runtime}
    if invalid:
        return {"outcome": "wrong", "detail": "accepted an invalid argument", "warnings": runtime}
    return {"outcome": "ok", "warnings": runtime}


def worker_main(memory_gib: float) -> None:
    """Serve calls read as JSON lines on stdin; answer JSON lines on the original stdout."""
    limit = int(memory_gib * (1 << 30))
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    proto = os.fdopen(os.dup(1), "w", buffering=1)
    os.dup2(2, 1)  # anything the library or Pinocchio prints goes to stderr
    os.chdir(_tmp())
    ns = namespace()
    if os.environ.get("OPFRIC_FUZZ_WARM") == "1":
        _warm_up()
    proto.write(json.dumps({"ready": True}) + "\n")
    for line in sys.stdin:
        call = json.loads(line)
        answer = run_call(call["code"], ns, invalid=call["invalid"])
        answer["id"] = call["id"]
        proto.write(json.dumps(answer) + "\n")


# ======================================================================================
# Generator side: random and adversarial arguments, over families of calls
# ======================================================================================


class Arg(NamedTuple):
    """A generated argument: its code and whether it is valid (``None``: not judged)."""

    code: str
    valid: bool | None


class Call(NamedTuple):
    """A generated call: an expression over the fixtures, and whether it is invalid."""

    family: str
    code: str
    invalid: bool


_MARKS = {"+": True, "-": False, "?": None}


def opts(table: str) -> tuple[Arg, ...]:
    """Arguments from a table, one a line: ``+ code`` valid, ``- code`` invalid, ``? code``
    not judged (``{s}`` in the code is replaced by a seed when it is picked)."""
    rows = [line.strip() for line in table.strip().splitlines() if line.strip()]
    return tuple(Arg(row[1:].strip(), _MARKS[row[0]]) for row in rows)


TYPE_JUNK = opts("""
    - 'ab'
    - ''
    - 'a' * 5000
    - 10**400
    - -10**400
    - (1+2j)
    - [1+2j, 3.0]
    - [[1.0], [1.0, 2.0]]
    - [[]]
    - {}
    - {'a': 1}
    - object()
    - b'ab'
    - np.array(['a', 'b'])
    - np.array([1, None], dtype=object)
    - lambda: 0
    - (x for x in ())
    - [None, None]
    - ['1', 'x']
    - [10**400, 1.0]
    - Path('x')
    - pelican
    - np.zeros((2, 2, 2))
    - [[1.0, 2.0], [3.0]]
    - np.datetime64('2020-01-01')
""")
NONFINITE = ("nan", "inf", "-inf", "np.float64('nan')")
SCALAR_SPECIALS = ("True", "False", "np.array(2.0)", "'1.5'", "np.int64(3)", "2**63")


def _num(x: float) -> str:
    return repr(float(f"{x:.6g}"))


def _vec(values: Any) -> str:
    return "[" + ", ".join(_num(v) for v in values) + "]"


def _matrix(a: Any) -> str:
    return "[" + ", ".join(_vec(row) for row in a) + "]"


class Gen:
    """Argument generators over one seeded generator."""

    def __init__(self, seed: int) -> None:
        self.r = np.random.default_rng(seed)

    def pick(self, options: Any) -> Any:
        choice = options[int(self.r.integers(len(options)))]
        if isinstance(choice, Arg) and "{s}" in choice.code:
            return Arg(choice.code.replace("{s}", str(self.seed())), choice.valid)
        return choice

    def chance(self, p: float) -> bool:
        return bool(self.r.random() < p)

    def seed(self) -> int:
        return int(self.r.integers(1000))

    def junk(self, *, optional: bool = False) -> Arg:
        """A value of the wrong kind (or ``None``, valid when ``optional``)."""
        if self.chance(0.15):
            return Arg("None", optional)
        return Arg(self.pick(TYPE_JUNK).code, False)

    def positive_scalar(
        self, lo: float = 1e-4, hi: float = 10.0, *, optional: bool = False, zero_ok: bool = False
    ) -> Arg:
        """A number that must be > 0 (or >= 0 with ``zero_ok``)."""
        k = self.r.random()
        if k < 0.45:
            return Arg(_num(math.exp(self.r.uniform(math.log(lo), math.log(hi)))), True)
        if k < 0.55:
            return Arg("0", zero_ok)
        if k < 0.62:
            return Arg(_num(-self.r.uniform(0, hi)), False)
        if k < 0.72:
            return Arg(self.pick(NONFINITE), False)
        if k < 0.78:
            return Arg(self.pick(("1e300", "1e-300", "1e-12", "5e-324")), None)
        if k < 0.85:
            return Arg(self.pick(SCALAR_SPECIALS), None)
        return self.junk(optional=optional)

    def count(self, lo: int = 1, hi: int = 10, *, optional: bool = False) -> Arg:
        """An integer that must be in ``[lo, hi]`` (a number of joints, of substeps, ...)."""
        k = self.r.random()
        if k < 0.5:
            return Arg(str(int(self.r.integers(lo, hi + 1))), True)
        if k < 0.6:
            return Arg(str(lo - 1 - int(self.r.integers(3))), False)
        if k < 0.7:
            return Arg(self.pick(("2.5", "nan", "inf", "1e9")), False)
        if k < 0.8:
            return Arg(self.pick(("True", "np.int64(2)", "2.0", "'2'", "10**30")), None)
        return self.junk(optional=optional)

    def vector(
        self,
        n: int,
        lo: float,
        hi: float,
        *,
        sign: str = "any",
        scalar_ok: bool = True,
        optional: bool = False,
        free_length: bool = False,
    ) -> Arg:
        """``n`` numbers in ``[lo, hi]``; ``sign`` is ``any``, ``positive`` or ``nonneg``;
        with ``free_length`` any non-empty length is valid."""
        k = self.r.random()
        base = self.r.uniform(lo, hi, size=n)
        if sign != "any":
            base = np.abs(base) + (1e-3 * (hi - lo) if sign == "positive" else 0.0)
        if k < 0.4:
            return Arg(_vec(base), True)
        if k < 0.47:
            return Arg(_num(base[0]), scalar_ok)
        if k < 0.52:
            return Arg(f"np.array({_num(base[0])})", scalar_ok)
        if k < 0.6:
            m = self.pick([m for m in (0, 1, n - 1, n + 1, 2 * n) if m != n])
            values = np.abs(self.r.uniform(lo, hi, size=m)) if sign != "any" else None
            if values is None:
                values = self.r.uniform(lo, hi, size=m)
            elif sign == "positive":
                values = values + 1e-3 * (hi - lo)
            return Arg(_vec(values), free_length and m > 0 and None)
        if k < 0.68:
            bad = base.copy()
            bad[int(self.r.integers(n))] = self.pick((math.nan, math.inf, -math.inf))
            return Arg(_vec(bad), False)
        if k < 0.74 and sign != "any":
            bad = base.copy()
            bad[int(self.r.integers(n))] = 0.0 if sign == "positive" else -abs(bad[0]) - 1.0
            return Arg(_vec(bad), False)
        if k < 0.78:
            return Arg(f"[{_vec(base)}]", False)  # shape (1, n)
        if k < 0.82:
            return Arg(_vec(base * self.pick((1e300, 1e-300, 1e12))), None)
        if k < 0.85:
            return Arg("[" + ", ".join("True" for _ in range(n)) + "]", None)
        return self.junk(optional=optional)

    def q(
        self, robot: str, nq: int, nv: int, *, within_limits: bool = False, optional: bool = False
    ) -> Arg:
        """A configuration of fixture ``robot`` (``within_limits``: outside is invalid)."""
        k = self.r.random()
        if k < 0.45:
            return Arg(f"{robot}.random_configuration(rng({self.seed()}))", True)
        if k < 0.52:
            return Arg(f"{robot}.neutral()", True)
        if k < 0.58:
            outside = False if within_limits or nq != nv else None
            return Arg(f"{robot}.neutral() + {_num(self.r.uniform(4, 20))}", outside)
        if k < 0.64 and nq != nv:
            return Arg(_vec(self.r.uniform(-1, 1, size=nq)), False)  # no unit (cos, sin)
        if k < 0.7:
            m = self.pick([m for m in (0, 1, nv, nq + 1) if m != nq])
            return Arg(_vec(self.r.uniform(-1, 1, size=m)), False)
        if k < 0.76:
            bad = ["0.1"] * nq
            bad[int(self.r.integers(nq))] = self.pick(NONFINITE[:3])
            return Arg("[" + ", ".join(bad) + "]", False)
        if k < 0.8:
            return Arg(f"str({robot}.neutral().tolist())", False)
        return self.junk(optional=optional)

    def gain(self, n: int) -> Arg:
        """A gain: scalar, diagonal or matrix; symmetric positive definite is valid."""
        k = self.r.random()
        if k < 0.2:
            return Arg(_num(self.r.uniform(0.1, 100)), True)
        if k < 0.35:
            return Arg(_vec(self.r.uniform(0.1, 100, size=n)), True)
        if k < 0.45:
            a = self.r.normal(size=(n, n))
            return Arg(_matrix(a @ a.T + n * np.eye(n)), None)  # rounded: maybe not symmetric
        if k < 0.52:
            a = self.r.normal(size=(n, n)) + 5 * np.eye(n)
            a[0, -1] += 1.0
            return Arg(_matrix(a), False if n > 1 else None)
        if k < 0.76:
            return self.pick(GAIN_JUNK)
        if k < 0.8:
            return Arg(self.pick(SCALAR_SPECIALS), None)
        return self.junk()

    def choice(self, valid: tuple[str, ...], *, optional: bool = False) -> Arg:
        """A string option."""
        k = self.r.random()
        if k < 0.55:
            return Arg(repr(self.pick(valid)), True)
        if k < 0.7:
            v = self.pick(valid)
            return Arg(repr(self.pick((v.upper(), v + " ", v[::-1] + "x", "", "none"))), False)
        if k < 0.75:
            return Arg(repr(list(self.pick(valid))), False)
        return self.junk(optional=optional)


GAIN_JUNK = opts("""
    - -np.eye(2)
    - [[1], [1, 2]]
    - [[1.0, 2.0], [3.0]]
    - [[[1.0]]]
    - np.eye(3)
    - 0
    - -1.0
    - nan
    - inf
    - [0.0, 0.0]
    - [[1.0, nan], [nan, 1.0]]
""")


# --- families ------------------------------------------------------------------------------

ROBOTS = {  # fixture: (nq, nv, frames to use as names)
    "pelican": (2, 2, ("tip", "elbow", "link2", "universe")),
    "ur5": (6, 6, ("tool0", "wrist_3_link", "ee_link", "base_link")),
    "kinova": (9, 6, ("j2s6s200_end_effector", "j2s6s200_link_6")),
    "z1": (3, 3, ("link06", "link03")),
}
KNOWN_NAMES = (
    "pelican", "ur5", "ur10", "ur3", "kinova", "z1", "xarm7", "panda", "double_pendulum",
    "so100", "bravo7_no_ee", "finger_edu", "asr_twodof", "talos", "solo12", "romeo",
)  # fmt: skip
OTHER_NAMES = (
    "hector", "cassie", "iris", "UR5", "ur 5", "pelicna", "kinva", "", ".", "/dev/null",
    "/dev/zero", "/etc", "../../etc/passwd", "pelican.urdf", "x.urdf",
)  # fmt: skip
URDF_KINDS = opts("""
    + chain
    + prismatic
    + continuous
    + dynamics
    + random_axes
    ? mimic
    ? zero_mass
    ? triangle_inertia
    ? huge_effort
    ? negative_dynamics
    ? nan_dynamics
    - negative_mass
    - nan_mass
    - bad_inertia
    - nan_origin
    - floating
    - planar
    - duplicate
    - cycle
    - missing_parent
    - garbage
    - truncated
    - empty
    - not_xml
    - no_joints
""")
TIPS = opts("""
    ? 'tool0'
    - 'nope'
    - 3
    - ''
    + None
    - b'tip'
    ? 'l2'
    ? 'universe'
""")
LOCKS = opts("""
    ? ['j1']
    ? 'j1'
    ? 'elbow'
    ? {'j1': 0.3}
    - {'j1': nan}
    - {'j1': 'a'}
    - {'j1': [1, 2]}
    - ['nope']
    - 3
    - [3]
    ? {'j1': 1e300}
    ? None
    ? ['j1', 'j1']
""")
PACKAGE_DIRS = opts("""
    + [tmp]
    ? 'abc'
    - 3
    - [None]
""")


def _call(family: str, code: str, *args: Arg) -> Call:
    return Call(family, code, any(a.valid is False for a in args))


def fam_load(g: Gen) -> Call:
    """load_robot: names, files, tips, locked joints, package_dirs."""
    k = g.r.random()
    if k < 0.2:
        target = Arg(repr(g.pick(KNOWN_NAMES)), True)
    elif k < 0.35:
        name = g.pick(OTHER_NAMES)
        target = Arg(repr(name), None if name == "hector" else False)
    elif k < 0.7:
        kind = g.pick(URDF_KINDS)
        n = int(g.r.integers(2 if kind.code in ("cycle", "duplicate", "mimic") else 1, 8))
        target = Arg(f"urdf({kind.code!r}, {n})", kind.valid)
    elif k < 0.73:
        target = Arg(f"urdf('chain', {g.pick((1000, 5000))})", False)  # refuse, do not crash
    elif k < 0.8:
        target = Arg(f"urdf('chain', {g.pick((150, 250, 400))})", None)
    else:
        target = g.junk()
    args, parts = [target], [target.code]
    for keyword, table, p in (("tip", TIPS, 0.3), ("locked_joints", LOCKS, 0.3),
                              ("package_dirs", PACKAGE_DIRS, 0.1)):  # fmt: skip
        if g.chance(p):
            arg = g.pick(table)
            args.append(arg)
            parts.append(f"{keyword}={arg.code}")
    return _call("load", f"use_load({', '.join(parts)})", *args)


FRAME_JUNK = opts("""
    - 3
    - None
    - 'nope'
    - ''
    - b'tip'
    - ['tip']
    ? np.str_('tip')
    - 1.5
    - 'a' * 5000
""")
RNG_ARGS = opts("""
    + rng({s})
    - None
    - 3
    ? np.random
    - 'rng'
""")


def fam_robot(g: Gen) -> Call:
    """Robot methods with adversarial arguments."""
    name = g.pick(list(ROBOTS))
    nq, nv, frames = ROBOTS[name]
    k = g.r.random()
    if k < 0.15:
        q = g.q(name, nq, nv)
        return _call("robot", f"chk_q({name}.check_q({q.code}), {name}, {q.code})", q)
    if k < 0.25:
        v = g.vector(nv, -5, 5, scalar_ok=False)
        return _call("robot", f"{name}.check_v({v.code})", v)
    if k < 0.35:
        f = g.pick((*[Arg(repr(x), True) for x in frames], *FRAME_JUNK))
        return _call("robot", f"chk_frame_id({name}, {f.code})", f)
    if k < 0.45:
        q = g.q(name, nq, nv)
        return _call("robot", f"chk_spd({name}.mass_matrix({q.code}))", q)
    if k < 0.55:
        q, v = g.q(name, nq, nv), g.vector(nv, -5, 5, scalar_ok=False)
        method = g.pick(("coriolis_matrix", "nonlinear_effects"))
        return _call("robot", f"{name}.{method}({q.code}, {v.code})", q, v)
    if k < 0.62:
        q = g.q(name, nq, nv)
        return _call("robot", f"{name}.gravity({q.code})", q)
    if k < 0.72:
        a = g.vector(nv, -3, 3, scalar_ok=False)
        return _call("robot", f"chk_angles({name}, {a.code})", a)
    if k < 0.78:
        q = g.q(name, nq, nv)
        return _call("robot", f"{name}.angles_from_q({q.code})", q)
    if k < 0.88:
        r, m = g.pick(RNG_ARGS), g.positive_scalar(1e-3, 1.0, zero_ok=True)
        code = f"chk_in_limits({name}, {name}.random_configuration({r.code}, margin={m.code}))"
        return _call("robot", code, r, m)
    model = g.pick(opts(f"""
        + {name}.model
        - None
        - 'pelican'
        - 3
        - pin.Model()
        - {name}.data
    """))  # fmt: skip
    tip = g.pick((Arg("None", True), Arg(repr(frames[0]), True), *FRAME_JUNK[2:5]))
    code = f"chk_robot(Robot({model.code}, tip={tip.code}), tip_given=True)"
    return _call("robot", code, model, tip)


TASK_ROBOTS = opts("""
    + pelican
    ? ur5
    ? z1
    - None
    - 'pelican'
    - pel_dahl()
    - 3
""")
POSE_ROBOTS = opts("""
    + ur5
    + kinova
    - pelican
    - None
""")
REFERENCES = opts("""
    + np.eye(3)
    + None
    - np.diag([1.0, 1.0, -1.0])
    - -np.eye(3)
    - np.zeros((3, 3))
    - np.eye(4)
    + pin.utils.rpyToMatrix(0.1, 0.2, 0.3)
    - 'eye'
    - [[1, 0, 0], [0, 1, 0], [0, 0, nan]]
    - [[1, 0], [0, 1, 0]]
    ? np.eye(3) * (1 + 1e-12)
""")
FRAMES = opts("""
    + 'tip'
    - 'nope'
    - 3
    + None
""")


def _task_expr(g: Gen) -> tuple[str, str, int, int]:
    """A valid task on a fixture robot: (code, robot, nq, nv)."""
    name = g.pick(("pelican", "ur5", "kinova", "z1"))
    nq, nv, _ = ROBOTS[name]
    if nv == 6:
        return f"PoseTask({name}, orientation={g.pick(('rpy', 'rotvec'))!r})", name, nq, nv
    return f"PositionTask({name}, axes={'xz' if nv == 2 else 'xyz'!r})", name, nq, nv


def fam_tasks(g: Gen) -> Call:
    """Task constructors, outputs, Jacobians and inverse kinematics."""
    k = g.r.random()
    if k < 0.2:
        robot, axes = g.pick(TASK_ROBOTS), g.choice(("xz", "xy", "yz", "x", "xyz"))
        args, parts = [robot, axes], [robot.code, axes.code]
        if g.chance(0.3):
            args.append(g.pick(FRAMES))
            parts.append(f"frame={args[-1].code}")
        if g.chance(0.3):
            args.append(g.positive_scalar(10, 1e6))
            parts.append(f"max_condition={args[-1].code}")
        return _call("tasks", f"repr(PositionTask({', '.join(parts)}))", *args)
    if k < 0.35:
        robot, orient = g.pick(POSE_ROBOTS), g.choice(("rpy", "rotvec"))
        args, parts = [robot, orient], [robot.code, orient.code]
        if g.chance(0.5):
            ref = g.pick(REFERENCES)
            if "rotvec" not in orient.code and ref.code != "None":
                ref = Arg(ref.code, False)  # a reference is for rotvec only
            args.append(ref)
            parts.append(f"reference={ref.code}")
        return _call("tasks", f"chk_rotation(PoseTask({', '.join(parts)}))", *args)
    task, name, nq, nv = _task_expr(g)
    if k < 0.5:
        q = g.q(name, nq, nv)
        method = g.pick(("output", "jacobian", "check", "state"))
        return _call("tasks", f"{task}.{method}({q.code})", q)
    if k < 0.58:
        q = g.q(name, nq, nv)
        return _call("tasks", f"chk_jacobian({task}, {q.code})", q)
    if k < 0.66:
        q, v = g.q(name, nq, nv), g.vector(nv, -3, 3, scalar_ok=False)
        return _call("tasks", f"{task}.jacobian_dot({q.code}, {v.code})", q, v)
    if k < 0.72:
        y = g.vector(nv, -1, 1, scalar_ok=False)
        return _call("tasks", f"{task}.check_output({y.code})", y)
    if g.chance(0.6):  # inverse kinematics
        y = Arg(f"{task}.output({name}.random_configuration(rng({g.seed()})))", True)
    else:
        y = g.vector(nv, -1, 1, scalar_ok=False)
    guess = g.q(name, nq, nv, optional=True) if g.chance(0.5) else Arg("None", True)
    args, parts = [y, guess], [task, y.code, guess.code]
    if g.chance(0.3):
        args.append(g.positive_scalar(1e-12, 1e-4))
        parts.append(f"tol={args[-1].code}")
    if g.chance(0.3):
        args.append(g.count(1, 300))
        parts.append(f"max_iterations={args[-1].code}")
    return _call("tasks", f"chk_ik({', '.join(parts)})", *args)


EXTREMES = (1e300, 1e-300, 1e200, 1e-10, 1e12, 5e-324)


def fam_friction(g: Gen) -> Call:
    """Friction constructors, then their maths over random held speeds."""
    n = int(g.r.integers(1, 7))
    n_joints = None
    if g.chance(0.2):  # mostly the vectors' own length; otherwise anything
        count = g.count(1, 6, optional=True)
        n_joints = Arg(str(n), True) if g.chance(0.6) else Arg(count.code, count.valid and None)

    def par(lo: float, hi: float, sign: str) -> Arg:
        if g.chance(0.15):  # extreme but finite: the maths must stay finite, or refuse it
            return Arg(_num(g.pick(EXTREMES)), None)
        # vectors set the number of joints: a length is judged only against n_joints = n
        return g.vector(n, lo, hi, sign=sign, free_length=n_joints is None or not n_joints.valid)

    k = g.r.random()
    if k < 0.2:
        cls, args = "ViscousFriction", [par(0, 2, "nonneg")]
    elif k < 0.4:
        cls, args = "ViscousCoulombFriction", [par(0, 2, "nonneg"), par(0.1, 5, "positive")]
    elif k < 0.75:
        cls = "DahlFriction"
        args = [par(10, 1e5, "positive"), par(0.1, 5, "positive"), par(0, 2, "nonneg")]
    else:
        cls = "LuGreFriction"
        s0, s1, s2 = par(10, 1e5, "positive"), par(0, 1, "nonneg"), par(0, 2, "nonneg")
        fc, vs = par(0.1, 5, "positive"), par(1e-3, 1, "positive")
        fs = Arg(f"np.multiply({fc.code}, {_num(g.r.uniform(1, 2))})", True)
        if fc.valid is not True or g.chance(0.2):
            other = g.vector(n, 0, 5, sign="nonneg")
            fs = Arg(other.code, None if other.valid else other.valid)  # fs < fc is invalid
        args = [s0, s1, s2, fc, fs, vs]
    parts = [a.code for a in args]
    if n_joints is not None:
        args.append(n_joints)
        parts.append(f"n_joints={n_joints.code}")
    scale = g.pick(("1.0", "1e-6", "100.0", "1e6"))
    return _call("friction", f"use_friction({cls}({', '.join(parts)}), {g.seed()}, {scale})", *args)


SEEDS = opts("""
    + 0
    + 12345
    + None
    - -1
    - 2.5
    - 'a'
    - nan
    + 10**30
    ? True
    ? [1, 2]
    - -10**30
""")


def fam_sensors(g: Gen) -> Call:
    """Sensors: constructor options, then a reset and measurements on a robot."""
    robot = g.pick(("pelican", "ur5", "kinova"))
    if g.chance(0.1):
        return _call("sensors", f"use_sensor(IdealSensor(), {robot}, {g.seed()})")
    args: list[Arg] = []
    parts: list[str] = []
    if g.chance(0.7):
        args.append(g.positive_scalar(100, 1e7))
        parts.append(args[-1].code)
    for keyword, make, p in (
        ("velocity", lambda: g.choice(("backward", "filtered")), 0.4),
        ("cutoff_hz", lambda: g.positive_scalar(0.1, 1000), 0.4),
        ("noise_counts", lambda: g.positive_scalar(0.01, 5, zero_ok=True), 0.4),
        ("seed", lambda: g.pick(SEEDS), 0.5),
    ):
        if g.chance(p):
            args.append(make())
            parts.append(f"{keyword}={args[-1].code}")
    code = f"use_sensor(EncoderSensor({', '.join(parts)}), {robot}, {g.seed()})"
    return _call("sensors", code, *args)


DEFAULT_ARMS = (
    "pelican", "ur5", "ur10", "kinova", "z1", "so100", "bravo7_no_ee", "finger_edu",
    "double_pendulum", "asr_twodof", "xarm7", "panda",
)  # fmt: skip


def fam_defaults(g: Gen) -> Call:
    """The documented defaults (friction, task, start, target) on many arms."""
    k = g.r.random()
    if k < 0.5:
        name = g.pick(DEFAULT_ARMS)
        robot = name if name in ("pelican", "ur5", "kinova") else f"opfric.load_robot({name!r})"
    elif k < 0.8:
        kind = g.pick(("chain", "prismatic", "continuous", "random_axes", "dynamics"))
        robot = f"opfric.load_robot(urdf({kind!r}, {g.pick((2, 3, 6))}, {g.seed()}))"
    else:
        robot = f"opfric.load_robot(urdf('chain', {g.pick((2, 3))}, {g.seed()}), tip='tool0')"
    return _call("defaults", f"use_defaults({robot})")


COMPENSATIONS = opts("""
    + None
    + NoCompensation()
    + pel_obs()
    + pel_obs('euler')
    + ViscousCompensation([0.5, 0.1])
    + ViscousCoulombCompensation([0.5, 0.1], [1.5, 0.5])
    + LuGreObserver(lugre_from_dahl(pel_dahl()), [0.0075, 0.0025])
""")
BAD_COMPENSATIONS = opts("""
    - pel_dahl()
    - 'dahl'
    - ViscousCompensation([1, 1, 1])
    - 3
""")
DAHL_ARGS = opts("""
    + pel_dahl()
    - None
    - 'dahl'
    - ViscousFriction([0.5, 0.1])
    - pel_obs()
    - lugre_from_dahl(pel_dahl())
""")
LUGRE_ARGS = opts("""
    + lugre_from_dahl(pel_dahl())
    - pel_dahl()
    - None
    - 3
""")


def fam_compensation(g: Gen) -> Call:
    """Compensation constructors, then reset/torque/advance."""
    n = int(g.r.integers(1, 7))
    k = g.r.random()
    if k < 0.15:
        fv = g.vector(n, 0, 2, sign="nonneg", free_length=True)
        return _call("compensation", f"use_comp(ViscousCompensation({fv.code}), {g.seed()})", fv)
    if k < 0.3:
        fv = g.vector(n, 0, 2, sign="nonneg", free_length=True)
        fc = g.vector(n, 0.1, 5, sign="positive", free_length=True)
        code = f"use_comp(ViscousCoulombCompensation({fv.code}, {fc.code}), {g.seed()})"
        return _call("compensation", code, fv, fc)
    if k < 0.65:
        dahl, k0 = g.pick(DAHL_ARGS), g.vector(2, 1e-4, 1e-2, sign="positive")
        method = g.choice(("exact", "euler")) if g.chance(0.3) else Arg("'exact'", True)
        code = f"use_comp(DahlObserver({dahl.code}, {k0.code}, method={method.code}), {g.seed()})"
        return _call("compensation", code, dahl, k0, method)
    if k < 0.8:
        lugre, k0 = g.pick(LUGRE_ARGS), g.vector(2, 1e-4, 1e-2, sign="positive")
        code = f"use_comp(LuGreObserver({lugre.code}, {k0.code}), {g.seed()})"
        return _call("compensation", code, lugre, k0)
    comp = g.pick(COMPENSATIONS[1:]).code
    v = g.vector(2, -3, 3, scalar_ok=False)
    z = g.vector(2, -1e-3, 1e-3, scalar_ok=False, optional=True)
    if "Observer" not in comp and "obs" not in comp:  # no state: a (2,) estimate is wrong
        z = Arg(z.code, None if z.valid is not True else z.code == "None" or None)
    return _call("compensation", f"{comp}.reset({v.code}, {z.code})", v, z)


CONTROLLER_TASKS = opts("""
    + pel_task()
    - None
    - pelican
    - pel_dahl()
    - 'xz'
""")
PELICAN_CONTROLLERS = (
    "pel_ctrl(pel_obs())", "pel_ctrl()", "pel_ctrl(pel_obs(), 'numpy')",
    "pel_ctrl(ViscousCoulombCompensation([0.5, 0.1], [1.5, 0.5]))",
)  # fmt: skip
STEP_STATES_PELICAN = (
    "pelican.random_configuration(rng({s}))", "pelican.neutral()", "pel_q0",
    "np.array([0.0, 1e-9])",
)  # fmt: skip
STEP_STATES_UR5 = (
    "ur5.random_configuration(rng({s}))", "ur5.neutral()", "ur5_q0",
    "ur5.q_from_angles([0, -1.0, 1.0, 1.5707963, 0.3, 0])",
)  # fmt: skip


def fam_controller(g: Gen) -> Call:
    """Controller constructors, targets, resets and steps."""
    k = g.r.random()
    if k < 0.3:
        task, kp, kv = g.pick(CONTROLLER_TASKS), g.gain(2), g.gain(2)
        comp = g.pick((*COMPENSATIONS, *BAD_COMPENSATIONS))
        dt = g.positive_scalar(1e-5, 1e-2)
        law = g.pick(("ResolvedAccelerationController", "TransposeJacobianController"))
        args = [task, kp, kv, comp, dt]
        parts = [task.code, f"kp={kp.code}", f"kv={kv.code}", f"compensation={comp.code}"]
        parts.append(f"dt={dt.code}")
        if law == "ResolvedAccelerationController" and g.chance(0.3):
            args.append(g.choice(("auto", "numba", "numpy")))
            parts.append(f"backend={args[-1].code}")
        return _call("controller", f"chk_gains({law}({', '.join(parts)}))", *args)
    ctrl = g.pick(PELICAN_CONTROLLERS)
    if k < 0.45:
        if g.chance(0.5):
            y = Arg(f"pel_task().output(pelican.random_configuration(rng({g.seed()})))", True)
        else:
            y = g.vector(2, -0.5, 0.5, scalar_ok=False)
        guess = g.q("pelican", 2, 2, optional=True) if g.chance(0.4) else Arg("None", True)
        return _call("controller", f"{ctrl}.set_target({y.code}, q_guess={guess.code})", y, guess)
    if k < 0.6:
        q = g.q("pelican", 2, 2)
        v = g.vector(2, -3, 3, scalar_ok=False, optional=True)
        z = g.vector(2, -1e-3, 1e-3, scalar_ok=False, optional=True)
        if "obs" not in ctrl:  # a compensation without state takes no (2,) estimate
            z = Arg(z.code, None if z.valid is not True else z.code == "None" or None)
        return _call("controller", f"{ctrl}.reset({q.code}, {v.code}, z_hat0={z.code})", q, v, z)
    # steps from well-formed states (the real-time path validates nothing by design)
    if g.chance(0.7):
        q = g.pick(STEP_STATES_PELICAN).replace("{s}", str(g.seed()))
        v = _vec(g.r.normal(size=2) * g.pick((0.0, 1.0, 100.0)))
        return _call("controller", f"use_steps({ctrl}, {q}, {v})")
    comp = g.pick(
        ("None", "DahlObserver(ur5_dahl(), 0.05)", "ViscousCompensation(0.5, n_joints=6)")
    )
    factory = f"ur5_ctrl({comp}, {g.pick(('rpy', 'rotvec'))!r}, {g.pick(('auto', 'numpy'))!r})"
    q = g.pick(STEP_STATES_UR5).replace("{s}", str(g.seed()))
    v = _vec(g.r.normal(size=6) * g.pick((0.0, 1.0)))
    return _call("controller", f"use_steps({factory}, {q}, {v})")


CERT_CONTROLLERS = opts("""
    + pel_ctrl(pel_obs())
    ? pel_ctrl()
    - None
    - pel_task()
    - 'ctrl'
""")
CERT_FRICTIONS = opts("""
    + pel_dahl()
    + None
    - ViscousFriction([0.5, 0.1])
    - 'dahl'
    - DahlFriction(1000, 1, 0, n_joints=3)
""")


def fam_certificate(g: Gen) -> Call:
    """certificate, observer_gains_for_rate and discrete_margins."""
    k = g.r.random()
    q = g.q("pelican", 2, 2)
    if k < 0.55:
        ctrl = g.pick(CERT_CONTROLLERS)
        args, parts = [ctrl, q], [ctrl.code, q.code]
        for keyword, make in (
            ("alpha", lambda: g.positive_scalar(1e-3, 1e3, optional=True)),
            ("friction", lambda: g.pick(CERT_FRICTIONS)),
            ("k0", lambda: g.vector(2, 1e-4, 1e-2, sign="positive", optional=True)),
        ):
            if g.chance(0.4):
                args.append(make())
                parts.append(f"{keyword}={args[-1].code}")
        return _call("certificate", f"chk_certificate(certificate({', '.join(parts)}))", *args)
    if k < 0.8:
        s0, rate = g.vector(2, 10, 1e4, sign="positive"), g.positive_scalar(0.1, 1000)
        code = (
            f"chk_positive(observer_gains_for_rate(pelican, {q.code}, {s0.code}, rate={rate.code}))"
        )
        return _call("certificate", code, q, s0, rate)
    ctrl = g.pick(CERT_CONTROLLERS[:3])
    return _call("certificate", f"discrete_margins({ctrl.code}, {q.code})", ctrl, q)


SIM_FRICTIONS = (
    "pel_dahl()", "ViscousFriction([0.5, 0.1])", "ViscousCoulombFriction([0.5, 0.1], [1.5, 0.5])",
    "ViscousCoulombFriction([0.5, 0.1], [55, 55])", "lugre_from_dahl(pel_dahl())",
)  # fmt: skip
SIM_TABLES = {
    "robot": opts("""
        - ur5
        - None
        - 'pelican'
    """),
    "controller": opts("""
        - None
        - pel_dahl()
        - 'ctrl'
        - ur5_ctrl()
        - pel_task()
    """),
    "friction": opts("""
        - None
        - 'dahl'
        - pel_obs()
        - ViscousFriction(0.1, n_joints=3)
        - 3
    """),
    "sensor": opts("""
        + IdealSensor()
        + EncoderSensor()
        + None
        - 'ideal'
        - pel_dahl()
        - EncoderSensor(seed=-1)
        - 3
    """),
    "torque_limit": opts("""
        + True
        + False
        ? 'yes'
        ? None
        ? nan
    """),
    "out": opts("""
        + tmp_path('sim_{s}.npz')
        - '/dev/full'
        - '/proc/x.npz'
        - tmp
        - ''
        - 3
        + None
        + tmp_path('a/b/c.npz')
    """),
}
SIM_TABLES["check_singularity"] = SIM_TABLES["torque_limit"]
SIM_FIELDS = (
    "robot", "controller", "friction", "q0", "duration", "v0", "z0", "sensor", "substeps",
    "integrator", "backend", "torque_limit", "max_speed", "check_singularity", "out",
)  # fmt: skip


def fam_simulate(g: Gen) -> Call:
    """simulate from a valid Pelican (or ur5) run, one to three arguments replaced."""
    if g.chance(0.1):
        comp = g.pick(("None", "DahlObserver(ur5_dahl(), 0.05)"))
        duration = _num(g.r.uniform(0.002, 0.01))
        code = (
            f"simulate(ur5, ur5_ctrl({comp}), friction=ur5_dahl(), q0=ur5_q0, duration={duration})"
        )
        return _call("simulate", f"chk_sim({code}, ur5)")
    kw: dict[str, Arg] = {
        "robot": Arg("pelican", True),
        "controller": Arg(f"pel_ctrl({g.pick(COMPENSATIONS).code})", True),
        "friction": Arg(g.pick(SIM_FRICTIONS), True),
        "q0": Arg("pel_q0", True),
        "duration": Arg(_num(g.r.uniform(0.001, 0.03)), True),
    }
    for _ in range(int(g.r.integers(1, 4))):
        field = g.pick(SIM_FIELDS)
        if field in SIM_TABLES:
            kw[field] = g.pick(SIM_TABLES[field])
        elif field == "q0":
            kw["q0"] = g.q("pelican", 2, 2, within_limits=True)
        elif field == "duration":
            d = g.positive_scalar(1e-4, 0.03)
            kw["duration"] = Arg(d.code, False if d.code in ("1e300", "2**63") else d.valid)
        elif field in ("v0", "z0"):
            scale = 3 if field == "v0" else 1e-3
            kw[field] = g.vector(2, -scale, scale, scalar_ok=False, optional=True)
            z0 = kw[field]
            if field == "z0" and "Viscous" in kw["friction"].code and z0.code != "None":
                kw[field] = Arg(z0.code, None if z0.valid is False else False)  # no state
        elif field == "substeps":
            kw["substeps"] = g.count(1, 8)
        elif field == "integrator":
            kw["integrator"] = g.choice(("splitting", "radau"))
        elif field == "backend":
            kw["backend"] = g.choice(("auto", "numba", "numpy"))
        else:
            kw["max_speed"] = g.positive_scalar(1, 1e4)
    if "radau" in kw.get("integrator", Arg("", True)).code:
        kw["duration"] = Arg("0.002", True)  # the reference integrator is slow
    robot, ctrl = kw.pop("robot"), kw.pop("controller")
    rest = ", ".join(f"{key}={a.code}" for key, a in kw.items())
    code = f"chk_sim(simulate({robot.code}, {ctrl.code}, {rest}), pelican)"
    return _call("simulate", code, robot, ctrl, *kw.values())


NPZ_KINDS = opts("""
    + valid
    - truncated
    - flipped
    - empty
    - garbage
    - not_opfric
    - version_str
    - version_2
    - settings_list
    - meta_not_json
    - format
    - meta_2d
    - t_0d
    - rows
    ? nan_values
    - strings
    - bomb
""")
LOAD_PATHS = opts("""
    - None
    - 3
    - ''
    - tmp
    - '/dev/zero'
    - 'nope.npz'
""")
SAVE_PATHS = opts("""
    + tmp_path('t{s}.npz')
    - '/dev/full'
    - '/proc/x.npz'
    - tmp
    - ''
    - None
    - 3
    - tmp_path('a' * 300 + '.npz')
    + tmp_path('sub{s}/x.npz')
""")
SETTINGS = opts("""
    + {}
    - [1, 2]
    - None
    - 'x'
""")
TRAJ_FIELDS = ("t", "q", "v", "tau", "y", "y_desired", "z", "z_hat", "saturated")


def fam_trajectory(g: Gen) -> Call:
    """Trajectory: the constructor, load (corrupted files), metrics, save."""
    k = g.r.random()
    if k < 0.35:
        kind = g.pick(NPZ_KINDS)
        if kind.code == "bomb" and not g.chance(0.1):  # slow to write and to refuse
            kind = Arg("flipped", False)
        path = g.pick(LOAD_PATHS) if g.chance(0.15) else Arg(f"npz({kind.code!r})", kind.valid)
        return _call("trajectory", f"use_traj(Trajectory.load({path.code}))", path)
    if k < 0.6:
        fields = {f: f"traj_small.{f}" for f in TRAJ_FIELDS}
        replaced: dict[str, Arg] = {}
        for _ in range(int(g.r.integers(1, 3))):
            name = g.pick(TRAJ_FIELDS)
            column = f"traj_small.{name}"
            replaced[name] = g.pick((
                g.junk(), Arg(f"{column}[:-1]", False), Arg(f"{column}[0]", False),
                Arg(f"{column} * nan", False if name != "saturated" else None),
                Arg(f"{column}.T", name == "t"),  # t is 1-D: .T is t
            ))  # fmt: skip
            fields[name] = replaced[name].code
        bad = list(replaced.values())  # a field replaced twice keeps its last value
        parts = [f"{key}={value}" for key, value in fields.items()]
        if g.chance(0.3):
            bad.append(g.pick(SETTINGS))
            parts.append(f"settings={bad[-1].code}")
        return _call("trajectory", f"use_traj(Trajectory({', '.join(parts)}))", *bad)
    if k < 0.8:
        w, b = g.positive_scalar(1e-3, 0.02), g.positive_scalar(1e-6, 1.0)
        w = Arg(w.code, None) if w.code == "inf" else w  # the whole run
        return _call("trajectory", f"traj_small.metrics(window={w.code}, band={b.code})", w, b)
    path = g.pick(SAVE_PATHS)
    return _call("trajectory", f"chk_roundtrip(traj_small, {path.code})", path)


FAMILIES: dict[str, tuple[float, Callable[[Gen], Call]]] = {
    "load": (8, fam_load),
    "robot": (14, fam_robot),
    "tasks": (14, fam_tasks),
    "friction": (12, fam_friction),
    "sensors": (5, fam_sensors),
    "defaults": (3, fam_defaults),
    "compensation": (8, fam_compensation),
    "controller": (12, fam_controller),
    "certificate": (6, fam_certificate),
    "simulate": (10, fam_simulate),
    "trajectory": (8, fam_trajectory),
}


def generate(n_calls: int, seed: int, families: list[str]) -> list[Call]:
    """The seeded list of calls (independent of their outcomes)."""
    g = Gen(seed)
    weights = np.array([FAMILIES[f][0] for f in families], dtype=float)
    picks = g.r.choice(len(families), size=n_calls, p=weights / weights.sum())
    return [FAMILIES[families[int(i)]][1](g) for i in picks]


# ======================================================================================
# Main side: the worker pool of one, timeouts, counts, the JSON report
# ======================================================================================


class Worker:
    """One worker subprocess (started, restarted and killed by its own pid only)."""

    def __init__(self, memory_gib: float, tmp: Path, log: Path, *, warm: bool) -> None:
        self.memory_gib, self.tmp, self.log, self.warm = memory_gib, tmp, log, warm
        self.proc: subprocess.Popen[str] | None = None
        self.starts = 0

    def start(self) -> None:
        env = {
            **os.environ,
            "OPFRIC_FUZZ_TMP": str(self.tmp),
            "OPFRIC_FUZZ_WARM": "1" if self.warm else "0",
            "PYTHONWARNINGS": "ignore",
        }
        with self.log.open("a") as log:
            self.proc = subprocess.Popen(
                [
                    sys.executable,
                    str(Path(__file__).resolve()),
                    "--worker",
                    "--memory-gib",
                    str(self.memory_gib),
                ],
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                stderr=log,
                text=True,
                env=env,
                bufsize=1,
            )
        self.starts += 1
        line = self._readline(300.0)
        if line is None or not json.loads(line).get("ready"):
            self.stop()
            tail = self.log.read_text(errors="replace")[-3000:]
            raise RuntimeError(f"the fuzz worker did not start:\n{tail}")

    def stop(self) -> int | None:
        if self.proc is None:
            return None
        if self.proc.poll() is None:
            self.proc.kill()
        code = self.proc.wait()
        self.proc = None
        return code

    def _readline(self, timeout: float) -> str | None:
        """One answer line; ``None`` on a timeout or when the worker has exited (EOF)."""
        assert self.proc is not None and self.proc.stdout is not None
        ready, _, _ = select.select([self.proc.stdout], [], [], timeout)
        if not ready:
            return None
        line = self.proc.stdout.readline()
        if not line:  # EOF: the worker is dying; let it finish so that poll() sees it
            with contextlib.suppress(subprocess.TimeoutExpired):
                self.proc.wait(timeout=30)
        return line or None

    def run(self, index: int, call: Call, timeout: float) -> dict[str, Any]:
        if self.proc is None:
            self.start()
        assert self.proc is not None and self.proc.stdin is not None
        try:
            self.proc.stdin.write(
                json.dumps({"id": index, "code": call.code, "invalid": call.invalid}) + "\n"
            )
            self.proc.stdin.flush()
        except BrokenPipeError:
            pass
        line = self._readline(timeout)
        if line is None:
            alive = self.proc.poll() is None
            code = self.stop()
            if alive:
                return {"outcome": "hang", "detail": f"no answer in {timeout:g} s"}
            name = signal.Signals(-code).name if code is not None and code < 0 else f"exit {code}"
            return {"outcome": "crash", "detail": name}
        return dict(json.loads(line))


def summarize(
    calls: list[Call], answers: list[dict[str, Any]], seed: int, elapsed: float
) -> dict[str, Any]:
    """Counts by outcome and family, failures grouped with their shortest reproducer."""
    counts = Counter(a["outcome"] for a in answers)
    by_family: dict[str, Counter[str]] = {}
    groups: dict[tuple[str, ...], dict[str, Any]] = {}
    by_file: Counter[str] = Counter()
    for call, a in zip(calls, answers, strict=True):
        by_family.setdefault(call.family, Counter())[a["outcome"]] += 1
        outcome = a["outcome"]
        if outcome in ("ok", "opfric_error"):
            continue
        if outcome == "foreign":
            key: tuple[str, ...] = (outcome, a["type"], a["where"])
            by_file[a["where"].rsplit(":", 1)[0]] += 1
        elif outcome in ("nonfinite", "wrong"):
            key = (outcome, call.family, call.code.split("(", 1)[0], a.get("detail", "")[:60])
        else:
            key = (outcome, call.family, call.code[:40])
        grp = groups.setdefault(
            key,
            {
                "outcome": outcome,
                "count": 0,
                "family": call.family,
                **{k: a[k] for k in ("type", "where", "inner") if k in a},
                "reproducer": None,
            },
        )
        grp["count"] += 1
        if grp["reproducer"] is None or len(call.code) < len(grp["reproducer"]):
            grp["reproducer"], grp["detail"] = call.code, a.get("detail", "")
    listed = sorted(groups.values(), key=lambda x: (x["outcome"], -x["count"]))
    return {
        "seed": seed,
        "calls": len(answers),
        "seconds": round(elapsed, 1),
        "counts": {o: counts.get(o, 0) for o in OUTCOMES},
        "by_family": {f: {o: c.get(o, 0) for o in OUTCOMES} for f, c in sorted(by_family.items())},
        "foreign_by_file": dict(by_file.most_common()),
        "failures": listed,
    }


def _progress(done: int, total: int, counts: Counter[str], start: float) -> None:
    parts = " ".join(f"{o} {counts.get(o, 0)}" for o in OUTCOMES)
    rate = done / max(time.monotonic() - start, 1e-9)
    print(f"[fuzz] {done}/{total} ({rate:.0f}/s) {parts}", file=sys.stderr, flush=True)


def fuzz(
    n_calls: int,
    seed: int,
    *,
    families: list[str] | None = None,
    timeout: float = 10.0,
    memory_gib: float = 4.0,
    progress: bool = True,
) -> dict[str, Any]:
    """Generate and run ``n_calls`` calls; the summary (see :func:`summarize`)."""
    families = families or list(FAMILIES)
    calls = generate(n_calls, seed, families)
    tmp = Path(tempfile.mkdtemp(prefix="opfric-fuzz-"))
    compiled = {"compensation", "controller", "certificate", "simulate", "trajectory"}
    worker = Worker(memory_gib, tmp, tmp / "worker.log", warm=bool(compiled & set(families)))
    answers: list[dict[str, Any]] = []
    counts: Counter[str] = Counter()
    start = last = time.monotonic()
    try:
        for i, call in enumerate(calls):
            answer = worker.run(i, call, timeout)
            answers.append(answer)
            counts[answer["outcome"]] += 1
            if progress and (time.monotonic() - last > 10 or i + 1 == n_calls):
                _progress(i + 1, n_calls, counts, start)
                last = time.monotonic()
    except KeyboardInterrupt:
        print(f"[fuzz] interrupted after {len(answers)} calls", file=sys.stderr)
        calls = calls[: len(answers)]
    finally:
        worker.stop()
        shutil.rmtree(tmp, ignore_errors=True)
    summary = summarize(calls, answers, seed, time.monotonic() - start)
    summary["worker_starts"] = worker.starts
    return summary


def repro(code: str) -> int:
    """Run one call in this process and print its outcome (and traceback, if any)."""
    tmp = Path(tempfile.mkdtemp(prefix="opfric-fuzz-"))
    os.environ["OPFRIC_FUZZ_TMP"] = str(tmp)
    ns = namespace()
    try:
        result = eval(code, ns)
    except Exception:
        traceback.print_exc()
        return 1
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print(repr(result)[:2000])
    print("non-finite at:", find_nonfinite(result))
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=1000, help="number of calls (default 1000)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the generator (default 0)")
    parser.add_argument("--json", type=Path, help="write the summary there")
    parser.add_argument("--families", help=f"comma-separated subset of {','.join(FAMILIES)}")
    parser.add_argument("--timeout", type=float, default=10.0, help="seconds per call (default 10)")
    parser.add_argument(
        "--memory-gib", type=float, default=4.0, help="worker address space (default 4)"
    )
    parser.add_argument("--repro", help="run one call in-process and show its traceback")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        worker_main(args.memory_gib)
        return 0
    if args.repro:
        return repro(args.repro)
    families = args.families.split(",") if args.families else None
    unknown = sorted(set(families or []) - set(FAMILIES))
    if unknown:
        parser.error(f"unknown families {unknown}; choose from {sorted(FAMILIES)}")
    summary = fuzz(
        args.calls, args.seed, families=families, timeout=args.timeout, memory_gib=args.memory_gib
    )
    text = json.dumps(summary, indent=1)
    if args.json:
        args.json.write_text(text + "\n")
    print(json.dumps({"counts": summary["counts"], "by_family": summary["by_family"]}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
