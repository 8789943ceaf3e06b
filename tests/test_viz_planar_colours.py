"""The planar view colours object ``i`` like the arm world's ``block_i`` (it drew all grey, so
objects could not be matched between the two views); the hidden target is marked only when
debugging.

The colours are read back from a loopback server and compared with the compiled MJCF's
``geom_rgba`` of the blocks.
"""

from __future__ import annotations

import base64
import re

import mujoco
import numpy as np
import umsgpack

from sa_arm.scene import sample_scene
from sa_arm.viz.constants import COLOR_TARGET
from sa_arm.viz.planar_viewer import PlanarViewer
from sa_arm.viz.server import MeshcatServer
from sa_arm.worlds.arm.scene_mjcf import physics_mjcf

OBJECT = "/meshcat/sa_arm/workspace/scene/object_{}/shape"


def _object_colours(vis, n: int) -> list[int]:
    objects = {}
    for blob in re.findall(r'base64,([A-Za-z0-9+/=]+)"', vis.static_html()):
        cmd = umsgpack.unpackb(base64.b64decode(blob))
        if isinstance(cmd, dict) and cmd.get("type") == "set_object":
            objects[cmd["path"]] = cmd["object"]
    return [int(objects[OBJECT.format(i)]["materials"][0]["color"]) for i in range(n)]


def _rgb(colour: int) -> np.ndarray:
    return np.array([(colour >> 16) & 255, (colour >> 8) & 255, colour & 255])


def test_planar_objects_have_the_arm_blocks_colours() -> None:
    scene = sample_scene("obstacles", 3)
    model = mujoco.MjModel.from_xml_string(physics_mjcf(scene))
    n = len(scene.objects)
    blocks = [model.geom_rgba[model.geom(f"block_{i}").id][:3] * 255 for i in range(n)]
    with MeshcatServer() as server:
        vis = server.visualizer()
        PlanarViewer(scene).setup(vis)
        plain = _object_colours(vis, n)
        vis.delete()
        PlanarViewer(scene, debug_target=True).setup(vis)
        debug = _object_colours(vis, n)
    for i in range(n):
        assert np.abs(_rgb(plain[i]) - blocks[i]).max() <= 1.0, i  # 8-bit rounding
    target = int(scene.target)
    assert debug[target] == COLOR_TARGET
    assert [c for i, c in enumerate(debug) if i != target] == [
        c for i, c in enumerate(plain) if i != target
    ]
