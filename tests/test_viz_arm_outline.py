"""The arm view outlines the operator's planar region on the table (it drew only the table).

Read back from a loopback server (the commands a browser gets) and checked against the world's
own table map (:func:`sa_arm.worlds.arm.table_frame.base_to_planar`): the strips' footprints
surround ``[0, W] x [0, H]`` without covering any of it, and lie on the table top.
"""

from __future__ import annotations

import base64
import re

import mujoco
import numpy as np
import umsgpack

from sa_arm.constants import WORKSPACE_SIZE
from sa_arm.scene import sample_scene
from sa_arm.viz.arm_poser import ArmPoser
from sa_arm.viz.arm_viewer import ArmViewer
from sa_arm.viz.server import MeshcatServer
from sa_arm.worlds.arm.constants import PLACE_MARKER_HEIGHT, TABLE_TOP_Z
from sa_arm.worlds.arm.table_frame import base_to_planar, planar_to_base

OUTLINE = "/meshcat/sa_arm/workspace/outline/"
REGION_BASE = ((0.42, 0.82), (-0.50, -0.10))
"""The operator's region in Baxter's base frame, x and y ranges [m] (the audit's reading of
the table map: planar (0, 0) is base (0.42, -0.10), planar +y is base +x)."""


def _scene_commands(vis) -> list[dict]:
    cmds = []
    for blob in re.findall(r'base64,([A-Za-z0-9+/=]+)"', vis.static_html()):
        cmd = umsgpack.unpackb(base64.b64decode(blob))
        if isinstance(cmd, dict):
            cmds.append(cmd)
    return cmds


def _world(transforms: dict[str, np.ndarray], path: str) -> np.ndarray:
    parts = path.strip("/").split("/")
    m = np.eye(4)
    for k in range(1, len(parts) + 1):
        m = m @ transforms.get("/" + "/".join(parts[:k]), np.eye(4))
    return m


def test_the_arm_view_outlines_the_planar_region_on_the_table() -> None:
    scene = sample_scene("open", 0)
    poser = ArmPoser(scene)
    mujoco.mj_kinematics(poser.model, poser.data)
    with MeshcatServer() as server:
        vis = server.visualizer()
        ArmViewer(poser.model, scene).setup(vis, poser.data)
        cmds = _scene_commands(vis)
    transforms = {
        c["path"]: np.array(c["matrix"], float).reshape(4, 4).T
        for c in cmds
        if c["type"] == "set_transform"
    }
    boxes = {
        c["path"]: c["object"]["geometries"][0]
        for c in cmds
        if c["type"] == "set_object" and c["path"].startswith(OUTLINE)
    }
    assert len(boxes) == 4
    w, h = WORKSPACE_SIZE
    footprints = []  # planar (x0, x1, y0, y1) of each strip, via the world's own table map
    for path, geom in boxes.items():
        assert geom["type"] == "BoxGeometry"
        m = _world(transforms, path)
        half = np.array([geom["width"], geom["height"], geom["depth"]]) / 2
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        world = (m[:3, :3] @ (corners * half).T).T + m[:3, 3]
        assert world[:, 2].min() >= TABLE_TOP_Z - 1e-9  # on the table, not in it
        assert world[:, 2].max() > TABLE_TOP_Z + PLACE_MARKER_HEIGHT  # above the place disc
        p = base_to_planar(world[:, :2])
        footprints.append((p[:, 0].min(), p[:, 0].max(), p[:, 1].min(), p[:, 1].max()))
    fp = np.array(footprints)
    # no strip covers the inside of the region
    overlap_x = np.minimum(fp[:, 1], w) - np.maximum(fp[:, 0], 0.0)
    overlap_y = np.minimum(fp[:, 3], h) - np.maximum(fp[:, 2], 0.0)
    assert (np.minimum(overlap_x, overlap_y) < 1e-9).all()
    # every point of the region's boundary is under a strip
    s = np.linspace(0.0, 1.0, 41)
    boundary = np.concatenate(
        [np.c_[s * w, 0 * s], np.c_[s * w, 0 * s + h], np.c_[0 * s, s * h], np.c_[0 * s + w, s * h]]
    )
    inside = (
        (boundary[:, None, 0] >= fp[None, :, 0] - 1e-9)
        & (boundary[:, None, 0] <= fp[None, :, 1] + 1e-9)
        & (boundary[:, None, 1] >= fp[None, :, 2] - 1e-9)
        & (boundary[:, None, 1] <= fp[None, :, 3] + 1e-9)
    )
    assert inside.any(axis=1).all()
    # the region is where the audit read it on the table
    corners = planar_to_base(np.array([[0, 0], [w, 0], [w, h], [0, h]], float))
    np.testing.assert_allclose(sorted(set(np.round(corners[:, 0], 9))), REGION_BASE[0])
    np.testing.assert_allclose(sorted(set(np.round(corners[:, 1], 9))), REGION_BASE[1])
