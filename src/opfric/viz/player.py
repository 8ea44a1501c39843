"""Replay a :class:`~opfric.sim.Trajectory` in meshcat, live or as one offline HTML file.

:func:`play` drives a live viewer in real time; :func:`to_html` writes a self-contained
page with meshcat's animation player (play, pause, scrub). Both draw the scene of
:mod:`opfric.viz.scene` (robot, target, tip path, reference path) through a server of
:mod:`opfric.viz.server` (on ``127.0.0.1`` only, stopped when the call returns). meshcat
is imported only when one of them is called.
"""

from __future__ import annotations

import html
import math
import time
import webbrowser
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._files import check_output_path, write_text
from .._validation import FloatArray, as_vector, positive_scalar
from ..exceptions import GainError, NonFiniteError, ShapeError, WrongTypeError
from ..robot import Robot
from ..sim.trajectory import Trajectory
from ..tasks import Task
from .assets import script
from .scene import TARGET_NODE, Scene
from .server import import_meshcat, meshcat_session
from .targets import run_task

__all__ = ["play", "to_html"]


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

    Starts a meshcat server on ``127.0.0.1``, prints its URL, draws the robot, the target,
    the tip's path and the reference path (the recorded ``y_desired``), then moves the
    robot through ``traj.q`` at ``speed`` times real time. Returns when the replay ends
    (``loop=False``) or on Ctrl-C, and stops the server it started; on SIGTERM it stops the
    server, then the signal ends the process.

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
        ShapeError: ``traj`` does not belong to ``robot`` or has no samples, or a camera
            point is not 3 numbers.
        GainError: ``speed``, ``fps`` or ``hold`` is not positive (``hold`` may be 0).
        OpfricError: the run's recorded task does not fit ``robot``, or the meshcat server
            did not start or stopped answering.
    """
    positive_scalar("speed", speed)
    positive_scalar("fps", fps)
    hold = _non_negative("hold", hold)
    if zmq_url is not None and not isinstance(zmq_url, str):
        raise WrongTypeError("zmq_url", zmq_url, "ZeroMQ URL (str, 'tcp://127.0.0.1:6000')")
    position, look_at = _camera_points(camera_position, camera_target)
    meshcat, visualizer_class = import_meshcat("opfric.viz.play")
    run = _Run.read(robot, traj)
    try:
        with meshcat_session(meshcat, zmq_url) as vis:
            scene = run.scene(visualizer_class, vis, position, look_at, grid=grid)
            url = vis.url()
            print(f"opfric: meshcat viewer at {url}  (Ctrl-C to stop)", flush=True)
            if open_browser:
                webbrowser.open(url, new=2)
            _replay(scene, run.t, run.q, speed=speed, loop=loop, fps=fps, hold=hold)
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

    The page holds the robot's geometry (meshes inlined), the target, the tip's path, the
    reference path (the recorded ``y_desired``) and meshcat's animation of the run sampled
    at ``fps``, with meshcat's controls (``Animations``: play, pause, reset, a time slider
    to scrub, the time scale). It loads nothing from the network. Opening it as
    ``page.html#t=2.5`` shows the run paused at t = 2.5 s after its start. The file is
    written atomically (a temporary file beside it, renamed): ``path`` is either its old
    content or the complete page.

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
        OutputPathError: ``path`` cannot be written (checked before the page is built).
        TrajectoryFileError: ``traj`` is a file that is missing, corrupt or not a run.
        ShapeError: ``traj`` does not belong to ``robot`` or has no samples, or a camera
            point is not 3 numbers.
        GainError: ``fps`` is not positive.
        OpfricError: the run's recorded task does not fit ``robot``, or the meshcat server
            did not start or stopped answering.
    """
    positive_scalar("fps", fps)
    position, look_at = _camera_points(camera_position, camera_target)
    meshcat, visualizer_class = import_meshcat("opfric.viz.to_html")
    from meshcat.animation import Animation

    run = _Run.read(robot, traj)
    out = check_output_path(path, what="HTML player")
    with meshcat_session(meshcat, None) as vis:
        scene = run.scene(visualizer_class, vis, position, look_at, grid=grid)
        animation = Animation(default_framerate=fps)
        for k in _frame_indices(run.t, fps):
            with animation.at_frame(vis, float(run.t[k]) * fps) as frame:
                for node, transform in scene.placements(run.q[k]):
                    frame[node].set_transform(transform)
                frame[TARGET_NODE].set_transform(scene.target_transform(k))
        vis.set_animation(animation, play=True, repetitions=math.inf if loop else 1)
        page = vis.static_html()
    return write_text(out, _finish_page(page, run), what="HTML player")


# --- playback -----------------------------------------------------------------------------


def _replay(
    scene: Scene,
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
                scene.vis[TARGET_NODE].set_transform(scene.target_transform(k))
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


def _finish_page(page: str, run: _Run) -> str:
    """meshcat's page with a title, the material fix and the ``#t=`` seek script."""
    label = repr(run.task) if run.task is not None else str(run.traj.settings.get("task", "run"))
    title = f"opfric: {run.robot.name}, {label}, {run.traj.duration:g} s"
    page = page.replace("<title>MeshCat</title>", f"<title>{html.escape(title)}</title>", 1)
    commands = page.count("viewer.handle_command_bytearray(")
    scripts = script("materials.js") + script("seek.js", COMMANDS=str(commands))
    head, body, tail = page.rpartition("</body>")
    return head + scripts + body + tail if body else page + scripts


# --- the run and its checks ------------------------------------------------------------


@dataclass(frozen=True)
class _Run:
    """A run to replay on ``robot``: its samples up to the last finite one, and its task."""

    robot: Robot
    traj: Trajectory
    t: FloatArray  # (N,) [s] from the first sample
    q: FloatArray  # (N, nq)
    task: Task | None

    @classmethod
    def read(cls, robot: Robot, traj: Trajectory | str | Path) -> _Run:
        """Load ``traj`` if it is a path, and check it against ``robot``."""
        run = traj if isinstance(traj, Trajectory) else Trajectory.load(traj)
        t, q = _checked_samples(robot, run)
        return cls(robot, run, t, q, run_task(robot, run))

    def scene(
        self,
        visualizer_class: Any,
        vis: Any,
        camera_position: FloatArray | None,
        camera_target: FloatArray | None,
        *,
        grid: bool,
    ) -> Scene:
        """The run's scene in ``vis`` (see :meth:`Scene.build`)."""
        return Scene.build(
            visualizer_class,
            vis,
            self.robot,
            self.q,
            task=self.task,
            y_desired=np.asarray(self.traj.y_desired, dtype=float),
            camera_position=camera_position,
            camera_target=camera_target,
            grid=grid,
        )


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


def _camera_points(
    position: ArrayLike | None, target: ArrayLike | None
) -> tuple[FloatArray | None, FloatArray | None]:
    """The camera position and look-at point [m] given, checked (3 finite numbers each)."""
    return (
        None if position is None else as_vector("camera_position", position, 3),
        None if target is None else as_vector("camera_target", target, 3),
    )


def _non_negative(name: str, value: float) -> float:
    """0, or a finite number > 0 (:func:`~opfric._validation.positive_scalar`)."""
    try:
        zero = float(value) == 0.0
    except (TypeError, ValueError):
        zero = False
    if zero:
        return 0.0
    try:
        return positive_scalar(name, value)
    except GainError:
        raise GainError(name, value, "a non-negative number") from None
