"""The meshcat server: loopback only, always shut down, no orphan when its parent dies."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from sa_arm.viz.server import MeshcatServer

pytestmark = pytest.mark.skipif(not Path("/proc/net/tcp").exists(), reason="needs Linux /proc")


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return False
    return state != "Z"


def _listening(pid: int) -> list[tuple[str, int]]:
    """(address hex, port) of every listening TCP socket of process ``pid`` (from /proc)."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            link = os.readlink(fd)
        except OSError:
            continue
        if link.startswith("socket:["):
            inodes.add(link[8:-1])
    out = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(table).read_text().splitlines()[1:]:
            cols = line.split()
            local, state, inode = cols[1], cols[3], cols[9]
            if state == "0A" and inode in inodes:
                addr, port = local.split(":")
                out.append((addr, int(port, 16)))
    return out


def test_server_listens_on_loopback_only_and_is_shut_down() -> None:
    server = MeshcatServer()
    pid = server.pid
    assert pid is not None
    try:
        sockets = _listening(pid)
        assert len(sockets) == 2, sockets  # ZeroMQ commands and the web server
        assert all(addr == "0100007F" for addr, _ in sockets), sockets  # 127.0.0.1 only
        ports = {port for _, port in sockets}
        assert server.web_url.startswith("http://127.0.0.1:")
        assert int(server.web_url.split(":")[2].split("/")[0]) in ports
        vis = server.visualizer()
        vis["probe"].set_object(__import__("meshcat").geometry.Box([0.1, 0.1, 0.1]))
    finally:
        server.close()
    assert not _alive(pid)
    server.close()  # idempotent


def test_server_exits_when_its_parent_is_killed(tmp_path: Path) -> None:
    script = (
        "import os, sys\n"
        "from sa_arm.viz.server import MeshcatServer\n"
        "s = MeshcatServer()\n"
        "print(s.pid, flush=True)\n"
        "os._exit(0)\n"  # no cleanup: as if killed
    )
    out = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=60, check=True
    )
    pid = int(out.stdout.split()[-1])
    deadline = time.monotonic() + 10
    while _alive(pid) and time.monotonic() < deadline:
        time.sleep(0.1)
    alive = _alive(pid)
    if alive:
        os.killpg(pid, 9)
    assert not alive, "the meshcat server outlived its parent"


def test_waiting_for_a_browser_ends_when_one_connects() -> None:
    """``view --wait`` returns once a websocket client opens the page (here tornado's)."""
    import asyncio
    import threading

    import tornado.ioloop
    import tornado.websocket

    with MeshcatServer() as server:
        vis = server.visualizer()
        ws_url = server.web_url.replace("http://", "ws://").replace("/static/", "/")

        def browser() -> None:
            time.sleep(1.5)  # the wait has begun

            async def connect() -> None:
                conn = await tornado.websocket.websocket_connect(ws_url)
                await asyncio.sleep(1.0)  # a browser stays; the server checks every 0.1 s
                conn.close()

            tornado.ioloop.IOLoop().run_sync(connect, timeout=30)

        t = threading.Thread(target=browser)
        start = time.monotonic()
        t.start()
        server.wait_for_browser(vis, timeout=60)
        waited = time.monotonic() - start
        t.join(30)
        assert 1.0 < waited < 30
        vis.delete()  # the socket is usable again after the wait


def test_waiting_for_a_browser_that_never_comes_is_a_viewer_error() -> None:
    """No bare zmq.Again (meshcat's wait on a 30 s reply timeout): a ViewerError names the URL."""
    from sa_arm.viz.server import ViewerError

    with MeshcatServer() as server:
        vis = server.visualizer()
        start = time.monotonic()
        with pytest.raises(ViewerError, match=r"no browser opened http://127\.0\.0\.1:\d+"):
            server.wait_for_browser(vis, timeout=2.0)
        assert time.monotonic() - start < 10
        with pytest.raises(ValueError, match="timeout"):
            server.wait_for_browser(vis, timeout=float("nan"))
