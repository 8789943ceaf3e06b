"""Rendering off the control loop: a worker process applies frames to the meshcat server.

The control loop only builds a :class:`~sa_arm.viz.frame.Frame` (a few dozen 4x4 matrices) and
writes it, pickled, to the worker's stdin; the worker (``python -m sa_arm.viz.render_worker
ZMQ_URL``) does the meshcat round trips (about 0.3 ms per node) and acknowledges each frame with
one byte on its stdout. When the worker is still busy with earlier frames,
:meth:`RenderWorker.submit` drops the new one instead of waiting, so a slow server or browser
never stalls the control loop. The worker exits at the end of its input, i.e. also when the
control process dies.
"""

from __future__ import annotations

import contextlib
import os
import pickle
import struct
import subprocess
import sys
import time

from sa_arm.viz.frame import Frame, apply

MAX_IN_FLIGHT = 2
"""Frames handed over but not yet applied, beyond which new frames are dropped."""
START_TIMEOUT = 30.0
"""Time [s] the worker has to connect to the server."""
JOIN_TIMEOUT = 5.0
"""Time [s] the worker has to finish after its input is closed, before it is killed."""
_HEADER = struct.Struct("<Q")


class RenderWorker:
    """A render process connected to the server at ``zmq_url``.

    Attributes:
        submitted: Frames handed to the worker.
        dropped: Frames dropped because the worker was busy.
    """

    def __init__(self, zmq_url: str) -> None:
        self.process: subprocess.Popen[bytes] | None = subprocess.Popen(
            [sys.executable, "-m", "sa_arm.viz.render_worker", zmq_url],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
        )
        assert self.process.stdout is not None
        self._ack = self.process.stdout.fileno()
        self.submitted = 0
        self.dropped = 0
        self.applied = 0
        deadline = time.monotonic() + START_TIMEOUT
        while not os.read(self._ack, 1):  # b"R" when connected; b"" if it died
            if time.monotonic() > deadline or self.process.poll() is not None:
                self.close()
                raise RuntimeError("the render worker did not start")
        os.set_blocking(self._ack, False)

    def _poll_acks(self) -> None:
        with contextlib.suppress(BlockingIOError):
            self.applied += len(os.read(self._ack, 4096))

    def submit(self, frame: Frame) -> bool:
        """Hand ``frame`` over unless the worker is behind; returns whether it was sent."""
        self._poll_acks()
        proc = self.process
        busy = self.submitted - self.applied >= MAX_IN_FLIGHT
        if proc is None or proc.poll() is not None or busy:
            self.dropped += 1
            return False
        data = pickle.dumps(frame, protocol=pickle.HIGHEST_PROTOCOL)
        assert proc.stdin is not None
        proc.stdin.write(_HEADER.pack(len(data)) + data)
        proc.stdin.flush()
        self.submitted += 1
        return True

    def close(self) -> None:
        """Close the worker's input (it finishes its frames and exits); kill it if it hangs."""
        proc, self.process = self.process, None
        if proc is None:
            return
        try:
            if proc.stdin is not None:
                proc.stdin.close()
        except OSError:
            pass
        try:
            proc.wait(JOIN_TIMEOUT)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        if proc.stdout is not None:
            proc.stdout.close()


def _read_exact(stream: object, n: int) -> bytes:
    buf = b""
    while len(buf) < n:
        chunk = stream.read(n - len(buf))  # type: ignore[attr-defined]
        if not chunk:
            return b""
        buf += chunk
    return buf


def main(argv: list[str] | None = None) -> None:
    from sa_arm.viz.server import connect

    args = sys.argv[1:] if argv is None else argv
    vis = connect(args[0])
    stdin, stdout = sys.stdin.buffer, sys.stdout.buffer
    stdout.write(b"R")
    stdout.flush()
    try:
        while True:
            header = _read_exact(stdin, _HEADER.size)
            if not header:
                return
            frame = pickle.loads(_read_exact(stdin, _HEADER.unpack(header)[0]))
            apply(vis, frame)
            stdout.write(b".")
            stdout.flush()
    finally:
        vis.window.zmq_socket.close(linger=0)


if __name__ == "__main__":
    main()
