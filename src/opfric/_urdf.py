"""What a URDF file must satisfy before Pinocchio parses it, and the physics of the result.

Pinocchio's URDF parser (urdfdom) accepts files that describe no physical arm, or fails
on them in ways that cannot be caught:

- a ``nan`` mass is reported on stderr and the link silently becomes massless; a negative
  mass, a non-positive-definite inertia or a NaN joint origin loads without a word;
- a joint that is its own parent, or a cycle, loads as some other tree;
- a chain of about 4,000 joints overflows the parser's stack (a segmentation fault), and
  Pinocchio's data for ``nv`` joints takes memory growing as ``nv**3`` (0.5 GB at 200
  joints, out of memory at 1,000).

:func:`check_urdf` reads the file with the standard library's XML parser first and refuses
all of these with a :class:`~opfric.exceptions.URDFError` naming the element; the number of
``<joint>`` elements is bounded by ``max_joints`` (:data:`MAX_JOINTS` by default: the
largest description of example-robot-data, tiago_dual, has 129). :func:`check_model` checks
the same physics on a built ``pin.Model`` (for models that come from elsewhere).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin

from .exceptions import URDFError

#: the default limit on a description's joints (``<joint>`` elements, and nv)
MAX_JOINTS = 200
_INERTIA_KEYS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
_MOVING = {"revolute", "continuous", "prismatic", "floating", "planar"}


def _local(tag: str) -> str:
    return tag.rsplit("}", 1)[-1]  # without an XML namespace


def _children(element: ET.Element, name: str) -> list[ET.Element]:
    return [e for e in element if _local(e.tag) == name]


def _numbers(path: str, where: str, text: str | None, count: int) -> list[float]:
    """The ``count`` numbers of an attribute, finite (a missing attribute reads as zeros)."""
    if text is None:
        return [0.0] * count
    try:
        values = [float(x) for x in text.split()]
    except ValueError:
        raise URDFError(path, f"{where} = {text!r} is not numbers") from None
    if len(values) != count or not all(math.isfinite(v) for v in values):
        expected = "a finite number" if count == 1 else f"{count} finite numbers"
        raise URDFError(path, f"{where} = {text!r}: expected {expected}")
    return values


def _check_origin(path: str, where: str, element: ET.Element) -> None:
    for origin in _children(element, "origin"):
        _numbers(path, f"{where} origin xyz", origin.get("xyz"), 3)
        _numbers(path, f"{where} origin rpy", origin.get("rpy"), 3)


def _check_inertial(path: str, link: str, inertial: ET.Element) -> None:
    _check_origin(path, f"link {link!r} inertial", inertial)
    masses = _children(inertial, "mass")
    mass = _numbers(path, f"link {link!r} mass", masses[0].get("value") if masses else None, 1)
    if mass[0] < 0:
        raise URDFError(path, f"link {link!r} has mass {mass[0]:g} kg; a mass is >= 0")
    inertias = _children(inertial, "inertia")
    if not inertias:
        return
    values = dict(zip(_INERTIA_KEYS, (
        _numbers(path, f"link {link!r} inertia {key}", inertias[0].get(key, "0"), 1)[0]
        for key in _INERTIA_KEYS
    ), strict=True))  # fmt: skip
    matrix = np.array([
        [values["ixx"], values["ixy"], values["ixz"]],
        [values["ixy"], values["iyy"], values["iyz"]],
        [values["ixz"], values["iyz"], values["izz"]],
    ])  # fmt: skip
    smallest = float(np.linalg.eigvalsh(matrix).min())
    if smallest < -1e-12 * max(1.0, float(np.abs(matrix).max())):
        raise URDFError(
            path,
            f"link {link!r} has an inertia matrix that is not positive semi-definite "
            f"(smallest eigenvalue {smallest:.3g} kg m^2)",
        )


def _check_joint(path: str, joint: ET.Element, links: set[str]) -> tuple[str, str]:
    name = joint.get("name", "?")
    kind = joint.get("type", "")
    where = f"joint {name!r}"
    _check_origin(path, where, joint)
    ends = []
    for end in ("parent", "child"):
        found = _children(joint, end)
        link = found[0].get("link") if found else None
        if link is None or link not in links:
            raise URDFError(path, f"{where} has {end} link {link!r}, which is not a <link>")
        ends.append(link)
    if ends[0] == ends[1]:
        raise URDFError(path, f"{where} joins link {ends[0]!r} to itself")
    for axis in _children(joint, "axis"):
        xyz = _numbers(path, f"{where} axis", axis.get("xyz"), 3)
        if kind in _MOVING and not any(xyz):
            raise URDFError(path, f"{where} has a zero axis")
    for limit in _children(joint, "limit"):
        for key in ("lower", "upper"):
            if limit.get(key) is not None and math.isnan(
                _float(path, f"{where} limit {key}", limit.get(key))
            ):
                raise URDFError(path, f"{where} limit {key} is NaN")
    for dynamics in _children(joint, "dynamics"):
        for key in ("damping", "friction"):
            value = _float(path, f"{where} dynamics {key}", dynamics.get(key, "0"))
            if not (math.isfinite(value) and value >= 0):
                raise URDFError(path, f"{where} has dynamics {key} = {value:g}; expected >= 0")
    return ends[0], ends[1]


def _float(path: str, where: str, text: str | None) -> float:
    try:
        return float(text if text is not None else "nan")
    except ValueError:
        raise URDFError(path, f"{where} = {text!r} is not a number") from None


def check_urdf(path: Path, *, max_joints: int = MAX_JOINTS) -> None:
    """Refuse a URDF file that Pinocchio would misread or crash on (module docstring).

    Raises:
        URDFError: not well-formed XML, not a ``<robot>``, more than ``max_joints``
            joints, a link with a negative or non-finite mass or an inertia that is not
            positive semi-definite, a non-finite origin, axis, limit or dynamics value, a
            negative damping or friction, or a joint structure that is not a tree.
    """
    name = str(path)
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise URDFError(name, f"not well-formed XML ({exc})") from None
    except OSError as exc:
        raise URDFError(name, f"cannot read it ({exc.strerror or exc})") from None
    if _local(root.tag) != "robot":
        raise URDFError(name, f"the root element is <{_local(root.tag)}>, not <robot>")
    joints = _children(root, "joint")
    if len(joints) > max_joints:
        raise URDFError(
            name,
            f"it has {len(joints)} joints, more than max_joints = {max_joints} (Pinocchio's "
            "parser and data do not scale to such models: its data grows as nv^3); pass "
            "max_joints= to load a larger description",
        )
    links: set[str] = set()
    for link in _children(root, "link"):
        link_name = link.get("name", "")
        links.add(link_name)
        for inertial in _children(link, "inertial"):
            _check_inertial(name, link_name, inertial)
    parent_of: dict[str, str] = {}
    for joint in joints:
        parent, child = _check_joint(name, joint, links)
        if child in parent_of:
            raise URDFError(name, f"link {child!r} is the child of two joints: not a tree")
        parent_of[child] = parent
    for start in parent_of:  # following parents from any link must end at the root
        seen, current = {start}, start
        while current in parent_of:
            current = parent_of[current]
            if current in seen:
                raise URDFError(name, f"the joints form a cycle through link {current!r}")
            seen.add(current)


def check_model(model: pin.Model, name: str, *, max_joints: int = MAX_JOINTS) -> None:
    """Refuse a built model with no joints, too many, or bodies that are not physical.

    Raises:
        URDFError: no joints, ``nv > max_joints``, or a body with a negative or
            non-finite mass, a non-finite lever or placement, or an inertia that is not
            positive semi-definite.
    """
    if model.njoints <= 1:
        raise URDFError(name, "the model has no joints")
    if model.nv > max_joints:
        raise URDFError(
            name,
            f"the model has nv = {model.nv} joints, more than max_joints = {max_joints} "
            "(Pinocchio's data grows as nv^3); lock joints, or pass max_joints=",
        )
    for i in range(1, model.njoints):
        body = str(model.names[i])
        inertia = model.inertias[i]
        mass = float(inertia.mass)
        rotational = np.asarray(inertia.inertia)
        placement = model.jointPlacements[i]
        finite = (
            math.isfinite(mass)
            and np.all(np.isfinite(rotational))
            and np.all(np.isfinite(np.asarray(inertia.lever)))
            and np.all(np.isfinite(placement.translation))
            and np.all(np.isfinite(placement.rotation))
        )
        if not finite or mass < 0:
            raise URDFError(name, f"the body of joint {body!r} has mass {mass:g} or NaN terms")
        if float(np.linalg.eigvalsh(rotational).min()) < -1e-12 * max(1.0, abs(rotational).max()):
            raise URDFError(name, f"the body of joint {body!r} has an inertia that is not PSD")
