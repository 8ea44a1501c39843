"""The serial chain of a kinematic tree: which robots are arms, and which frame is the tip.

The *main chain* of a model is its longest path of joints from the base to a leaf (the
first in model order among equally long ones). The rules below read it:

- **an arm** (:func:`is_serial_arm`): one-degree-of-freedom joints, and at most two of
  them off the main chain (a gripper's fingers); humanoids, legged robots, hands, mobile
  bases and aerial robots branch more than that;
- **the default tip** (:func:`default_tip`): the arm ends before the first joint of the
  main chain named like a gripper part (``finger``, ``jaw``, ``thumb``, ``knuckle``,
  ``gripper``; unless every joint is, as on a finger robot); of the frames attached to its
  last joint, the first name match in :data:`TIP_NAMES` order wins (``tool0``,
  ``end_effector``, ``eef``, ``tcp``, ``flange``, ``ee_link``, ``ee``, ``tip``, ``tool``,
  ``grasp...``), body frames before joint frames; without a match, the last body frame.
  A frame named like a finger is never chosen while another one is attached there.
"""

from __future__ import annotations

import re

import pinocchio as pin

#: name patterns of an end-effector frame, in order of preference (matched on words)
TIP_NAMES = (
    "tool0", "end_?effector", "eef", "tcp", "flange", "ee_link", "ee", "tip", "tool",
    r"grasp\w*",
)  # fmt: skip
_TIP_PATTERNS = tuple(re.compile(rf"(?<![a-z0-9]){p}(?![a-z0-9])") for p in TIP_NAMES)
_GRIPPER_JOINT = re.compile(r"finger|jaw|thumb|knuckle|gripper")
_FINGER_FRAME = re.compile(r"finger|jaw|thumb|knuckle")


def main_chain(model: pin.Model) -> list[int]:
    """Joint indices of the longest base-to-leaf chain (empty for a model without joints)."""
    depth = [0] * model.njoints
    for j in range(1, model.njoints):
        depth[j] = depth[model.parents[j]] + 1
    if model.njoints <= 1:
        return []
    leaf = max(range(1, model.njoints), key=lambda j: (depth[j], -j))
    chain = []
    while leaf > 0:
        chain.append(leaf)
        leaf = model.parents[leaf]
    return chain[::-1]


def is_serial_arm(model: pin.Model) -> bool:
    """Whether the model is a fixed-base arm (module docstring)."""
    if model.njoints <= 1 or any(model.joints[j].nv != 1 for j in range(1, model.njoints)):
        return False
    return len(main_chain(model)) >= max(2, int(model.nv) - 2)


def default_tip(model: pin.Model) -> str:
    """The name of the default end-effector frame of ``model`` (module docstring)."""
    chain = main_chain(model)
    if not chain:
        return str(model.frames[len(model.frames) - 1].name)
    gripper = [bool(_GRIPPER_JOINT.search(str(model.names[j]).lower())) for j in chain]
    if any(gripper) and not all(gripper):
        chain = chain[: gripper.index(True)] or chain[:1]
    last = chain[-1]
    attached = [(i, f) for i, f in enumerate(model.frames) if f.parentJoint == last]

    def rank(item: tuple[int, pin.Frame]) -> tuple[bool, int, bool, int]:
        index, frame = item
        name = str(frame.name).lower()
        preference = next(
            (k for k, p in enumerate(_TIP_PATTERNS) if p.search(name)), len(_TIP_PATTERNS)
        )
        return (
            bool(_FINGER_FRAME.search(name)),
            preference,
            frame.type != pin.FrameType.BODY,
            -index,
        )

    return str(min(attached, key=rank)[1].name)
