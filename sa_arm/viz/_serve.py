"""The meshcat server process, bound to loopback only (``python -m sa_arm.viz._serve``).

meshcat 0.3's own server binds its ZeroMQ socket to ``tcp://127.0.0.1`` but its web server
(tornado ``Application.listen(port)`` without an address) to **every** interface (``0.0.0.0`` and
``::``). This entry point runs meshcat's own bridge with the web server bound to
:data:`LOOPBACK` as well, and exits by itself when the process that started it is gone (so a
killed parent never leaves an orphan server behind).

A browser that connects is sent the scene with every animation after every object, property
and transform (meshcat's own bridge walks its tree root first, and keeps the animation on the
root: a replay opened after it was built played before its objects existed, then the poses sent
after it froze the scene at step 0).

It prints ``zmq_url=...`` and ``web_url=...`` on stdout, like meshcat's server.
"""

from __future__ import annotations

import argparse
import contextlib
import os
from typing import Any

import tornado.ioloop
import tornado.web
from meshcat.servers.tree import walk
from meshcat.servers.zmqserver import (
    VIEWER_HTML,
    VIEWER_ROOT,
    StaticFileHandlerNoCache,
    WebSocketHandler,
    ZMQWebSocketBridge,
)

from sa_arm.viz.constants import LOOPBACK

PARENT_CHECK_PERIOD = 0.5
"""Period [s] at which the server checks that its parent process is alive."""


class _LoopbackApplication(tornado.web.Application):
    """A tornado application whose ``listen`` binds to :data:`LOOPBACK` only."""

    def listen(self, port: int, address: str | None = None, **kwargs: Any) -> Any:  # type: ignore[override]
        return super().listen(port, address=LOOPBACK, **kwargs)


class LoopbackBridge(ZMQWebSocketBridge):
    """meshcat's ZeroMQ <-> websocket bridge with its web server on loopback."""

    def make_app(self) -> tornado.web.Application:
        return _LoopbackApplication(
            [
                (
                    r"/static/(.*)",
                    StaticFileHandlerNoCache,
                    {"path": VIEWER_ROOT, "default_filename": VIEWER_HTML},
                ),
                (r"/", WebSocketHandler, {"bridge": self}),
            ]
        )

    def send_scene(self, websocket: Any) -> None:
        """The scene to a new browser: objects, properties and transforms, then animations."""
        animations = []
        for node in walk(self.tree):
            if node.object is not None:
                websocket.write_message(node.object, binary=True)
            for p in node.properties:
                websocket.write_message(p, binary=True)
            if node.transform is not None:
                websocket.write_message(node.transform, binary=True)
            if node.animation is not None:
                animations.append(node.animation)
        for data in animations:
            websocket.write_message(data, binary=True)


def _watch_parent(parent: int) -> None:
    def check() -> None:
        if os.getppid() != parent:
            tornado.ioloop.IOLoop.current().stop()

    tornado.ioloop.PeriodicCallback(check, PARENT_CHECK_PERIOD * 1e3).start()


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--parent", type=int, default=None, help="exit when this process is no longer the parent"
    )
    args = parser.parse_args(argv)
    bridge = LoopbackBridge(host=LOOPBACK)
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    if args.parent is not None:
        _watch_parent(args.parent)
    with contextlib.suppress(KeyboardInterrupt):
        bridge.run()


if __name__ == "__main__":
    main()
