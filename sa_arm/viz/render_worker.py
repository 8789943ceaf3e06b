"""Rendering off the control loop: a spawned process applies frames to the meshcat server.

The control loop only builds a :class:`~sa_arm.viz.frame.Frame` (a few dozen 4x4 matrices) and
hands it over a pipe; the worker process does the meshcat round trips (about 0.3 ms per node).
When the worker is still busy with earlier frames, :meth:`RenderWorker.submit` drops the new one
instead of waiting, so a slow server or browser never stalls the control loop.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
from typing import Any

from sa_arm.viz.frame import Frame, apply

MAX_IN_FLIGHT = 2
"""Frames handed over but not yet applied, beyond which new frames are dropped."""
JOIN_TIMEOUT = 5.0
"""Time [s] the worker has to finish after it is told to stop, before it is terminated."""


def _run(zmq_url: str, conn: Any, done: Any) -> None:
    from sa_arm.viz.server import connect

    vis = connect(zmq_url)
    try:
        while True:
            try:
                frame = conn.recv()
            except EOFError:  # the control process is gone
                return
            if frame is None:
                return
            apply(vis, frame)
            with done.get_lock():
                done.value += 1
    finally:
        vis.window.zmq_socket.close(linger=0)


class RenderWorker:
    """A render process connected to the server at ``zmq_url``.

    Attributes:
        submitted: Frames handed to the worker.
        dropped: Frames dropped because the worker was busy.
    """

    def __init__(self, zmq_url: str) -> None:
        ctx = mp.get_context("spawn")  # a fresh interpreter: no inherited ZeroMQ context
        recv, self._send = ctx.Pipe(duplex=False)
        self._done = ctx.Value("q", 0)
        self.process = ctx.Process(target=_run, args=(zmq_url, recv, self._done), daemon=True,
                                   name="sa-arm-render")
        self.process.start()
        recv.close()
        self.submitted = 0
        self.dropped = 0

    @property
    def applied(self) -> int:
        return int(self._done.value)

    def submit(self, frame: Frame) -> bool:
        """Hand ``frame`` over unless the worker is behind; returns whether it was sent."""
        if self.submitted - self.applied >= MAX_IN_FLIGHT or not self.process.is_alive():
            self.dropped += 1
            return False
        self._send.send(frame)
        self.submitted += 1
        return True

    def close(self) -> None:
        """Let the worker finish its frames, then stop it (terminate it if it does not)."""
        if self.process.pid is None:
            return
        with contextlib.suppress(BrokenPipeError, OSError):
            self._send.send(None)
        self._send.close()
        self.process.join(JOIN_TIMEOUT)
        if self.process.is_alive():
            self.process.terminate()
            self.process.join(JOIN_TIMEOUT)
        if self.process.is_alive():
            self.process.kill()
            self.process.join()
