"""Replay a :class:`~opfric.sim.Trajectory` in meshcat, live or as one offline HTML file.

The scene is the robot (its URDF visual geometry, drawn by Pinocchio's
``MeshcatVisualizer``), the target (a sphere at the desired tip position, and a frame
triad at the desired orientation for a :class:`~opfric.PoseTask`) and the path of the tip
(a line through its world positions). :func:`play` drives a live viewer in real time;
:func:`to_html` writes a self-contained page with meshcat's animation player (play, pause,
scrub). meshcat is imported only when one of them is called.

The meshcat server is started on the loopback interface only (``127.0.0.1``: meshcat's
own server also listens on every interface for its web page) and is stopped when the
function returns.
"""

from __future__ import annotations

import contextlib
import html
import io
import math
import os
import queue
import re
import subprocess
import sys
import threading
import time
import warnings
import webbrowser
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from .._validation import FloatArray
from ..exceptions import (
    GainError,
    MissingDependencyError,
    NonFiniteError,
    OpfricError,
    ShapeError,
)
from ..robot import Robot
from ..sim.trajectory import Trajectory

__all__ = ["play", "to_html"]

_ROBOT_NODE = "robot"  # the robot's meshcat node, under the visualizer's root /meshcat
_TARGET_NODE = "target"
_PATH_NODE = "tip_path"
_TARGET_COLOR = 0x1F9E3A  # green
_PATH_COLOR = 0x7B2D8E  # purple
_FIELD_OF_VIEW = math.radians(75.0)  # vertical field of view of meshcat's default camera
_BACKGROUND = ((0.98, 0.98, 0.98), (0.78, 0.79, 0.81))  # top and bottom colours, RGB
_MAX_PATH_POINTS = 2000
_SERVER_TIMEOUT = 60.0  # [s] to start the server, and for any one answer from it

# Added to both viewer pages (the exported file, and the live page the server serves).
# meshcat merges the parts of a COLLADA mesh into one geometry with one material per part,
# but a part with several materials gets a nested list, and three.js then draws nothing of
# it (the UR5's joint housings vanish). Such a part is given its first material instead.
_MATERIALS_SCRIPT = """
<script>
(function () {
  function flatten(object) {
    object.traverse(function (o) {
      if (Array.isArray(o.material) && o.material.some(Array.isArray)) {
        o.material = o.material.map(function (m) { return Array.isArray(m) ? m[0] : m; });
      }
    });
  }
  var handle = viewer.handle_command_bytearray.bind(viewer);
  viewer.handle_command_bytearray = function (bytes) {
    handle(bytes);
    flatten(viewer.scene);
  };
})();
</script>
"""

# The meshcat server (``python -c _SERVER_SCRIPT _MATERIALS_SCRIPT``), changed in two
# ways: its web page listens on 127.0.0.1 only (``meshcat-server`` calls tornado's
# ``Application.listen(port)``, which listens on every interface), and the page it serves
# has the script above.
_SERVER_SCRIPT = r"""
import os
import sys

import tornado.web

_listen = tornado.web.Application.listen


def _listen_on_loopback(self, port, address="127.0.0.1", **kwargs):
    return _listen(self, port, address, **kwargs)


tornado.web.Application.listen = _listen_on_loopback

from meshcat.servers import zmqserver

EXTRA = sys.argv[1]


class Index(tornado.web.RequestHandler):
    def get(self):
        path = os.path.join(zmqserver.VIEWER_ROOT, zmqserver.VIEWER_HTML)
        with open(path, encoding="utf-8") as f:
            page = f.read()
        self.set_header("Cache-Control", "no-store")
        self.write(page.replace("</body>", EXTRA + "</body>", 1))


_make_app = zmqserver.ZMQWebSocketBridge.make_app


def _make_app_with_index(self):
    app = _make_app(self)
    app.add_handlers(r".*", [(r"/static/(?:index\.html)?", Index)])
    return app


zmqserver.ZMQWebSocketBridge.make_app = _make_app_with_index
sys.argv = ["meshcat-server"]
zmqserver.main()
"""

# Appended to the exported page (``__COMMANDS__`` is replaced by the number of meshcat
# commands in it). meshcat's page decodes its commands asynchronously, in no fixed order;
# once all are applied, ``page.html#t=2.5`` pauses the animation at t = 2.5 s of the run,
# and the scene is drawn at once (also where animation frames are throttled, as in a
# headless browser). The <html> element then gets ``data-opfric-loaded="true"``.
_SEEK_SCRIPT = """
<script>
(function () {
  var expected = __COMMANDS__, applied = 0;
  var handle = viewer.handle_command_bytearray.bind(viewer);
  viewer.handle_command_bytearray = function (bytes) {
    handle(bytes);
    applied += 1;
    if (applied === expected) { loaded(); }
  };
  function requested() {
    var m = /[#&]t=([-+0-9.eE]+)/.exec(window.location.hash);
    return m ? parseFloat(m[1]) : null;
  }
  function seek() {
    var t = requested(), animator = viewer.animator;
    if (t !== null && isFinite(t) && animator.actions.length > 0) {
      t = Math.max(0, Math.min(animator.duration, t));
      animator.pause();
      animator.seek(t);
      animator.display_progress(t);
    }
    viewer.render();
  }
  function loaded() {
    window.addEventListener("hashchange", seek);
    seek();
    document.documentElement.setAttribute("data-opfric-loaded", "true");
  }
})();
</script>
"""


# --- public API ---------------------------------------------------------------------------


def play(
    robot: Robot,
    traj: Trajectory | str | Path,
    *,
    speed: float = 1.0,
    loop: bool = True,
    open_browser: bool = False,
    fps: float = 30.0,
    hold: float = 1.0,
    zmq_url: str | None = None,
    camera_position: ArrayLike | None = None,
    camera_target: ArrayLike | None = None,
    grid: bool = True,
) -> None:
    """Replay a run in a live meshcat viewer, in real time, until Ctrl-C.

    Starts a meshcat server on ``127.0.0.1``, prints its URL, draws the robot, the target
    and the tip's path, then moves the robot through ``traj.q`` at ``speed`` times real
    time. Returns when the replay ends (``loop=False``) or on Ctrl-C, and stops the
    server it started.

    Args:
        robot: the robot the run was simulated with (``robot.nq`` columns in ``traj.q``).
        traj: the run, or the ``.npz`` file it was saved to (read with
            :meth:`~opfric.Trajectory.load`).
        speed: playback rate: 1 is real time, 2 twice as fast, 0.5 slow motion.
        loop: start again after the end (holding the final pose ``hold`` seconds);
            otherwise return after one pass.
        open_browser: also open the viewer's URL in the default web browser.
        fps: display updates per second of wall time.
        hold: wall time [s] the final pose is held before the replay starts again.
        zmq_url: the ZeroMQ address of a meshcat server already running (for instance
            ``meshcat-server``, which outlives this call; its page is meshcat's own, without
            the mesh-material fix of opfric's); by default a server is started on
            127.0.0.1 for this call and stopped after it.
        camera_position: camera position in the world frame [m]; by default framed from
            the motion (for a planar arm, facing its plane of motion).
        camera_target: the world point [m] the camera looks at; by default the centre of
            the motion.
        grid: show meshcat's floor grid (it can also be toggled in the viewer's controls).

    Raises:
        MissingDependencyError: meshcat is not installed.
        TrajectoryFileError: ``traj`` is a file that is missing, corrupt or not a run.
        ShapeError: ``traj`` does not belong to ``robot`` or has no samples.
        GainError: ``speed``, ``fps`` or ``hold`` is not positive (``hold`` may be 0).
        OpfricError: the meshcat server did not start or stopped answering.
    """
    _positive("speed", speed)
    _positive("fps", fps)
    _positive("hold", hold, zero=True)
    meshcat, visualizer_class = _import_meshcat("opfric.viz.play")
    traj = traj if isinstance(traj, Trajectory) else Trajectory.load(traj)
    t, q = _checked_samples(robot, traj)
    try:
        with _meshcat_session(meshcat, zmq_url) as vis:
            scene = _Scene.build(
                visualizer_class, vis, robot, traj, q, camera_position, camera_target, grid=grid
            )
            url = vis.url()
            print(f"opfric: meshcat viewer at {url}  (Ctrl-C to stop)", flush=True)
            if open_browser:
                webbrowser.open(url, new=2)
            _replay(scene, t, q, speed=speed, loop=loop, fps=fps, hold=hold)
    except KeyboardInterrupt:
        print("", flush=True)


def to_html(
    robot: Robot,
    traj: Trajectory | str | Path,
    path: str | Path,
    *,
    fps: float = 30.0,
    loop: bool = True,
    camera_position: ArrayLike | None = None,
    camera_target: ArrayLike | None = None,
    grid: bool = True,
) -> Path:
    """Write one self-contained HTML file that replays the run, offline, in a browser.

    The page holds the robot's geometry (meshes inlined), the target, the tip's path and
    meshcat's animation of the run sampled at ``fps``, with meshcat's controls
    (``Animations``: play, pause, reset, a time slider to scrub, the time scale). It loads
    nothing from the network. Opening it as ``page.html#t=2.5`` shows the run paused at
    t = 2.5 s after its start.

    Args:
        robot: the robot the run was simulated with (``robot.nq`` columns in ``traj.q``).
        traj: the run, or the ``.npz`` file it was saved to.
        path: the HTML file to write (its folder is created).
        fps: animation keyframes per second of the run.
        loop: the animation repeats forever; otherwise it plays once and stops at the end.
        camera_position: camera position in the world frame [m] (see :func:`play`).
        camera_target: the world point [m] the camera looks at (see :func:`play`).
        grid: show meshcat's floor grid (see :func:`play`).

    Returns:
        The path written.

    Raises:
        MissingDependencyError: meshcat is not installed.
        TrajectoryFileError: ``traj`` is a file that is missing, corrupt or not a run.
        ShapeError: ``traj`` does not belong to ``robot`` or has no samples.
        GainError: ``fps`` is not positive.
        OpfricError: the meshcat server did not start or stopped answering.
    """
    _positive("fps", fps)
    meshcat, visualizer_class = _import_meshcat("opfric.viz.to_html")
    traj = traj if isinstance(traj, Trajectory) else Trajectory.load(traj)
    from meshcat.animation import Animation

    t, q = _checked_samples(robot, traj)
    with _meshcat_session(meshcat, None) as vis:
        scene = _Scene.build(
            visualizer_class, vis, robot, traj, q, camera_position, camera_target, grid=grid
        )
        animation = Animation(default_framerate=fps)
        for k in _frame_indices(t, fps):
            with animation.at_frame(vis, float(t[k]) * fps) as frame:
                for node, transform in scene.placements(q[k]):
                    frame[node].set_transform(transform)
                frame[_TARGET_NODE].set_transform(scene.target_transform(k))
        vis.set_animation(animation, play=True, repetitions=math.inf if loop else 1)
        page = vis.static_html()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(_finish_page(page, robot, traj), encoding="utf-8")
    return out


# --- the scene ----------------------------------------------------------------------------


@dataclass
class _Target:
    """The target drawn for each sample: world positions, and rotations for a pose."""

    position: FloatArray  # (N, 3) [m]
    rotation: FloatArray | None  # (N, 3, 3), or None for a position task


@dataclass
class _Scene:
    """The robot, target and tip path in one meshcat visualizer."""

    vis: Any  # meshcat.Visualizer, rooted at /meshcat
    model: pin.Model
    data: pin.Data
    visual_model: pin.GeometryModel
    visual_data: pin.GeometryData
    nodes: list[tuple[str, int, FloatArray]]  # (meshcat node, geometry id, mesh scale)
    target: _Target

    @classmethod
    def build(
        cls,
        visualizer_class: Any,
        vis: Any,
        robot: Robot,
        traj: Trajectory,
        q: FloatArray,
        camera_position: ArrayLike | None,
        camera_target: ArrayLike | None,
        *,
        grid: bool,
    ) -> _Scene:
        """Load the robot into ``vis``, draw target and path, place the camera."""
        import meshcat.geometry as mg

        vis.delete()  # a server of one's own may hold an earlier scene
        viz = visualizer_class(robot.model, None, robot.visual_model)
        viz.initViewer(viewer=vis)
        viz.loadViewerModel(rootNodeName=_ROBOT_NODE)
        nodes = [
            (
                viz.getViewerNodeName(g, pin.GeometryType.VISUAL),
                i,
                np.asarray(g.meshScale, dtype=float).reshape(3),
            )
            for i, g in enumerate(robot.visual_model.geometryObjects)
        ]
        model, data = viz.model, viz.data  # the viewer's own pin.Data: robot.data is untouched
        tip_id = robot.frame_id(str(traj.settings.get("tip", robot.tip)))
        rows = _path_indices(len(q))
        tip = np.array([_frame_position(model, data, q[k], tip_id) for k in rows])  # (n, 3)
        scene = cls(
            vis, model, data, viz.visual_model, viz.visual_data, nodes, _targets(traj, tip[-1])
        )
        some = rows[:: max(1, len(rows) // 200)]
        joints = [_joint_positions(model, data, q[k]) for k in some]
        extent = np.vstack([tip, scene.target.position[some], *joints])  # all kept in view
        marker = max(0.01, 0.025 * max(float(np.ptp(extent, axis=0).max()), 0.4))  # [m]

        vis[_PATH_NODE].set_object(
            mg.Line(
                mg.PointsGeometry(tip.T.astype(np.float32)),
                mg.LineBasicMaterial(color=_PATH_COLOR, linewidth=2),
            )
        )
        vis[_TARGET_NODE]["sphere"].set_object(
            mg.Sphere(marker),
            mg.MeshLambertMaterial(color=_TARGET_COLOR, opacity=0.55, transparent=True),
        )
        if scene.target.rotation is not None:
            vis[_TARGET_NODE]["triad"].set_object(mg.triad(6.0 * marker))
        vis[_TARGET_NODE].set_transform(scene.target_transform(0))

        vis["/Background"].set_property("top_color", list(_BACKGROUND[0]))
        vis["/Background"].set_property("bottom_color", list(_BACKGROUND[1]))
        if not grid:
            vis["/Grid"].set_property("visible", False)
        position, look_at = _camera(tip, extent, camera_position, camera_target)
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


def _frame_position(model: pin.Model, data: pin.Data, q: FloatArray, frame_id: int) -> FloatArray:
    """World position [m] of one frame at ``q``, shape (3,)."""
    pin.forwardKinematics(model, data, q)
    return np.array(pin.updateFramePlacement(model, data, frame_id).translation)


def _joint_positions(model: pin.Model, data: pin.Data, q: FloatArray) -> FloatArray:
    """World positions [m] of the joints at ``q``, shape (njoints, 3)."""
    pin.forwardKinematics(model, data, q)
    return np.array([m.translation for m in data.oMi])


def _targets(traj: Trajectory, tip_last: FloatArray) -> _Target:
    """World target positions (and rotations) from ``traj.y_desired`` and its task.

    A :class:`~opfric.PositionTask` on axes ``"xz"`` sets x and z; the other coordinates
    are the tip's at the last sample. A :class:`~opfric.PoseTask` gives ``(p, rpy)``, or
    ``(p, theta)`` with ``R = R_ref exp3(theta)`` for ``orientation="rotvec"``.
    """
    y_d = np.asarray(traj.y_desired, dtype=float)
    n, dim = y_d.shape
    task = str(traj.settings.get("task", ""))
    position = np.tile(tip_last, (n, 1))
    if task.startswith("PoseTask") or (not task and dim == 6):
        position = y_d[:, :3].copy()
        reference = traj.settings.get("orientation_reference")
        if "orientation='rotvec'" in task and reference is not None:
            r_ref = np.asarray(reference, dtype=float)
            rotation = np.array([r_ref @ pin.exp3(np.asarray(row[3:6])) for row in y_d])
        else:
            rotation = np.array([pin.rpy.rpyToMatrix(*row[3:6]) for row in y_d])
        return _Target(position, rotation)
    match = re.match(r"PositionTask\(axes='([xyz]+)'", task)
    axes = match.group(1) if match else ("xyz"[:dim] if not task and dim <= 3 else "")
    if len(axes) == dim:
        for column, axis in enumerate(axes):
            position[:, "xyz".index(axis)] = y_d[:, column]
    return _Target(position, None)


def _camera(
    tip: FloatArray, points: FloatArray, position: ArrayLike | None, target: ArrayLike | None
) -> tuple[FloatArray, FloatArray]:
    """Camera position and look-at point [m] that frame a run.

    Args:
        tip: the tip's path, shape (n, 3) [m].
        points: every point to keep in view (the path and the joints), shape (m, 3) [m].
        position: the camera position, or ``None`` to choose one.
        target: the look-at point, or ``None`` for the centre of the points' bounding box
            (the base, at the origin, included).

    A planar motion (all points near one plane) is seen face-on, slightly from above. Any
    other is seen from above and from the side, 60 degrees around from the direction the
    arm reaches in, on the side the tip moves towards (so that the target is in front).
    The distance fits the points' bounding sphere in the field of view.
    """
    pts = np.vstack([points, np.zeros((1, 3))])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    look_at = 0.5 * (lo + hi) if target is None else _vector3("camera_target", target)
    if position is not None:
        return _vector3("camera_position", position), look_at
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


# --- playback -----------------------------------------------------------------------------


def _replay(
    scene: _Scene,
    t: FloatArray,
    q: FloatArray,
    *,
    speed: float,
    loop: bool,
    fps: float,
    hold: float,
) -> None:
    """Show ``q`` at wall time ``t / speed``; returns at the end unless ``loop``."""
    period = 1.0 / fps
    last = -1
    start = time.perf_counter()
    while True:
        now = time.perf_counter()
        run_time = (now - start) * speed
        k = min(int(np.searchsorted(t, run_time, side="right")) - 1, len(t) - 1)
        if k != last:
            scene.show(q[k])
            if last < 0 or not np.array_equal(
                scene.target_transform(k), scene.target_transform(last)
            ):
                scene.vis[_TARGET_NODE].set_transform(scene.target_transform(k))
            last = k
        if run_time >= t[-1]:
            if not loop:
                return
            time.sleep(hold)
            start, last = time.perf_counter(), -1
            continue
        time.sleep(max(0.0, period - (time.perf_counter() - now)))


def _frame_indices(t: FloatArray, fps: float) -> list[int]:
    """Indices of the samples nearest to the times 0, 1/fps, 2/fps, ..., and the last."""
    grid = np.arange(0.0, float(t[-1]) + 0.5 / fps, 1.0 / fps)
    nearest = np.searchsorted(0.5 * (t[1:] + t[:-1]), grid)  # midpoints below each time
    return sorted({int(k) for k in nearest} | {len(t) - 1})


def _path_indices(n: int) -> list[int]:
    """At most ``_MAX_PATH_POINTS`` evenly spread sample indices, first and last included."""
    if n <= _MAX_PATH_POINTS:
        return list(range(n))
    return sorted({int(k) for k in np.linspace(0, n - 1, _MAX_PATH_POINTS).round()})


def _finish_page(page: str, robot: Robot, traj: Trajectory) -> str:
    """meshcat's page with a title, the material fix and the ``#t=`` seek script."""
    title = f"opfric: {robot.name}, {traj.settings.get('task', 'run')}, {traj.duration:g} s"
    page = page.replace("<title>MeshCat</title>", f"<title>{html.escape(title)}</title>", 1)
    commands = page.count("viewer.handle_command_bytearray(")
    script = _MATERIALS_SCRIPT + _SEEK_SCRIPT.replace("__COMMANDS__", str(commands))
    head, body, tail = page.rpartition("</body>")
    return head + script + body + tail if body else page + script


# --- meshcat: import, server, session -----------------------------------------------------


def _import_meshcat(feature: str) -> tuple[Any, Any]:
    """meshcat and Pinocchio's MeshcatVisualizer, or an error saying how to install."""
    try:
        with warnings.catch_warnings():  # meshcat imports the deprecated zmq.eventloop.ioloop
            warnings.simplefilter("ignore", DeprecationWarning)
            import meshcat
            import meshcat.animation
            import meshcat.geometry
            from pinocchio.visualize import MeshcatVisualizer
    except ImportError:
        raise MissingDependencyError("meshcat", feature, "pip install meshcat") from None
    return meshcat, MeshcatVisualizer


def _start_server(meshcat: Any) -> tuple[subprocess.Popen[bytes], str]:
    """Start a meshcat server on 127.0.0.1; returns the process and its ZeroMQ URL."""
    env = dict(os.environ)
    meshcat_root = os.path.dirname(os.path.dirname(os.path.abspath(meshcat.__file__)))
    env["PYTHONPATH"] = os.pathsep.join(p for p in (meshcat_root, env.get("PYTHONPATH")) if p)
    proc = subprocess.Popen(
        [sys.executable, "-u", "-c", _SERVER_SCRIPT, _MATERIALS_SCRIPT],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        env=env,
        start_new_session=True,  # Ctrl-C in a terminal reaches us, and we stop it
    )
    lines: queue.Queue[str] = queue.Queue()

    def read() -> None:
        assert proc.stdout is not None
        for raw in proc.stdout:
            lines.put(raw.decode("utf-8", "replace").strip())
        lines.put("")  # end of output: the server exited

    threading.Thread(target=read, daemon=True).start()
    deadline = time.monotonic() + _SERVER_TIMEOUT
    while True:
        try:
            line = lines.get(timeout=max(0.0, deadline - time.monotonic()))
        except queue.Empty:
            line = ""
        if line.startswith("zmq_url="):
            return proc, line.split("=", 1)[1]
        if not line:
            _stop_server(proc)
            raise OpfricError(
                f"the meshcat server did not start within {_SERVER_TIMEOUT:g} s "
                f"(exit code {proc.returncode}); try `{sys.executable} -m "
                "meshcat.servers.zmqserver` to see why"
            )


def _stop_server(proc: subprocess.Popen[bytes]) -> None:
    """Terminate the server and wait for it (kill it if it does not stop)."""
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    if proc.stdout is not None:
        proc.stdout.close()


@contextlib.contextmanager
def _meshcat_session(meshcat: Any, zmq_url: str | None) -> Iterator[Any]:
    """A meshcat Visualizer connected to ``zmq_url``, or to a server started (and stopped)
    here. A server that stops answering raises an :class:`OpfricError`."""
    import zmq

    proc = None
    if zmq_url is None:
        proc, zmq_url = _start_server(meshcat)
    window = None
    try:
        with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints its URL
            window = _window_class(meshcat)(zmq_url=zmq_url, start_server=False, server_args=[])
        yield meshcat.Visualizer(window=window)
    except zmq.Again:
        raise OpfricError(
            f"the meshcat server at {zmq_url} did not answer within {_SERVER_TIMEOUT:g} s"
        ) from None
    finally:
        if window is not None:
            window.zmq_socket.close(linger=0)
        if proc is not None:
            _stop_server(proc)


def _window_class(meshcat: Any) -> Any:
    """meshcat's ViewerWindow, with requests that time out instead of hanging."""
    import zmq

    timeout_ms = int(_SERVER_TIMEOUT * 1000)

    class Window(meshcat.visualizer.ViewerWindow):  # type: ignore[misc]
        def connect_zmq(self) -> None:
            previous = getattr(self, "zmq_socket", None)
            super().connect_zmq()
            for option in (zmq.RCVTIMEO, zmq.SNDTIMEO):
                self.zmq_socket.setsockopt(option, timeout_ms)
            if previous is not None:  # meshcat connects twice; close the first socket
                previous.close(linger=0)

    return Window


# --- checks -------------------------------------------------------------------------------


def _checked_samples(robot: Robot, traj: Trajectory) -> tuple[FloatArray, FloatArray]:
    """Times from the start [s] and configurations of ``traj``, checked against ``robot``.

    A run that diverged is shown up to its last finite configuration.
    """
    q = np.asarray(traj.q, dtype=float)
    t = np.asarray(traj.t, dtype=float)
    if q.ndim != 2 or q.shape[1] != robot.nq or q.shape[0] == 0:
        raise ShapeError(
            "traj.q",
            q.shape,
            f"(N >= 1, {robot.nq}) for robot {robot.name!r} "
            f"(the run's robot is {traj.settings.get('robot', 'not recorded')!r})",
        )
    if t.shape != (q.shape[0],) or np.asarray(traj.y_desired).shape[:1] != t.shape:
        raise ShapeError("traj.t", t.shape, f"({q.shape[0]},) like traj.q and traj.y_desired")
    finite = np.isfinite(q).all(axis=1) & np.isfinite(t)
    n = int(np.argmin(finite)) if not finite.all() else len(t)
    if n == 0:
        raise NonFiniteError("traj.q[0] and traj.t[0]", [t[0], *q[0].tolist()])
    return t[:n] - t[0], q[:n]


def _positive(name: str, value: float, *, zero: bool = False) -> None:
    """Raise :class:`GainError` unless ``value`` is a finite number > 0 (>= 0 if ``zero``)."""
    try:
        x = float(value)
        ok = math.isfinite(x) and (x >= 0 if zero else x > 0)
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise GainError(name, value, f"{'non-negative' if zero else 'positive'} and finite")


def _vector3(name: str, value: ArrayLike) -> FloatArray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (3,):
        raise ShapeError(name, arr.shape, "(3,) [m], in the world frame")
    return arr
