"""Playback: the live meshcat viewer and the offline HTML player, checked in a real browser.

The browser tests drive one headless Chromium (software WebGL, no network) over the
DevTools protocol: each picture is taken once a condition holds in the page (the page's
commands all applied and its animation at the time asked for; for the live viewer, the
robot where the replay put it), so nothing depends on timing. "The robot is drawn" means:
for the Pelican, enough pixels of its link colours (URDF orange 0.95 0.45 0.10 and blue
0.15 0.45 0.85) in the middle of the frame, thin lines (the world axes) removed by an
erosion; for the ur5 (grey meshes), enough pixels that change when the robot alone is
hidden. "The animation moves" means: pictures at two times of the run differ where the
robot is, and the Pelican's blue link rises as the arm moves to its target above.
"""

from __future__ import annotations

import asyncio
import base64
import dataclasses
import io
import json
import os
import queue
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
import urllib.request
from collections.abc import Callable
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

import opfric
import opfric.viz
from opfric.exceptions import (
    ChoiceError,
    FrameNotFoundError,
    GainError,
    MissingDependencyError,
    NonFiniteError,
    OpfricError,
    OutputPathError,
    ShapeError,
    TrajectoryFileError,
    WrongTypeError,
)
from opfric.viz import player, scene, server, targets

from .pelican_setup import controller, observer, plant
from .ur5_setup import ur5_case

CHROMIUM = next(
    (p for p in map(shutil.which, ("chromium", "chromium-browser", "google-chrome")) if p),
    None,
)
SKIP_REASON = "the browser tests need Chromium, not found on PATH: apt-get install chromium"
SIZE = (800, 600)  # screenshot width, height [px]
TIMEOUT = 120.0  # [s] for Chromium to start, a page to get ready, or a command to answer


# --- runs and pages -------------------------------------------------------------------------


@pytest.fixture(scope="module")
def pelican_run(pelican):
    """The paper's move (start (0.345, 0) to target (0.1, 0.35) [m]) with the Dahl observer."""
    friction = plant()
    ctrl, q0 = controller(pelican, observer(friction))
    return opfric.simulate(pelican, ctrl, friction=friction, q0=q0, duration=2.0)


@pytest.fixture(scope="module")
def ur5_run(ur5):
    """A PoseTask move of the ur5 (as in test_closed_loop), 1 s of it."""
    ctrl, friction, q0, _ = ur5_case(ur5)
    return opfric.simulate(ur5, ctrl, friction=friction, q0=q0, duration=1.0)


@pytest.fixture(scope="module")
def pelican_html(pelican, pelican_run, tmp_path_factory):
    """Played once (no loop): left alone, the page ends at the run's final pose."""
    out = tmp_path_factory.mktemp("html") / "pelican.html"
    return opfric.viz.to_html(pelican, pelican_run, out, loop=False)


@pytest.fixture(scope="module")
def ur5_html(ur5, ur5_run, tmp_path_factory):
    out = tmp_path_factory.mktemp("html") / "ur5.html"
    path = tmp_path_factory.mktemp("runs") / "ur5.npz"
    ur5_run.save(path)
    return opfric.viz.to_html(ur5, path, out)  # from the file, as `opfric play --html` does


# --- the browser and its pictures -----------------------------------------------------------


class Chromium:
    """One headless Chromium, driven over the DevTools protocol (tornado's websocket client).

    Offline (every host unresolvable but 127.0.0.1, a dead proxy), a fresh profile, software
    WebGL. :meth:`shot` waits for a condition evaluated in the page, then takes the picture.
    """

    def __init__(self, executable: str, profile: Path) -> None:
        args = [
            executable,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--use-angle=swiftshader",
            "--enable-unsafe-swiftshader",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--disable-quic",
            "--no-first-run",
            "--no-default-browser-check",
            "--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE 127.0.0.1",
            "--proxy-server=127.0.0.1:9",
            "--proxy-bypass-list=127.0.0.1",
            "--remote-debugging-address=127.0.0.1",
            "--remote-debugging-port=0",
            f"--user-data-dir={profile}",
            f"--window-size={SIZE[0]},{SIZE[1]}",
            "--hide-scrollbars",
            "about:blank",
        ]
        self.proc = subprocess.Popen(
            args, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
        )
        self.loop = asyncio.new_event_loop()
        self.conn = None
        self.last_id = 0
        try:
            self._connect(self._devtools_port())
            self.call(  # the viewport itself, whatever the window decorations
                "Emulation.setDeviceMetricsOverride",
                width=SIZE[0],
                height=SIZE[1],
                deviceScaleFactor=1,
                mobile=False,
            )
        except BaseException:
            self.close()
            raise

    def _devtools_port(self) -> int:
        assert self.proc.stderr is not None
        lines: queue.Queue[str] = queue.Queue()

        def drain() -> None:  # read stderr to the end, so that Chromium never blocks on it
            for raw in self.proc.stderr:
                lines.put(raw.decode("utf-8", "replace"))

        threading.Thread(target=drain, daemon=True).start()
        deadline = time.monotonic() + TIMEOUT
        while time.monotonic() < deadline:
            try:
                line = lines.get(timeout=0.5)
            except queue.Empty:
                if self.proc.poll() is not None:
                    break
                continue
            match = re.search(r"DevTools listening on ws://127\.0\.0\.1:(\d+)/", line)
            if match:
                return int(match.group(1))
        raise RuntimeError(f"Chromium did not start its DevTools server (exit {self.proc.poll()})")

    def _connect(self, port: int) -> None:
        from tornado.websocket import websocket_connect

        with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=30) as reply:
            page = next(t for t in json.load(reply) if t["type"] == "page")

        async def connect():  # tornado's futures belong to the loop running them
            return await websocket_connect(page["webSocketDebuggerUrl"], max_message_size=1 << 26)

        self.conn = self.loop.run_until_complete(connect())

    def call(self, method: str, **params: object) -> dict:
        """Send one DevTools command and return its result (events are skipped)."""
        self.last_id += 1
        message = {"id": self.last_id, "method": method, "params": params}

        async def exchange() -> dict:
            await self.conn.write_message(json.dumps(message))
            while True:
                raw = await asyncio.wait_for(self.conn.read_message(), TIMEOUT)
                assert raw is not None, "the DevTools connection closed"
                reply = json.loads(raw)
                if reply.get("id") == message["id"]:
                    assert "error" not in reply, reply["error"]
                    return reply["result"]

        return self.loop.run_until_complete(exchange())

    def evaluate(self, expression: str) -> object:
        result = self.call(
            "Runtime.evaluate", expression=expression, returnByValue=True, awaitPromise=True
        )
        return result["result"].get("value")

    def shot(self, url: str | None, ready: str) -> np.ndarray:
        """RGB float image (H, W, 3) of ``url`` (or of the page as it is, if ``None``) once
        the JavaScript expression ``ready`` is true."""
        import matplotlib.image as mpimg

        if url is not None:
            self.call("Page.navigate", url=url)
        deadline = time.monotonic() + TIMEOUT
        check = f"(() => {{ try {{ return Boolean({ready}); }} catch (e) {{ return false; }} }})()"
        while self.evaluate(check) is not True:
            assert time.monotonic() < deadline, f"page not ready after {TIMEOUT} s: {ready}"
            time.sleep(0.1)
        # two animation frames, so that the last change is rendered and composited
        self.evaluate(
            "new Promise(done => requestAnimationFrame(() => requestAnimationFrame(done)))"
        )
        png = base64.b64decode(self.call("Page.captureScreenshot", format="png")["data"])
        image = np.asarray(mpimg.imread(io.BytesIO(png), format="png"), dtype=float)[..., :3]
        assert image.shape == (SIZE[1], SIZE[0], 3)
        return image

    def close(self) -> None:
        if self.conn is not None:
            self.conn.close()
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self.loop.close()


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    if CHROMIUM is None:
        pytest.skip(SKIP_REASON)
    chromium = Chromium(CHROMIUM, tmp_path_factory.mktemp("chromium-profile"))
    yield chromium
    chromium.close()


LOADED = "document.documentElement.getAttribute('data-opfric-loaded') === 'true'"


def at_time(t: float) -> str:
    """Ready: the exported page is loaded and its animation is at ``t`` [s]."""
    return f"{LOADED} && Math.abs(viewer.animator.time - {t}) < 1e-6"


def middle(image: np.ndarray) -> np.ndarray:
    """The middle of the frame: 10 % margins (the viewer's controls are in a corner)."""
    h, w = image.shape[:2]
    return image[h // 10 : h - h // 10, w // 10 : w - w // 10]


def erode(mask: np.ndarray) -> np.ndarray:
    """Pixels whose 4 neighbours are in the mask too (lines 1-2 px wide vanish)."""
    out = np.zeros_like(mask)
    out[1:-1, 1:-1] = (
        mask[1:-1, 1:-1] & mask[:-2, 1:-1] & mask[2:, 1:-1] & mask[1:-1, :-2] & mask[1:-1, 2:]
    )
    return out


def orange(image: np.ndarray) -> np.ndarray:
    """Shaded URDF orange (0.95, 0.45, 0.10): g/r about 0.47, little blue."""
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    return erode((r > 0.45) & (g > 0.3 * r) & (g < 0.65 * r) & (b < 0.3 * r))


def blue(image: np.ndarray) -> np.ndarray:
    """Shaded URDF blue (0.15, 0.45, 0.85): g/b about 0.53, little red."""
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    return erode((b > 0.45) & (r < 0.45 * b) & (g > 0.35 * b) & (g < 0.75 * b))


def changed(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pixels whose colour differs by more than 0.1 in some channel."""
    return np.abs(a - b).max(axis=2) > 0.1


def centroid(mask: np.ndarray) -> np.ndarray:
    rows, cols = np.nonzero(mask)
    return np.array([cols.mean(), rows.mean()])  # (x, y) [px], y down


# --- the HTML file ----------------------------------------------------------------------------


def test_html_is_one_self_contained_file(pelican_html, ur5_html):
    for page_path in (pelican_html, ur5_html):
        page = page_path.read_text(encoding="utf-8")
        assert page.lstrip().startswith("<!DOCTYPE html>")
        # nothing to fetch: no external scripts, styles, imports or frames
        assert not re.search(r"<script[^>]*\bsrc\s*=", page, re.IGNORECASE)
        assert not re.search(r"<link\b", page, re.IGNORECASE)
        assert not re.search(r"<iframe\b|@import|url\(\s*['\"]?https?:", page, re.IGNORECASE)
        assert not re.search(r"\b(src|href)\s*=\s*['\"]?(https?:)?//", page, re.IGNORECASE)
        assert "MeshCat.Viewer" in page  # meshcat's viewer, inlined
        assert "data-opfric-loaded" in page  # the seek script
    assert "<title>opfric: pelican, PositionTask(axes=&#x27;xz&#x27;" in pelican_html.read_text()
    # the ur5 meshes are inside the page: it is much larger than the Pelican's primitives
    assert ur5_html.stat().st_size > 3 * pelican_html.stat().st_size


@pytest.fixture
def record_servers(monkeypatch):
    """The meshcat server processes started (to check that they were stopped)."""
    started: list[subprocess.Popen[bytes]] = []
    start = server.start_server

    def recording_start(meshcat):
        proc, url = start(meshcat)
        started.append(proc)
        return proc, url

    monkeypatch.setattr(server, "start_server", recording_start)
    return started


def test_to_html_stops_its_meshcat_server(pelican, pelican_run, tmp_path, record_servers):
    out = opfric.viz.to_html(pelican, pelican_run, tmp_path / "sub" / "run.html", fps=10)
    assert out == tmp_path / "sub" / "run.html" and out.is_file()
    assert len(record_servers) == 1
    assert record_servers[0].returncode is not None  # stopped and reaped


def test_pelican_page_draws_the_arm_and_moves_it(browser, pelican_html, pelican_run):
    url = pelican_html.as_uri()
    end = pelican_run.duration
    start_img = browser.shot(f"{url}#t=0", at_time(0.0))
    end_img = browser.shot(f"{url}#t={end}", at_time(end))  # a seek in the open page
    browser.call("Page.navigate", url="about:blank")
    # without a time in the URL the page plays by itself, once (loop=False), to the end
    played = browser.shot(url, f"{LOADED} && !viewer.animator.playing && viewer.animator.time > 0")
    for image in (start_img, end_img, played):
        assert orange(middle(image)).sum() > 800, "link 1 (orange) not drawn"
        assert blue(middle(image)).sum() > 800, "link 2 (blue) not drawn"
    # the move from (0.345, 0) to (0.1, 0.35) [m]: link 2 rises and goes left
    rise = centroid(blue(start_img)) - centroid(blue(end_img))
    assert rise[1] > 60 and rise[0] > 10, rise
    assert changed(start_img, end_img).sum() > 2000
    # the self-played page stopped at the final pose
    assert changed(played, end_img).sum() < 0.1 * changed(played, start_img).sum()


def test_ur5_page_draws_the_meshes_and_moves_them(browser, ur5_html, ur5_run, tmp_path):
    hidden_html = tmp_path / "ur5_hidden.html"
    hide = "<script>viewer.scene_tree.find(['meshcat', 'robot']).object.visible = false;</script>"
    page = ur5_html.read_text(encoding="utf-8")
    hidden_html.write_text(page.replace("</body>", hide + "</body>"), encoding="utf-8")
    start_img = browser.shot(f"{ur5_html.as_uri()}#t=0", at_time(0.0))
    # every part of every mesh has one material (meshcat nests lists: assets/materials.js)
    nested = browser.evaluate(
        "(() => { let n = 0; viewer.scene.traverse(o => {"
        " if (Array.isArray(o.material) && o.material.some(Array.isArray)) { n += 1; } });"
        " return n; })()"
    )
    assert nested == 0
    end_img = browser.shot(f"{ur5_html.as_uri()}#t={ur5_run.duration}", at_time(ur5_run.duration))
    empty_img = browser.shot(f"{hidden_html.as_uri()}#t=0", at_time(0.0))
    robot = erode(changed(middle(start_img), middle(empty_img)))
    assert robot.sum() > 5000, "the ur5 meshes are not drawn"
    assert erode(changed(middle(end_img), middle(empty_img))).sum() > 5000
    assert erode(changed(middle(start_img), middle(end_img))).sum() > 1000, "no motion"


def _line_points(browser, node: str) -> np.ndarray:
    """The vertices of the line drawn at /meshcat/``node`` [m], (n, 3)."""
    found = f"viewer.scene_tree.find(['meshcat', '{node}']).object"
    values = browser.evaluate(
        f"(() => {{ let found = null; {found}.traverse(o => {{"
        " if (!found && o.geometry) { found = o.geometry; } });"
        " return found ? Array.from(found.attributes.position.array) : null; })()"
    )
    assert values is not None, f"no line at {node}"
    return np.asarray(values, dtype=float).reshape(-1, 3)


def test_the_page_draws_the_reference_path_beside_the_tip_path(
    browser, pelican, pelican_run, tmp_path
):
    """A tracked minimum-jerk move: the reference path is the recorded y_desired (x, z,
    the tip's y), apart from the tip's path; for a constant target it is one point."""
    friction = plant()
    ctrl, q0 = controller(pelican, observer(friction))
    y0 = ctrl.task.output(q0)
    ctrl.set_reference(opfric.MinimumJerk(y0, ctrl.y_desired, 0.5), q_guess=q0)
    run = opfric.simulate(pelican, ctrl, friction=friction, q0=q0, duration=1.0)
    pages = {
        "tracked": (run, opfric.viz.to_html(pelican, run, tmp_path / "tracked.html", fps=5)),
        "held": (pelican_run, opfric.viz.to_html(pelican, pelican_run, tmp_path / "held.html")),
    }
    for name, (traj, page) in pages.items():
        browser.shot(f"{page.as_uri()}#t=0", at_time(0.0))
        reference = _line_points(browser, scene.REFERENCE_NODE)
        tip = _line_points(browser, scene.PATH_NODE)
        rows = scene.path_indices(len(traj))
        assert reference.shape == tip.shape == (len(rows), 3)
        np.testing.assert_allclose(reference[:, [0, 2]], traj.y_desired[rows], atol=1e-6)
        if name == "held":
            assert np.ptp(reference, axis=0).max() == 0.0  # one point: the target
        else:
            assert np.linalg.norm(reference[-1] - reference[0]) > 0.4  # the 43 cm move
            assert np.abs(reference - tip).max() < 2e-3  # tracked to the millimetre
            assert np.abs(reference - tip).max() > 0.0  # two lines, not one


# --- the live viewer --------------------------------------------------------------------------


def clock_with_sleep(sleep: Callable[[float], None]) -> SimpleNamespace:
    """The ``time`` functions the player uses, with another ``sleep``."""
    return SimpleNamespace(perf_counter=time.perf_counter, monotonic=time.monotonic, sleep=sleep)


def _listening_addresses(port: int) -> list[str]:
    """Local addresses listening on ``port`` (Linux /proc/net/tcp*), hex as in the kernel."""
    found = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        with open(table) as f:
            for line in f.readlines()[1:]:
                fields = line.split()
                address, port_hex = fields[1].split(":")
                if fields[3] == "0A" and int(port_hex, 16) == port:  # 0A: LISTEN
                    found.append(address)
    return found


def _showing(name: str, position: np.ndarray) -> str:
    """Ready: the live page has the scene (its camera is placed, the last command sent) and
    the geometry ``name`` at ``position`` [m] (in the frame of the /meshcat node)."""
    node = f"viewer.scene_tree.find(['meshcat', 'robot', 'visuals', '{name}']).object"
    return (
        "!viewer.camera.position.equals(new MeshCat.THREE.Vector3(3, 1, 0)) && "
        f"{node}.position.distanceTo(new MeshCat.THREE.Vector3(...{position.tolist()})) < 1e-6"
    )


def test_live_play_follows_the_run_and_stops_on_ctrl_c(
    browser, pelican, pelican_run, monkeypatch, capsys, record_servers
):
    """play(): a server on 127.0.0.1 only; a page opened at the start shows the arm, follows
    the replay to the final pose; Ctrl-C returns cleanly and stops the server."""
    import pinocchio as pin

    def link2_at(q: np.ndarray) -> np.ndarray:  # world position of link 2's box [m]
        data, gdata = pelican.model.createData(), pin.GeometryData(pelican.visual_model)
        pin.forwardKinematics(pelican.model, data, q)
        pin.updateGeometryPlacements(pelican.model, data, pelican.visual_model, gdata)
        return np.array(gdata.oMg[pelican.visual_model.getGeometryId("link2_0")].translation)

    urls: list[str] = []
    shots: list[np.ndarray] = []
    addresses: list[str] = []
    hold = 0.25  # [s]

    def sleep(seconds: float) -> None:
        urls.extend(re.findall(r"http://\S+", capsys.readouterr().out))
        if not shots:  # the first frame is out: open the page
            port = int(urls[0].rsplit(":", 1)[1].split("/")[0])
            if Path("/proc/net/tcp").is_file():
                addresses.extend(_listening_addresses(port))
            shots.append(browser.shot(urls[0], _showing("link2_0", link2_at(pelican_run.q[0]))))
            # the page served has opfric's material fix (it wraps the command handler)
            assert browser.evaluate("viewer.hasOwnProperty('handle_command_bytearray')")
        elif seconds == hold:  # the run is over, its final pose held: the open page has it
            shots.append(browser.shot(None, _showing("link2_0", link2_at(pelican_run.q[-1]))))
            raise KeyboardInterrupt
        time.sleep(seconds)

    monkeypatch.setattr(player, "time", clock_with_sleep(sleep))
    assert opfric.viz.play(pelican, pelican_run, speed=4.0, hold=hold) is None
    assert urls and urls[0].startswith("http://127.0.0.1:")
    if Path("/proc/net/tcp").is_file():
        assert addresses == ["0100007F"], addresses  # 127.0.0.1 only, no IPv6 listener
    start_img, end_img = shots
    for image in shots:
        assert orange(middle(image)).sum() > 800 and blue(middle(image)).sum() > 800
    assert centroid(blue(start_img))[1] - centroid(blue(end_img))[1] > 60
    assert len(record_servers) == 1 and record_servers[0].returncode is not None
    browser.call("Page.navigate", url="about:blank")


def test_play_once_returns_and_stops_its_server(
    pelican, pelican_run, monkeypatch, capsys, record_servers
):
    monkeypatch.setattr(player, "time", clock_with_sleep(lambda seconds: None))
    opfric.viz.play(pelican, pelican_run, speed=50.0, loop=False)
    assert "opfric: meshcat viewer at http://127.0.0.1:" in capsys.readouterr().out
    assert len(record_servers) == 1 and record_servers[0].returncode is not None


def test_play_on_a_server_of_ones_own_leaves_it_running(pelican, pelican_run, monkeypatch):
    import meshcat

    own, zmq_url = server.start_server(meshcat)
    try:
        monkeypatch.setattr(player, "time", clock_with_sleep(lambda seconds: None))
        opfric.viz.play(pelican, pelican_run, speed=50.0, loop=False, zmq_url=zmq_url)
        opfric.viz.play(pelican, pelican_run, speed=50.0, loop=False, zmq_url=zmq_url)
        assert own.poll() is None  # not ours to stop
    finally:
        server.stop_server(own)
    assert own.returncode is not None


def test_a_sigterm_handler_of_the_program_is_left_alone(pelican, pelican_run, monkeypatch):
    """During a replay SIGTERM is opfric's only where the default action was in force;
    afterwards the disposition is what it was."""
    seen: list[object] = []

    def sleep(seconds: float) -> None:
        seen.append(signal.getsignal(signal.SIGTERM))

    monkeypatch.setattr(player, "time", clock_with_sleep(sleep))
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL
    opfric.viz.play(pelican, pelican_run, speed=50.0, loop=False)
    assert seen and all(callable(h) for h in seen)  # opfric's: it stops the server first
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL

    def mine(signum, frame):  # pragma: no cover - never delivered
        pass

    seen.clear()
    previous = signal.signal(signal.SIGTERM, mine)
    try:
        opfric.viz.play(pelican, pelican_run, speed=50.0, loop=False)
        assert seen and all(h is mine for h in seen)
        assert signal.getsignal(signal.SIGTERM) is mine
    finally:
        signal.signal(signal.SIGTERM, previous)


def _stat(pid: int) -> list[str] | None:
    """Fields of /proc/PID/stat after the command name (state first), or None if gone."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None


def _children(pid: int) -> list[int]:
    """The processes whose parent is ``pid`` (Linux /proc)."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            fields = _stat(int(entry.name))
            if fields is not None and int(fields[1]) == pid:
                found.append(int(entry.name))
    return found


def _running(pid: int) -> bool:
    """The process exists and has not exited (a zombie waiting to be reaped has)."""
    fields = _stat(pid)
    return fields is not None and fields[0] != "Z"


@pytest.mark.skipif(not Path("/proc/self/stat").is_file(), reason="reads Linux /proc")
@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGKILL], ids=["TERM", "KILL"])
def test_opfric_play_stopped_by_a_signal_leaves_no_server(pelican_run, tmp_path, signum):
    """`opfric play` in a subprocess: its meshcat server (its only child) listens on
    127.0.0.1 only; after SIGTERM opfric has stopped and reaped it, then died by the
    signal; after SIGKILL (no cleanup possible) the server exits by itself."""
    path = pelican_run.save(tmp_path / "run.npz")
    code = "import sys; from opfric.cli import main; sys.exit(main())"
    proc = subprocess.Popen(
        [sys.executable, "-c", code, "play", str(path)],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    servers: list[int] = []
    try:
        lines: queue.Queue[str] = queue.Queue()
        threading.Thread(target=lambda: [lines.put(x) for x in proc.stdout], daemon=True).start()
        line = lines.get(timeout=TIMEOUT)  # the first line: the viewer's URL
        port = int(re.search(r"http://127\.0\.0\.1:(\d+)/", line).group(1))
        servers = _children(proc.pid)
        assert len(servers) == 1 and _running(servers[0])
        assert _listening_addresses(port) == ["0100007F"]  # 127.0.0.1 only
        proc.send_signal(signum)
        assert proc.wait(timeout=TIMEOUT) == -signum  # ended by the signal, as by default
        if signum == signal.SIGTERM:
            assert _stat(servers[0]) is None  # stopped and reaped by opfric itself
        deadline = time.monotonic() + TIMEOUT  # after SIGKILL: the server exits on its own
        while (_running(servers[0]) or _listening_addresses(port)) and time.monotonic() < deadline:
            time.sleep(0.05)  # (its threads close its sockets just after its leader exits)
        assert not _running(servers[0]), "the meshcat server outlived `opfric play`"
        assert _listening_addresses(port) == []
        assert proc.stderr.read() == ""  # no traceback
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        for pid in servers:  # only if the test failed: never leave the server running
            if _running(pid):
                os.kill(pid, signal.SIGKILL)


def test_html_is_written_atomically_and_checked_first(
    pelican, pelican_run, tmp_path, record_servers
):
    """A path that cannot be written is refused before any server starts; an existing
    page is replaced whole, with no temporary file left beside it."""
    with pytest.raises(OutputPathError, match=r"'/dev/full'.*not a regular file"):
        opfric.viz.to_html(pelican, pelican_run, "/dev/full")
    assert record_servers == []
    out = tmp_path / "page.html"
    out.write_text("the old page", encoding="utf-8")
    assert opfric.viz.to_html(pelican, pelican_run, out, fps=5) == out
    assert out.read_text(encoding="utf-8").lstrip().startswith("<!DOCTYPE html>")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["page.html"]


def test_an_old_file_plays(pelican, pelican_run, tmp_path):
    """A run saved in the layout of before ``task_settings`` (written here) loads and
    becomes a page, its target where the new layout puts it."""
    path = legacy(pelican_run).save(tmp_path / "old.npz")
    old = opfric.Trajectory.load(path)
    assert "task_settings" not in old.settings and old.settings["task"].startswith("Position")
    page = opfric.viz.to_html(pelican, path, tmp_path / "old.html", fps=5).read_text()
    assert "<title>opfric: pelican, PositionTask(axes=&#x27;xz&#x27;" in page
    tip = np.array([0.0, -0.02, 0.0])
    new_target = targets.targets(targets.run_task(pelican, pelican_run), pelican_run.y_desired, tip)
    old_target = targets.targets(targets.run_task(pelican, old), old.y_desired, tip)
    np.testing.assert_array_equal(old_target.position, new_target.position)


def test_the_page_scripts_are_the_packaged_files():
    from importlib import resources

    from opfric.viz import assets

    folder = resources.files("opfric.viz.assets")
    for name in ("materials.js", "seek.js"):
        source = folder.joinpath(name).read_text(encoding="utf-8").replace("__COMMANDS__", "7")
        assert source.strip() in assets.script(name, COMMANDS="7")
    seek = assets.script("seek.js", COMMANDS="7")
    assert "var expected = 7," in seek and "__COMMANDS__" not in seek
    assert seek.strip().startswith("<script>") and seek.strip().endswith("</script>")


# --- errors -----------------------------------------------------------------------------------


def test_corrupt_or_foreign_files_give_a_clear_error(pelican, tmp_path):
    """The play path (file -> Trajectory.load -> play / to_html) reports the file's problem."""
    corrupt = tmp_path / "corrupt.npz"
    corrupt.write_bytes(b"PK\x03\x04 this is not a zip archive")
    foreign = tmp_path / "foreign.npz"
    np.savez(foreign, a=np.arange(3), b=np.eye(2))
    for path, reason in [
        (corrupt, "corrupt"),
        (foreign, "not an opfric trajectory"),
        (tmp_path / "missing.npz", "no such file"),
    ]:
        with pytest.raises(TrajectoryFileError) as info:
            opfric.Trajectory.load(path)
        assert info.value.path == str(path)
        assert reason in info.value.reason and str(path) in str(info.value)
        for call in (
            lambda p=path: opfric.viz.play(pelican, p),
            lambda p=path: opfric.viz.to_html(pelican, p, tmp_path / "x.html"),
        ):
            with pytest.raises(TrajectoryFileError, match=re.escape(str(info.value))):
                call()
    assert not (tmp_path / "x.html").exists()


def test_a_run_of_another_robot_is_refused(pelican, ur5_run, tmp_path):
    with pytest.raises(ShapeError, match=r"\(N >= 1, 2\) for robot 'pelican'.*'ur5'"):
        opfric.viz.to_html(pelican, ur5_run, tmp_path / "x.html")
    with pytest.raises(ShapeError, match=r"traj\.q"):
        opfric.viz.play(pelican, ur5_run)


@pytest.mark.parametrize(
    ("option", "value"), [("speed", 0.0), ("speed", -1.0), ("fps", float("nan")), ("hold", -1.0)]
)
def test_bad_playback_options(pelican, pelican_run, option, value):
    with pytest.raises(GainError, match=option):
        opfric.viz.play(pelican, pelican_run, **{option: value})


@pytest.mark.parametrize(
    ("option", "value", "error", "match"),
    [
        ("camera_position", [1.0, 2.0], ShapeError, r"camera_position has shape \(2,\)"),
        ("camera_target", [0.0, float("nan"), 0.0], NonFiniteError, r"camera_target must be"),
        ("zmq_url", 6000, WrongTypeError, r"zmq_url must be a ZeroMQ URL"),
    ],
)
def test_bad_options_are_refused_before_a_server_starts(
    pelican, pelican_run, record_servers, option, value, error, match
):
    with pytest.raises(error, match=match):
        opfric.viz.play(pelican, pelican_run, **{option: value})
    assert record_servers == []


def test_a_zero_hold_is_accepted(pelican, pelican_run, monkeypatch):
    """``hold=0``: the replay starts again at once (the second pass is cut by Ctrl-C)."""
    sleeps: list[float] = []

    def sleep(seconds: float) -> None:
        sleeps.append(seconds)
        if seconds == 0.0 and len(sleeps) > 1:
            raise KeyboardInterrupt

    monkeypatch.setattr(player, "time", clock_with_sleep(sleep))
    opfric.viz.play(pelican, pelican_run, speed=50.0, hold=0)
    assert 0.0 in sleeps


def test_missing_meshcat_says_how_to_install(pelican, pelican_run, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "meshcat", None)  # `import meshcat` now fails
    for call in (
        lambda: opfric.viz.play(pelican, pelican_run),
        lambda: opfric.viz.to_html(pelican, pelican_run, tmp_path / "x.html"),
    ):
        with pytest.raises(MissingDependencyError, match=r"needs meshcat.*pip install meshcat"):
            call()
    error = MissingDependencyError("meshcat", "opfric.viz.play", "pip install meshcat")
    assert isinstance(error, OpfricError) and isinstance(error, ImportError)
    assert error.package == "meshcat"


def test_importing_opfric_does_not_import_meshcat():
    code = (
        "import json, sys, opfric, opfric.viz; "
        "print(json.dumps(sorted(m for m in sys.modules if m.split('.')[0] == 'meshcat' "
        "or m.startswith('pinocchio.visualize'))))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    )
    assert json.loads(out.stdout) == []
    assert callable(opfric.viz.play) and callable(opfric.viz.to_html)
    with pytest.raises(AttributeError):
        _ = opfric.viz.no_such_function


# --- the scene ------------------------------------------------------------------------------


def tip_pose(robot, q):
    """World rotation (3, 3) and position (3,) [m] of ``robot.tip`` at ``q``, from Pinocchio."""
    import pinocchio as pin

    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    placement = data.oMf[robot.frame_id(robot.tip)]
    return np.array(placement.rotation), np.array(placement.translation)


def legacy(run: opfric.Trajectory) -> opfric.Trajectory:
    """``run`` as opfric saved it before ``task_settings``: ``repr(task)`` (and
    ``orientation_reference``) the only description of its task."""
    old = {k: v for k, v in run.settings.items() if k != "task_settings"}
    return dataclasses.replace(run, settings=old)


@pytest.fixture(scope="module")
def ur5_rotvec_run(ur5):
    """A short ur5 move with a rotation-vector PoseTask whose reference is near the goal."""
    import pinocchio as pin

    _, _, _, goal = ur5_case(ur5)
    reference = tip_pose(ur5, goal)[0] @ pin.exp3(np.array([0.1, -0.2, 0.3]))
    task = opfric.PoseTask(ur5, orientation="rotvec", reference=reference)
    ctrl, friction, q0, _ = ur5_case(ur5, task)
    return opfric.simulate(ur5, ctrl, friction=friction, q0=q0, duration=0.05)


def test_a_run_records_its_task_as_data(pelican_run, ur5_rotvec_run):
    assert pelican_run.settings["task_settings"] == {
        "kind": "position",
        "axes": "xz",
        "frame": pelican_run.settings["tip"],
        "max_condition": 1e4,
    }
    recorded = ur5_rotvec_run.settings["task_settings"]
    assert recorded["kind"] == "pose" and recorded["orientation"] == "rotvec"
    reference = ur5_rotvec_run.settings["orientation_reference"]
    np.testing.assert_array_equal(recorded["reference"], reference)


def test_target_of_a_position_task_on_xz(pelican, pelican_run):
    tip_last = np.array([0.09, -0.02, 0.34])
    for run in (pelican_run, legacy(pelican_run)):
        task = targets.run_task(pelican, run)
        assert isinstance(task, opfric.PositionTask) and task.axes == "xz"
        target = targets.targets(task, run.y_desired, tip_last)
        assert target.rotation is None
        np.testing.assert_allclose(target.position[-1], [0.1, -0.02, 0.35])  # x, z from y_d


@pytest.mark.parametrize("layout", ["task_settings", "legacy file"])
@pytest.mark.parametrize("orientation", ["rpy", "rotvec"])
def test_pose_target_is_the_goal_pose_of_the_tip(
    ur5, ur5_run, ur5_rotvec_run, orientation, layout, tmp_path
):
    """The target drawn at the last sample is the tip's world pose at the goal
    configuration (forward kinematics), whichever layout the file has."""
    run = ur5_run if orientation == "rpy" else ur5_rotvec_run
    if layout == "legacy file":
        path = legacy(run).save(tmp_path / "old.npz")
        run = opfric.Trajectory.load(path)
        assert "task_settings" not in run.settings
    task = targets.run_task(ur5, run)
    assert isinstance(task, opfric.PoseTask) and task.orientation == orientation
    target = targets.targets(task, run.y_desired, np.zeros(3))
    _, _, _, goal = ur5_case(ur5)
    rotation, position = tip_pose(ur5, goal)
    np.testing.assert_allclose(target.position[-1], position, atol=1e-9)
    assert target.rotation is not None
    np.testing.assert_allclose(target.rotation[-1], rotation, atol=1e-9)


def test_the_player_reads_the_task_data_not_its_repr(ur5, ur5_rotvec_run):
    """With ``task_settings`` present, ``repr(task)`` is only a label: a changed repr
    (here, one that names another task) cannot change the target."""
    settings = {**ur5_rotvec_run.settings, "task": "PoseTask(orientation='rpy', frame='x')"}
    run = dataclasses.replace(ur5_rotvec_run, settings=settings)
    task = targets.run_task(ur5, run)
    assert isinstance(task, opfric.PoseTask) and task.orientation == "rotvec"
    np.testing.assert_allclose(task.reference, ur5_rotvec_run.settings["orientation_reference"])


def test_target_of_a_hand_made_rotation_vector_run_in_the_old_layout(ur5, ur5_run):
    import pinocchio as pin

    reference = pin.rpy.rpyToMatrix(0.3, -0.2, 1.0)
    theta = np.array([0.1, -0.2, 0.3])
    run = opfric.Trajectory(
        **{k: getattr(ur5_run, k) for k in ("t", "q", "v", "tau", "y", "z", "z_hat", "saturated")},
        y_desired=np.tile(np.concatenate(([0.1, 0.2, 0.3], theta)), (len(ur5_run), 1)),
        settings={
            "task": "PoseTask(orientation='rotvec', frame='tool0')",
            "orientation_reference": reference.tolist(),
        },
    )
    target = targets.targets(targets.run_task(ur5, run), run.y_desired, np.zeros(3))
    assert target.rotation is not None
    np.testing.assert_allclose(target.rotation[-1], reference @ pin.exp3(theta), atol=1e-12)
    np.testing.assert_allclose(target.position[-1], [0.1, 0.2, 0.3])


def test_a_run_without_a_task_description(ur5, pelican, ur5_run):
    """No description (a Trajectory made by hand): the task its outputs suggest, if the
    robot can have it; an unknown task class: no task (the target stays at the tip)."""
    bare = dataclasses.replace(ur5_run, settings={})
    task = targets.run_task(ur5, bare)
    assert isinstance(task, opfric.PoseTask) and task.orientation == "rpy"
    two = dataclasses.replace(bare, y=ur5_run.y[:, :2], y_desired=ur5_run.y_desired[:, :2])
    guess = targets.run_task(ur5, two)  # a 2-output position task on a 6-joint arm
    assert isinstance(guess, opfric.PositionTask) and guess.axes == "xy"
    assert targets.run_task(pelican, bare) is None  # no 6-output task on a 2-joint arm
    foreign = dataclasses.replace(ur5_run, settings={"task": "MyTask(gain=2)"})
    assert targets.run_task(ur5, foreign) is None
    tip_last = np.array([0.1, 0.2, 0.3])
    target = targets.targets(None, ur5_run.y_desired, tip_last)
    assert target.rotation is None
    np.testing.assert_array_equal(target.position, np.tile(tip_last, (len(ur5_run), 1)))


def test_a_recorded_task_that_does_not_fit_is_refused_before_a_server_starts(
    pelican, ur5, ur5_run, tmp_path, record_servers
):
    with pytest.raises(FrameNotFoundError, match="'tool0' not in the model"):
        targets.run_task(pelican, ur5_run)  # the ur5's pose task on the Pelican
    bad = dataclasses.replace(
        ur5_run, settings={**ur5_run.settings, "task_settings": {"kind": "joint"}}
    )
    with pytest.raises(ChoiceError, match=r"unknown task kind 'joint'.*'pose', 'position'"):
        opfric.viz.to_html(ur5, bad, tmp_path / "x.html")
    assert not (tmp_path / "x.html").exists() and record_servers == []


def test_camera_faces_the_plane_of_a_planar_arm():
    rng = np.random.default_rng(3)
    points = np.column_stack([rng.uniform(-0.5, 0.5, 50), np.zeros(50), rng.uniform(-0.5, 0.5, 50)])
    position, look_at = scene.camera(points, points, None, None)
    view = (position - look_at) / np.linalg.norm(position - look_at)
    assert view[1] < -0.9  # from -y, facing the x-z plane (x to the right, z up)
    assert view[2] > 0.1  # slightly from above
    radius = np.linalg.norm(np.vstack([points, [0, 0, 0]]) - look_at, axis=1).max()
    assert np.linalg.norm(position - look_at) > radius / np.sin(np.radians(37.5))
    given, _ = scene.camera(points, points, [1.0, 2.0, 3.0], [0.0, 0.0, 0.5])
    np.testing.assert_array_equal(given, [1.0, 2.0, 3.0])


def test_frames_are_subsampled_to_fps():
    t = np.arange(0.0, 2.0005, 1e-3)
    frames = player._frame_indices(t, 30.0)
    assert frames[0] == 0 and frames[-1] == len(t) - 1
    np.testing.assert_allclose(np.diff(t[frames])[:-1], 1 / 30, atol=1e-3)
    assert len(frames) == 61


def test_camera_sees_a_spatial_arm_from_the_side_its_tip_moves_to():
    tip = np.column_stack([np.full(20, 0.5), np.linspace(0.0, 0.3, 20), np.full(20, 0.3)])
    joints = np.array([[0.0, 0.0, 0.1], [0.1, 0.1, 0.5], [0.3, 0.2, 0.6]])
    position, look_at = scene.camera(tip, np.vstack([tip, joints]), None, None)
    view = (position - look_at) / np.linalg.norm(position - look_at)
    assert view[1] > 0.5  # on the +y side, where the tip goes: the target is in front
    assert view[2] > 0.3  # from above


def test_viz_is_there_after_import_opfric_without_loading_meshcat() -> None:
    import subprocess
    import sys

    code = (
        "import sys, opfric; f = opfric.viz.to_html; g = opfric.viz.play; "
        "print('meshcat' in sys.modules, 'matplotlib' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]
