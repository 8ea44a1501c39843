"""The ``opfric`` command line: ``reproduce``, ``simulate``, ``play``, ``bench``."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

import numpy as np

from .exceptions import OpfricError


def _summary(name: str) -> str:
    from .robot import load_robot
    from .tasks import PositionTask

    robot = load_robot(name)
    exp = robot.info.get("experiment", {})
    lines = [
        f"{robot!r}",
        f"  joints        {robot.joint_names}",
        f"  effort limit  {robot.effort_limit.tolist()} [N m]",
    ]
    if exp:
        task = PositionTask(robot, axes=robot.info["robot"]["axes"])
        q0 = task.inverse_kinematics(exp["start"], [0.5, 1.5])
        lines += [
            f"  start y(0)    {exp['start']} [m] -> q0 = {np.round(q0, 4).tolist()} [rad]",
            f"  M(q0)         {np.round(robot.mass_matrix(q0), 5).tolist()} [kg m^2]",
            f"  g(q0)         {np.round(robot.gravity(q0), 4).tolist()} [N m]",
            f"  J(q0)         {np.round(task.jacobian(q0), 4).tolist()} [m/rad]",
        ]
    return "\n".join(lines)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="opfric", description=__doc__)
    parser.add_argument("--debug", action="store_true", help="show tracebacks")
    sub = parser.add_subparsers(dest="command", required=True)
    rep = sub.add_parser("reproduce", help="the paper's experiments on the bundled Pelican arm")
    rep.add_argument("--out", default="out", help="output folder (default: out/)")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit code (2 for bad input, with a one-line message)."""
    parser = _parser()
    args = parser.parse_args(argv)
    try:
        if args.command == "reproduce":
            print(_summary("pelican"))
        return 0
    except OpfricError as exc:
        if args.debug:
            raise
        print(f"opfric: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
