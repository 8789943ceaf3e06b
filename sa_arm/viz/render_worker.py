"""Rendering off the control loop: a worker process applies frames to the meshcat server.

The control loop only builds a :class:`~sa_arm.viz.frame.Frame` (a few dozen 4x4 matrices) and
writes it, encoded as data (:func:`encode_frame`: never pickled), to the worker's stdin; the
worker (``python -m sa_arm.viz.render_worker ZMQ_URL``) does the meshcat round trips (about
0.3 ms per node) and acknowledges each frame with one byte on its stdout. When the worker is
still busy with earlier frames, :meth:`RenderWorker.submit` drops the new one instead of
waiting, so a slow server or browser never stalls the control loop. The worker exits at the end
of its input, i.e. also when the control process dies.
"""

from __future__ import annotations

import contextlib
import os
import struct
import subprocess
import sys
import time
from collections.abc import Iterator
from typing import Any

import meshcat
import numpy as np
import umsgpack
from meshcat.commands import Delete, SetObject, SetProperty
from meshcat.path import Path

from sa_arm.viz.frame import Frame

MAX_IN_FLIGHT = 2
"""Frames handed over but not yet applied, beyond which new frames are dropped."""
START_TIMEOUT = 30.0
"""Time [s] the worker has to connect to the server."""
JOIN_TIMEOUT = 5.0
"""Time [s] the worker has to finish after its input is closed, before it is killed."""
_HEADER = struct.Struct("<Q")
_COMMAND = struct.Struct("<BII")
"""Per command: kind code, path length, body length [bytes]."""
TRANSFORM, WIRE = 0, 1
"""Command codes: a 4x4 float64 transform (the worker sends it), or a command already in
meshcat's wire form (``(type, path, msgpack)``: objects, properties, deletions; rare)."""
ROOT = Path(("meshcat",))
"""meshcat's root path, under which :class:`meshcat.Visualizer` paths lie."""


def _wire(kind: str, path: str, payload: Any) -> bytes:
    """A non-transform command in meshcat's wire form: type, path and msgpack body, each
    length-prefixed (the bytes ``meshcat.Visualizer`` would send for it)."""
    full = ROOT.append(path)
    if kind == "object":
        command: SetObject | SetProperty | Delete = SetObject(payload, None, full)
    elif kind == "property":
        command = SetProperty(payload[0], payload[1], full)
    elif kind == "delete":
        command = Delete(full)
    else:
        raise ValueError(f"frame command: unknown kind {kind!r}")
    data = command.lower()
    parts = (data["type"].encode(), data["path"].encode(), umsgpack.packb(data))
    return b"".join(_HEADER.pack(len(part)) + part for part in parts)


def encode_frame(frame: Frame) -> bytes:
    """``frame`` as bytes of data only, for :func:`decode_frame` in the worker.

    A transform is its path (UTF-8) and 16 float64 (row-major): cheap enough for the control
    loop. Every other command is lowered to meshcat's own wire form here (:func:`_wire`).
    """
    out = []
    for kind, path, payload in frame.commands:
        if kind == "transform":
            code, body = TRANSFORM, np.asarray(payload, dtype=np.float64).reshape(16).tobytes()
        else:
            code, body = WIRE, _wire(kind, path, payload)
        name = path.encode()
        out.append(_COMMAND.pack(code, len(name), len(body)) + name + body)
    return b"".join(out)


def decode_frame(data: bytes) -> Iterator[tuple[int, str, bytes | np.ndarray | list[bytes]]]:
    """The commands of :func:`encode_frame`'s bytes: ``(TRANSFORM, path, 4x4 matrix)`` or
    ``(WIRE, path, [type, full path, msgpack body])``.

    Raises:
        ValueError: truncated or malformed bytes.
    """
    view, at = memoryview(data), 0
    while at < len(view):
        if at + _COMMAND.size > len(view):
            raise ValueError("render frame: truncated command header")
        code, n_path, n_body = _COMMAND.unpack_from(view, at)
        at += _COMMAND.size
        if at + n_path + n_body > len(view):
            raise ValueError("render frame: truncated command")
        path = bytes(view[at : at + n_path]).decode()
        body = bytes(view[at + n_path : at + n_path + n_body])
        at += n_path + n_body
        if code == TRANSFORM:
            if len(body) != 128:
                raise ValueError(f"render frame: a transform of {len(body)} bytes, expected 128")
            yield code, path, np.frombuffer(body, dtype=np.float64).reshape(4, 4)
        elif code == WIRE:
            parts, k = [], 0
            for _ in range(3):
                if k + _HEADER.size > len(body):
                    raise ValueError("render frame: truncated wire command")
                (n,) = _HEADER.unpack_from(body, k)
                parts.append(body[k + _HEADER.size : k + _HEADER.size + n])
                k += _HEADER.size + n
            yield code, path, parts
        else:
            raise ValueError(f"render frame: unknown command code {code}")


def apply_encoded(vis: meshcat.Visualizer, data: bytes) -> None:
    """Send the commands of :func:`encode_frame`'s bytes to the server of ``vis``."""
    socket = vis.window.zmq_socket
    for code, path, payload in decode_frame(data):
        if code == TRANSFORM:
            vis[path].set_transform(payload)
        else:
            socket.send_multipart(payload)
            socket.recv()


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
        data = encode_frame(frame)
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
            apply_encoded(vis, _read_exact(stdin, _HEADER.unpack(header)[0]))
            stdout.write(b".")
            stdout.flush()
    finally:
        vis.window.zmq_socket.close(linger=0)


if __name__ == "__main__":
    main()
