"""URDF text for tests: a serial chain whose links and joints a test can spoil one by one."""

from __future__ import annotations

from pathlib import Path


def chain(
    n: int,
    *,
    link: dict[int, str] | None = None,
    joint: dict[int, str] | None = None,
    dynamics: dict[int, str] | None = None,
) -> str:
    """A chain ``base - l1 - ... - ln - tool0`` of revolute joints ``j1..jn`` (first axis z).

    ``link[i]`` replaces the ``<inertial>`` of link ``li`` (``0`` is the base); ``joint[i]``
    replaces the body of joint ``ji`` (parent, child, origin, axis, limit);
    ``dynamics[i]`` adds a ``<dynamics .../>`` element's attributes to joint ``ji``.
    """
    link, joint, dynamics = link or {}, joint or {}, dynamics or {}
    inertial = (
        '<inertial><origin xyz="0 0 0.1"/><mass value="1.0"/>'
        '<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>'
    )
    names = ["base", *(f"l{i}" for i in range(1, n + 1))]
    parts = [f'<link name="{name}">{link.get(i, inertial)}</link>' for i, name in enumerate(names)]
    for i in range(1, n + 1):
        axis = "0 0 1" if i == 1 else "0 1 0"
        body = joint.get(
            i,
            f'<parent link="{names[i - 1]}"/><child link="l{i}"/><origin xyz="0 0 0.2"/>'
            f'<axis xyz="{axis}"/><limit lower="-3" upper="3" effort="20" velocity="3"/>',
        )
        extra = f"<dynamics {dynamics[i]}/>" if i in dynamics else ""
        parts.append(f'<joint name="j{i}" type="revolute">{body}{extra}</joint>')
    parts.append('<link name="tool0"/>')
    parts.append(
        f'<joint name="tool0_joint" type="fixed"><parent link="l{n}"/><child link="tool0"/>'
        '<origin xyz="0 0 0.1"/></joint>'
    )
    return '<robot name="chain">' + "".join(parts) + "</robot>"


def write(folder: Path, text: str, name: str = "arm.urdf") -> Path:
    """Write ``text`` to ``folder / name`` and return the path."""
    path = folder / name
    path.write_text(text)
    return path
