"""The scene of a replay in one meshcat visualizer: the robot, its target, the tip's path
beside the reference's, and a camera that frames the motion.

The robot is its URDF visual geometry (Pinocchio's ``MeshcatVisualizer`` loads it; opfric
moves every geometry node itself, one forward-kinematics pass per shown sample). The
target is a sphere at the desired tip position of the shown sample (it moves along a
tracked reference), with a frame triad at the desired orientation for a
:class:`~opfric.PoseTask`; the tip's path is a line through the tip's world positions, the
reference path one through the desired positions the run recorded (``y_desired``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from .._validation import FloatArray
from ..robot import Robot
from ..tasks import Task
from .targets import Target, targets

__all__ = ["REFERENCE_NODE", "ROBOT_NODE", "TARGET_NODE", "Scene", "camera", "path_indices"]

ROBOT_NODE = "robot"  # the robot's meshcat node, under the visualizer's root /meshcat
TARGET_NODE = "target"
PATH_NODE = "tip_path"
REFERENCE_NODE = "reference_path"
_TARGET_COLOR = 0x1F9E3A  # green
_PATH_COLOR = 0x7B2D8E  # purple
_FIELD_OF_VIEW = math.radians(75.0)  # vertical field of view of meshcat's default camera
_BACKGROUND = ((0.98, 0.98, 0.98), (0.78, 0.79, 0.81))  # top and bottom colours, RGB
_MAX_PATH_POINTS = 2000


@dataclass
class Scene:
    """The robot, target and tip path in one meshcat visualizer."""

    vis: Any  # meshcat.Visualizer, rooted at /meshcat
    model: pin.Model
    data: pin.Data  # the viewer's own: robot.data is untouched
    visual_model: pin.GeometryModel
    visual_data: pin.GeometryData
    nodes: list[tuple[str, int, FloatArray]]  # (meshcat node, geometry id, mesh scale (3,))
    target: Target

    @classmethod
    def build(
        cls,
        visualizer_class: Any,
        vis: Any,
        robot: Robot,
        q: FloatArray,
        *,
        task: Task | None,
        y_desired: FloatArray,
        camera_position: FloatArray | None,
        camera_target: FloatArray | None,
        grid: bool,
    ) -> Scene:
        """Load the robot into ``vis``, draw the target, the tip's path and the reference
        path, place the camera.

        Args:
            visualizer_class: Pinocchio's ``MeshcatVisualizer``.
            vis: the ``meshcat.Visualizer`` to draw in (its scene is cleared first).
            robot: the robot of the run.
            q: the configurations replayed, shape (N, nq).
            task: the run's task (its frame is the tip drawn), or ``None`` (``robot.tip``).
            y_desired: the desired outputs of the run, shape (N, dim).
            camera_position: see :func:`camera`.
            camera_target: see :func:`camera`.
            grid: show meshcat's floor grid.
        """
        import meshcat.geometry as mg

        vis.delete()  # a server of one's own may hold an earlier scene
        viz = visualizer_class(robot.model, None, robot.visual_model)
        viz.initViewer(viewer=vis)
        viz.loadViewerModel(rootNodeName=ROBOT_NODE)
        nodes = [
            (
                viz.getViewerNodeName(g, pin.GeometryType.VISUAL),
                i,
                np.asarray(g.meshScale, dtype=float).reshape(3),
            )
            for i, g in enumerate(robot.visual_model.geometryObjects)
        ]
        model, data = viz.model, viz.data
        tip_id = robot.frame_id(task.frame if task is not None else robot.tip)
        rows = path_indices(len(q))
        tip = np.array([_frame_position(model, data, q[k], tip_id) for k in rows])  # (n, 3)
        target = targets(task, y_desired[: len(q)], tip[-1])
        scene = cls(vis, model, data, viz.visual_model, viz.visual_data, nodes, target)
        some = rows[:: max(1, len(rows) // 200)]
        joints = [_joint_positions(model, data, q[k]) for k in some]
        extent = np.vstack([tip, target.position[some], *joints])  # all kept in view
        marker = max(0.01, 0.025 * max(float(np.ptp(extent, axis=0).max()), 0.4))  # [m]

        vis[PATH_NODE].set_object(
            mg.Line(
                mg.PointsGeometry(tip.T.astype(np.float32)),
                mg.LineBasicMaterial(color=_PATH_COLOR, linewidth=2),
            )
        )
        vis[REFERENCE_NODE].set_object(  # a point for a constant target
            mg.Line(
                mg.PointsGeometry(target.position[rows].T.astype(np.float32)),
                mg.LineBasicMaterial(color=_TARGET_COLOR, linewidth=2),
            )
        )
        vis[TARGET_NODE]["sphere"].set_object(
            mg.Sphere(marker),
            mg.MeshLambertMaterial(color=_TARGET_COLOR, opacity=0.55, transparent=True),
        )
        if target.rotation is not None:
            vis[TARGET_NODE]["triad"].set_object(mg.triad(6.0 * marker))
        vis[TARGET_NODE].set_transform(scene.target_transform(0))

        vis["/Background"].set_property("top_color", list(_BACKGROUND[0]))
        vis["/Background"].set_property("bottom_color", list(_BACKGROUND[1]))
        if not grid:
            vis["/Grid"].set_property("visible", False)
        position, look_at = camera(tip, extent, camera_position, camera_target)
        scene.place_camera(position, look_at)
        scene.show(q[0])
        return scene

    def placements(self, q: FloatArray) -> list[tuple[str, FloatArray]]:
        """The meshcat node and 4x4 world transform of every visual geometry at ``q``."""
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateGeometryPlacements(self.model, self.data, self.visual_model, self.visual_data)
        out = []
        for node, gid, scale in self.nodes:
            transform = np.array(self.visual_data.oMg[gid].homogeneous)
            transform[:3, :3] *= scale  # mesh scale along the geometry's own axes
            out.append((node, transform))
        return out

    def target_transform(self, k: int) -> FloatArray:
        """4x4 world transform of the target marker at sample ``k``."""
        transform = np.eye(4)
        transform[:3, 3] = self.target.position[k]
        if self.target.rotation is not None:
            transform[:3, :3] = self.target.rotation[k]
        return transform

    def show(self, q: FloatArray) -> None:
        """Move the robot to ``q`` in the viewer."""
        for node, transform in self.placements(q):
            self.vis[node].set_transform(transform)

    def place_camera(self, position: FloatArray, look_at: FloatArray) -> None:
        """Look at ``look_at`` from ``position`` (world frame [m]).

        meshcat's orbit camera always looks at the scene origin, so the scene (the
        visualizer's root, the grid and the axes) is shifted by ``-look_at``; the camera
        sits under a node rotated so that its coordinates are (x, z, -y) of the world.
        """
        shift = np.eye(4)
        shift[:3, 3] = -look_at
        self.vis.set_transform(shift)
        self.vis["/Grid"].set_transform(shift)
        self.vis["/Axes"].set_transform(shift)
        d = position - look_at
        self.vis["/Cameras/default/rotated/<object>"].set_property(
            "position", [float(d[0]), float(d[2]), float(-d[1])]
        )


def camera(
    tip: FloatArray, points: FloatArray, position: FloatArray | None, target: FloatArray | None
) -> tuple[FloatArray, FloatArray]:
    """Camera position and look-at point [m], world frame, that frame a run.

    A planar motion (all points near one plane) is seen face-on, slightly from above. Any
    other is seen from above and from the side, 60 degrees around from the direction the
    arm reaches in, on the side the tip moves towards (so that the target is in front).
    The distance fits the points' bounding sphere in the field of view.

    Args:
        tip: the tip's path, shape (n, 3) [m].
        points: every point to keep in view (the path and the joints), shape (m, 3) [m].
        position: the camera position, shape (3,) [m], or ``None`` to choose one.
        target: the look-at point, shape (3,) [m], or ``None`` for the centre of the
            points' bounding box (the base, at the origin, included).
    """
    pts = np.vstack([points, np.zeros((1, 3))])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    look_at = 0.5 * (lo + hi) if target is None else np.asarray(target, dtype=float)
    if position is not None:
        return np.asarray(position, dtype=float), look_at
    radius = max(float(np.linalg.norm(pts - look_at, axis=1).max()), 0.2) + 0.08  # [m]
    _, spread, axes = np.linalg.svd(pts - pts.mean(axis=0), full_matrices=False)
    if len(spread) == 3 and spread[2] < 0.05 * spread[0] and spread[1] > 0.2 * spread[0]:
        normal = axes[2] if axes[2] @ [1.0, -1.3, 0.7] >= 0 else -axes[2]  # plane of motion
        up = np.array([0.0, 0.0, 1.0]) - normal[2] * normal  # world z, in that plane
        direction = normal.copy()
        if np.linalg.norm(up) > 0.1:
            direction += 0.35 * up / np.linalg.norm(up)
    else:
        reach = tip.mean(axis=0)[:2]
        reach = reach / np.linalg.norm(reach) if np.linalg.norm(reach) > 1e-3 else np.eye(2)[0]
        move = tip[-1, :2] - tip[0, :2]
        turn = math.radians(60.0)
        if reach[0] * move[1] - reach[1] * move[0] < 0:  # the tip moves clockwise
            turn = -turn
        c, s = math.cos(turn), math.sin(turn)
        side = np.array([c * reach[0] - s * reach[1], s * reach[0] + c * reach[1]])
        direction = np.array([side[0], side[1], 0.55])
    direction /= np.linalg.norm(direction)
    distance = radius / math.sin(0.5 * _FIELD_OF_VIEW)
    return look_at + distance * direction, look_at


def path_indices(n: int) -> list[int]:
    """At most ``_MAX_PATH_POINTS`` evenly spread sample indices, first and last included."""
    if n <= _MAX_PATH_POINTS:
        return list(range(n))
    return sorted({int(k) for k in np.linspace(0, n - 1, _MAX_PATH_POINTS).round()})


def _frame_position(model: pin.Model, data: pin.Data, q: FloatArray, frame_id: int) -> FloatArray:
    """World position [m] of one frame at ``q``, shape (3,)."""
    pin.forwardKinematics(model, data, q)
    return np.array(pin.updateFramePlacement(model, data, frame_id).translation)


def _joint_positions(model: pin.Model, data: pin.Data, q: FloatArray) -> FloatArray:
    """World positions [m] of the joints at ``q``, shape (njoints, 3)."""
    pin.forwardKinematics(model, data, q)
    return np.array([m.translation for m in data.oMi])
