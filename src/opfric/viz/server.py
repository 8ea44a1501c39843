"""The meshcat server of one playback: started on 127.0.0.1, and always stopped.

:func:`meshcat_session` yields a ``meshcat.Visualizer`` connected to a server started for
it (``_meshcat_server.py``, run as a script) or to one given by its ZeroMQ URL. The
server it started is stopped when the block ends: normally, on an exception, on Ctrl-C,
and on SIGTERM (the session turns the signal into an unwinding, stops the server, then
lets the signal end the process as it would have). If the process dies without unwinding
(``kill -9``), the server exits by itself when its standard input, a pipe from this
process, closes.
"""

from __future__ import annotations

import contextlib
import io
import os
import queue
import signal
import subprocess
import sys
import threading
import time
import warnings
from collections.abc import Iterator
from importlib import resources
from types import FrameType, TracebackType
from typing import Any

from ..exceptions import MissingDependencyError, OpfricError
from .assets import script

__all__ = ["SERVER_TIMEOUT", "import_meshcat", "meshcat_session", "start_server", "stop_server"]

SERVER_TIMEOUT = 60.0  # [s] to start the server, and for any one answer from it


def import_meshcat(feature: str) -> tuple[Any, Any]:
    """meshcat and Pinocchio's ``MeshcatVisualizer``, or an error saying how to install.

    Args:
        feature: the function that needs them, for the message (``"opfric.viz.play"``).

    Raises:
        MissingDependencyError: meshcat is not installed.
    """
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


def start_server(meshcat: Any) -> tuple[subprocess.Popen[bytes], str]:
    """Start a meshcat server on 127.0.0.1; returns the process and its ZeroMQ URL.

    Its page has opfric's material fix (``assets/materials.js``).

    Raises:
        OpfricError: the server did not print its URL within :data:`SERVER_TIMEOUT`.
    """
    env = dict(os.environ)
    meshcat_root = os.path.dirname(os.path.dirname(os.path.abspath(meshcat.__file__)))
    env["PYTHONPATH"] = os.pathsep.join(p for p in (meshcat_root, env.get("PYTHONPATH")) if p)
    with resources.as_file(resources.files("opfric.viz").joinpath("_meshcat_server.py")) as path:
        proc = subprocess.Popen(
            [sys.executable, "-u", str(path), script("materials.js")],
            stdin=subprocess.PIPE,  # never written: it closes when this process exits
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            env=env,
            start_new_session=True,  # Ctrl-C in a terminal reaches us, and we stop it
        )
        try:
            return proc, _zmq_url(proc)
        except BaseException:
            stop_server(proc)
            raise


def _zmq_url(proc: subprocess.Popen[bytes]) -> str:
    """The ``zmq_url=`` the server prints, read on a thread (with a deadline)."""
    lines: queue.Queue[str] = queue.Queue()
    stdout = proc.stdout
    if stdout is None:  # pragma: no cover - started with stdout=PIPE
        raise OpfricError("the meshcat server was started without an output pipe")

    def read() -> None:
        for raw in stdout:
            lines.put(raw.decode("utf-8", "replace").strip())
        lines.put("")  # end of output: the server exited

    threading.Thread(target=read, daemon=True).start()
    deadline = time.monotonic() + SERVER_TIMEOUT
    while True:
        try:
            line = lines.get(timeout=max(0.0, deadline - time.monotonic()))
        except queue.Empty:
            line = ""
        if line.startswith("zmq_url="):
            return line.split("=", 1)[1]
        if not line:
            raise OpfricError(
                f"the meshcat server did not start within {SERVER_TIMEOUT:g} s "
                f"(exit code {proc.poll()}); try `{sys.executable} -m "
                "meshcat.servers.zmqserver` to see why"
            )


def stop_server(proc: subprocess.Popen[bytes]) -> None:
    """Terminate the server and wait for it (kill it if it does not stop in 5 s)."""
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    for pipe in (proc.stdin, proc.stdout):
        if pipe is not None:
            with contextlib.suppress(OSError):
                pipe.close()


@contextlib.contextmanager
def meshcat_session(meshcat: Any, zmq_url: str | None) -> Iterator[Any]:
    """A ``meshcat.Visualizer`` connected to ``zmq_url``, or to a server started (and
    stopped) here.

    Args:
        meshcat: the ``meshcat`` module (from :func:`import_meshcat`).
        zmq_url: the ZeroMQ URL of a server that outlives the block, or ``None``.

    Raises:
        OpfricError: the server did not start, or stopped answering (each request waits
            at most :data:`SERVER_TIMEOUT`).
    """
    import zmq

    with _StopOnSigterm():
        proc = None
        if zmq_url is None:
            proc, zmq_url = start_server(meshcat)
        window = None
        try:
            with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints its URL
                window = _window_class(meshcat)(zmq_url=zmq_url, start_server=False, server_args=[])
            yield meshcat.Visualizer(window=window)
        except zmq.Again:
            raise OpfricError(
                f"the meshcat server at {zmq_url} did not answer within {SERVER_TIMEOUT:g} s"
            ) from None
        finally:
            if window is not None:
                window.zmq_socket.close(linger=0)
            if proc is not None:
                stop_server(proc)


class _Terminated(BaseException):
    """SIGTERM arrived during a session (a BaseException: no ``except Exception`` stops it)."""


class _StopOnSigterm:
    """Within the block, SIGTERM unwinds the stack (so ``finally`` stops the server) and
    then ends the process by SIGTERM, as the default action would have.

    Only where the default action is in force (a handler of the program's own is left
    alone) and only in the main thread (the one Python delivers signals to).
    """

    def __init__(self) -> None:
        self.active = False

    def __enter__(self) -> None:
        self.active = (
            threading.current_thread() is threading.main_thread()
            and signal.getsignal(signal.SIGTERM) is signal.SIG_DFL
        )
        if self.active:
            signal.signal(signal.SIGTERM, _raise_terminated)

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        if not self.active:
            return
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        if isinstance(error, _Terminated):
            signal.raise_signal(signal.SIGTERM)  # the default action: the process ends here


def _raise_terminated(signum: int, frame: FrameType | None) -> None:
    signal.signal(signal.SIGTERM, signal.SIG_IGN)  # a second one does not cut the cleanup short
    raise _Terminated


def _window_class(meshcat: Any) -> Any:
    """meshcat's ViewerWindow, with requests that time out instead of hanging."""
    import zmq

    timeout_ms = int(SERVER_TIMEOUT * 1000)

    class Window(meshcat.visualizer.ViewerWindow):  # type: ignore[misc]
        def connect_zmq(self) -> None:
            previous = getattr(self, "zmq_socket", None)
            super().connect_zmq()
            for option in (zmq.RCVTIMEO, zmq.SNDTIMEO):
                self.zmq_socket.setsockopt(option, timeout_ms)
            if previous is not None:  # meshcat connects twice; close the first socket
                previous.close(linger=0)

    return Window
