"""meshcat's server as opfric runs it: ``python _meshcat_server.py EXTRA_HTML``.

Run by :func:`opfric.viz.server.start_server` as a script (by its path, so that it imports
neither opfric nor Pinocchio), never imported. It is meshcat's ZeroMQ-to-websocket bridge
(``meshcat.servers.zmqserver``), changed in three ways:

- its web page listens on ``127.0.0.1`` only (``meshcat-server`` calls tornado's
  ``Application.listen(port)``, which listens on every interface; its ZeroMQ socket is
  already on 127.0.0.1);
- the page it serves has ``EXTRA_HTML`` (opfric's ``<script>``) before ``</body>``;
- it exits when its standard input closes, that is when the process that started it
  exits, however that happens (even ``kill -9``): the server is never orphaned.

It prints ``zmq_url=...`` and ``web_url=...`` on standard output, as ``meshcat-server`` does.
"""

from __future__ import annotations

import contextlib
import os
import sys
import threading
from typing import Any


def _exit_with_parent() -> None:
    """Read standard input to its end (the parent closed it or exited), then exit."""
    sys.stdin.buffer.read()
    os._exit(0)


def main(extra_html: str) -> None:
    """Serve meshcat's viewer with ``extra_html``, on 127.0.0.1, until the parent exits."""
    import tornado.web
    from meshcat.servers import zmqserver

    listen = tornado.web.Application.listen

    def listen_on_loopback(self: Any, port: int, address: str = "127.0.0.1", **kwargs: Any) -> Any:
        return listen(self, port, address, **kwargs)

    tornado.web.Application.listen = listen_on_loopback  # type: ignore[method-assign, assignment]

    class Index(tornado.web.RequestHandler):
        def get(self) -> None:
            path = os.path.join(zmqserver.VIEWER_ROOT, zmqserver.VIEWER_HTML)
            with open(path, encoding="utf-8") as f:
                page = f.read()
            self.set_header("Cache-Control", "no-store")
            self.write(page.replace("</body>", extra_html + "</body>", 1))

    make_app = zmqserver.ZMQWebSocketBridge.make_app

    def make_app_with_index(self: Any) -> Any:
        app = make_app(self)
        app.add_handlers(r".*", [(r"/static/(?:index\.html)?", Index)])
        return app

    zmqserver.ZMQWebSocketBridge.make_app = make_app_with_index
    threading.Thread(target=_exit_with_parent, daemon=True).start()
    bridge = zmqserver.ZMQWebSocketBridge()
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    with contextlib.suppress(KeyboardInterrupt):
        bridge.run()


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "")
