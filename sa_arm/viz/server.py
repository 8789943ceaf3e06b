"""A meshcat server on loopback whose process is always shut down.

:class:`MeshcatServer` starts :mod:`sa_arm.viz._serve` (meshcat's own bridge, with the web
server bound to 127.0.0.1 as well as the ZeroMQ socket; meshcat 0.3's stock server binds its web
port to every interface) in its own process group, hands out :class:`meshcat.Visualizer`
objects connected to it, and on :meth:`MeshcatServer.close` (or leaving the ``with`` block)
deletes the scene, closes the sockets and terminates the whole process group (SIGTERM, then
SIGKILL). The server also exits by itself if this process dies. Usage::

    with MeshcatServer() as server:
        vis = server.visualizer()
        vis["box"].set_object(meshcat.geometry.Box([0.1, 0.1, 0.1]))
        html = vis.static_html()
"""

from __future__ import annotations

import atexit
import math
import os
import selectors
import signal
import subprocess
import sys
import time
from types import TracebackType

import meshcat
import zmq
from meshcat.visualizer import ViewerWindow

from sa_arm.errors import SaArmError
from sa_arm.viz.constants import LOOPBACK

STARTUP_TIMEOUT = 30.0
"""Time [s] the server has to print its URLs."""
REPLY_TIMEOUT_MS = 30_000
"""Time [ms] a command may wait for the server's reply before it fails (never hang forever)."""
BROWSER_TIMEOUT = 600.0
"""Time [s] ``sa-arm view --wait`` waits for a browser to open the page before it gives up."""
WAIT_POLL = 1.0
"""Period [s] at which a wait for a browser checks that the server is still alive."""
TERMINATE_TIMEOUT = 3.0
"""Time [s] between SIGTERM and SIGKILL when shutting the server down."""


class ViewerError(SaArmError, RuntimeError):
    """The meshcat server could not be started or stopped responding."""


class MeshcatServer:
    """A loopback meshcat server process and the visualizers connected to it.

    Attributes:
        zmq_url: ``tcp://127.0.0.1:<port>`` of the command socket.
        web_url: ``http://127.0.0.1:<port>/static/``: open it in a browser.
        process: The server process (None once closed).
    """

    def __init__(self, startup_timeout: float = STARTUP_TIMEOUT) -> None:
        self.process: subprocess.Popen[bytes] | None = subprocess.Popen(
            [sys.executable, "-u", "-m", "sa_arm.viz._serve", "--parent", str(os.getpid())],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
        self._windows: list[ViewerWindow] = []
        atexit.register(self.close)
        try:
            urls = self._read_urls(startup_timeout)
        except BaseException:
            self.close()
            raise
        self.zmq_url = urls["zmq_url"]
        self.web_url = urls["web_url"]
        for url in (self.zmq_url, self.web_url):
            if f"//{LOOPBACK}:" not in url:
                self.close()
                raise ViewerError(f"meshcat server is not on loopback: {url}")

    def _read_urls(self, timeout: float) -> dict[str, str]:
        assert self.process is not None and self.process.stdout is not None
        fd = self.process.stdout.fileno()
        urls: dict[str, str] = {}
        buffer = b""
        deadline = time.monotonic() + timeout
        with selectors.DefaultSelector() as sel:
            sel.register(fd, selectors.EVENT_READ)
            while len(urls) < 2:
                left = deadline - time.monotonic()
                if left <= 0 or not sel.select(left):
                    raise ViewerError(f"meshcat server printed no URLs within {timeout} s")
                chunk = os.read(fd, 4096)
                if not chunk:
                    code = self.process.wait()
                    raise ViewerError(f"meshcat server exited with code {code} at start")
                buffer += chunk
                *lines, buffer = buffer.split(b"\n")
                for line in lines:
                    key, sep, value = line.decode(errors="replace").strip().partition("=")
                    if sep and key in ("zmq_url", "web_url"):
                        urls[key] = value
        return urls

    # --- visualizers ---------------------------------------------------------------------
    def visualizer(self) -> meshcat.Visualizer:
        """A new :class:`meshcat.Visualizer` (own ZeroMQ socket) on this server."""
        if self.process is None:
            raise ViewerError("the meshcat server is closed")
        vis = connect(self.zmq_url, self.web_url)
        self._windows.append(vis.window)
        return vis

    def wait_for_browser(self, vis: meshcat.Visualizer, timeout: float = BROWSER_TIMEOUT) -> None:
        """Block until a browser has opened :attr:`web_url` (meshcat's ``wait``).

        meshcat's own ``Visualizer.wait`` blocks on one receive, which the command socket's
        reply timeout (:data:`REPLY_TIMEOUT_MS`) ends with a bare ``zmq.Again``. Here the reply
        is polled every :data:`WAIT_POLL` s, so a dead server and ``timeout`` [s] both end the
        wait with a :class:`ViewerError` that names the URL.
        """
        if self.process is None:
            raise ViewerError("the meshcat server is closed")
        if not (math.isfinite(timeout) and timeout > 0):
            raise ValueError(f"browser wait: expected a finite timeout > 0 s, got {timeout}")
        sock = vis.window.zmq_socket
        sock.send(b"wait")
        deadline = time.monotonic() + timeout
        sock.setsockopt(zmq.RCVTIMEO, int(WAIT_POLL * 1000))
        try:
            while True:
                try:
                    sock.recv()
                    return
                except zmq.Again:
                    pass
                if self.process.poll() is not None:
                    raise ViewerError(
                        f"the meshcat server exited (code {self.process.returncode}) while "
                        f"waiting for a browser at {self.web_url}"
                    )
                if time.monotonic() >= deadline:
                    raise ViewerError(
                        f"no browser opened {self.web_url} within {timeout:g} s (--wait)"
                    )
        finally:
            sock.setsockopt(zmq.RCVTIMEO, REPLY_TIMEOUT_MS)

    @property
    def pid(self) -> int | None:
        return None if self.process is None else self.process.pid

    # --- shutdown ------------------------------------------------------------------------
    def close(self) -> None:
        """Delete the scene, close every socket, terminate the server's process group."""
        if self.process is None:
            return
        proc, self.process = self.process, None
        atexit.unregister(self.close)
        for i, window in enumerate(self._windows):
            try:
                if i == 0 and proc.poll() is None:
                    window.zmq_socket.setsockopt(zmq.RCVTIMEO, 1000)
                    meshcat.Visualizer(window=window).delete()
            except zmq.ZMQError:
                pass
            finally:
                window.zmq_socket.close(linger=0)
        self._windows = []
        _terminate(proc)

    def __enter__(self) -> MeshcatServer:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def __del__(self) -> None:
        self.close()


def _terminate(proc: subprocess.Popen[bytes]) -> None:
    """SIGTERM the process group of ``proc``, SIGKILL it if it is still there; reap it."""
    for sig in (signal.SIGTERM, signal.SIGKILL):
        if proc.poll() is not None:
            break
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            break
        try:
            proc.wait(TERMINATE_TIMEOUT)
        except subprocess.TimeoutExpired:
            continue
    proc.wait()
    if proc.stdout is not None:
        proc.stdout.close()


def connect(zmq_url: str, web_url: str = "") -> meshcat.Visualizer:
    """A :class:`meshcat.Visualizer` on a running server (replies time out, never hang)."""
    window = ViewerWindow.__new__(ViewerWindow)  # meshcat's __init__ prints the URL
    window.server_proc = None
    window.zmq_url = zmq_url
    window.web_url = web_url
    window.connect_zmq()
    window.zmq_socket.setsockopt(zmq.RCVTIMEO, REPLY_TIMEOUT_MS)
    window.zmq_socket.setsockopt(zmq.SNDTIMEO, REPLY_TIMEOUT_MS)
    window.zmq_socket.setsockopt(zmq.LINGER, 0)
    return meshcat.Visualizer(window=window)
