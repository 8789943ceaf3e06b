"""Frames cross to the render process as data: encoded bytes in meshcat's own wire form."""

from __future__ import annotations

import meshcat.geometry as g
import numpy as np
import pytest
import umsgpack

from sa_arm.viz.frame import Frame
from sa_arm.viz.render_worker import TRANSFORM, WIRE, decode_frame, encode_frame


def _scene_paths(vis) -> set[tuple[str, str]]:
    """(type, path) of every command the server replays into a new page (its scene state)."""
    import base64
    import re

    blobs = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]*)", vis.static_html())
    commands = [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]
    return {(c["type"], c["path"]) for c in commands if "render_probe" in c["path"]}


def test_every_command_kind_survives_the_encoding():
    f = Frame()
    m = np.arange(16.0).reshape(4, 4)  # not a rigid transform: a check of element order
    f.transform("arm/link", m)
    f.object("heatmap/shape", g.Mesh(g.Box([0.1, 0.2, 0.3])))
    f.prop("arm/link", "visible", False)
    f.delete("trail")
    out = list(decode_frame(encode_frame(f)))
    assert [(code, path) for code, path, _ in out] == [
        (TRANSFORM, "arm/link"),
        (WIRE, "heatmap/shape"),
        (WIRE, "arm/link"),
        (WIRE, "trail"),
    ]
    np.testing.assert_array_equal(out[0][2], m)
    # meshcat's protocol: [type, "/meshcat/<path>", msgpack of the lowered command]
    kind, path, body = out[1][2]
    assert (kind, path) == (b"set_object", b"/meshcat/heatmap/shape")
    obj = umsgpack.unpackb(body)["object"]
    geometry = obj["geometries"][0]
    assert geometry["type"] == "BoxGeometry"
    assert (geometry["width"], geometry["height"], geometry["depth"]) == (0.1, 0.2, 0.3)
    kind, path, body = out[2][2]
    assert (kind, path) == (b"set_property", b"/meshcat/arm/link")
    assert umsgpack.unpackb(body)["property"] == "visible"
    assert umsgpack.unpackb(body)["value"] is False
    assert out[3][2][:2] == [b"delete", b"/meshcat/trail"]


def test_truncated_or_unknown_bytes_are_refused():
    f = Frame()
    f.transform("a", np.eye(4))
    data = encode_frame(f)
    with pytest.raises(ValueError, match="truncated"):
        list(decode_frame(data[:-1]))
    with pytest.raises(ValueError, match="unknown command code 7"):
        list(decode_frame(bytes([7]) + data[1:]))
    with pytest.raises(ValueError, match="unknown kind"):
        bad = Frame()
        bad.commands.append(("explode", "a", None))
        encode_frame(bad)


def test_the_worker_applies_encoded_frames_to_a_live_server():
    import time

    from sa_arm.viz.render_worker import RenderWorker
    from sa_arm.viz.server import MeshcatServer

    with MeshcatServer() as server:
        vis = server.visualizer()
        assert not _scene_paths(vis)
        worker = RenderWorker(server.zmq_url)
        try:
            f = Frame()
            f.object("render_probe/shape", g.Mesh(g.Box([0.1, 0.2, 0.3])))
            f.transform("render_probe", np.eye(4))
            assert worker.submit(f)
            deadline = time.monotonic() + 20.0
            while worker.applied < 1 and time.monotonic() < deadline:
                worker._poll_acks()
                time.sleep(0.01)
            assert worker.applied == 1
        finally:
            worker.close()
        # the server's scene now holds the object and its transform, as meshcat commands
        assert _scene_paths(vis) == {
            ("set_object", "/meshcat/render_probe/shape"),
            ("set_transform", "/meshcat/render_probe"),
        }
