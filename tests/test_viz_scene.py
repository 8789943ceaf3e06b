"""Scene trees on a loopback meshcat server, checked against MuJoCo's own poses.

The scene is read back from the server (``static_html``: every command it holds), so the tests
check what a browser would draw, not the viewers' own return values.
"""

from __future__ import annotations

import base64
import re

import meshcat
import numpy as np
import pytest
import umsgpack

from sa_arm.scene import sample_scene
from sa_arm.viz.arm_viewer import ArmViewer
from sa_arm.viz.constants import ARROW_SCALE, COLOR_TARGET
from sa_arm.viz.frame import apply
from sa_arm.viz.overlay import OverlayState
from sa_arm.viz.planar_viewer import PlanarViewer
from sa_arm.viz.server import MeshcatServer
from sa_arm.worlds.arm.table_frame import planar_vector_to_base
from sa_arm.worlds.arm.world import ArmWorld

PREFIX = "/meshcat/sa_arm/"


def server_scene(vis: meshcat.Visualizer) -> tuple[dict[str, np.ndarray], dict[str, dict]]:
    """Transforms (path -> 4x4) and objects (path -> three.js JSON) the server holds."""
    html = vis.static_html()
    transforms, objects = {}, {}
    for blob in re.findall(r'base64,([A-Za-z0-9+/=]+)"', html):
        cmd = umsgpack.unpackb(base64.b64decode(blob))
        if not isinstance(cmd, dict):
            continue
        if cmd.get("type") == "set_transform":
            transforms[cmd["path"]] = np.array(cmd["matrix"], dtype=float).reshape(4, 4).T
        elif cmd.get("type") == "set_object":
            objects[cmd["path"]] = cmd["object"]
    return transforms, objects


def world_pose(transforms: dict[str, np.ndarray], path: str) -> np.ndarray:
    """Pose of ``path`` in the world: the product of every ancestor's transform."""
    parts = path.strip("/").split("/")
    m = np.eye(4)
    for k in range(1, len(parts) + 1):
        m = m @ transforms.get("/" + "/".join(parts[:k]), np.eye(4))
    return m


@pytest.fixture(scope="module")
def server():
    with MeshcatServer() as s:
        yield s


@pytest.fixture(scope="module")
def arm_world() -> ArmWorld:
    world = ArmWorld()
    world.reset(sample_scene("obstacles", 2))
    for _ in range(6):
        world.step(np.array([0.15, 0.1]), False)
    return world


def state(position, a_u, a_r=(np.nan, np.nan), a_s=(0.0, 0.0), height=0.02, alpha=0.3):
    return OverlayState(
        np.asarray(position, float),
        height,
        np.asarray(a_u, float),
        np.asarray(a_r, float),
        np.asarray(a_s, float),
        alpha,
        np.full((4, 2), 0.2),
        np.full(4, 0.04),
        np.array([0.1, 0.6, 0.2, 0.1]),
    )


def test_arm_geoms_are_posed_from_mujoco(server, arm_world) -> None:
    model, data = arm_world.model, arm_world.data
    vis = server.visualizer()
    viewer = ArmViewer(model, arm_world.scene, collision=True)
    viewer.setup(vis, data)
    apply(vis, viewer.frame(data))
    transforms, objects = server_scene(vis)
    for i in range(model.ngeom):
        name = model.geom(i).name
        group = (
            "env"
            if name in ("table", "place") or name.startswith(("block_", "obstacle_"))
            else "mujoco"
        )
        path = f"{PREFIX}{group}/{name}"
        assert f"{path}/shape" in objects, f"no node for geom {name}"
        m = world_pose(transforms, path)
        np.testing.assert_allclose(m[:3, 3], data.geom_xpos[i], atol=1e-9, err_msg=name)
        np.testing.assert_allclose(
            m[:3, :3], data.geom_xmat[i].reshape(3, 3), atol=1e-9, err_msg=name
        )


def test_arm_links_carry_the_urdf_meshes_at_the_body_poses(server, arm_world) -> None:
    model, data = arm_world.model, arm_world.data
    vis = server.visualizer()
    viewer = ArmViewer(model, arm_world.scene)
    viewer.setup(vis, data)
    apply(vis, viewer.frame(data))
    transforms, objects = server_scene(vis)
    for link in ("right_upper_shoulder", "right_lower_elbow", "right_wrist", "r_gripper_l_finger"):
        body = model.body(link).id
        m = world_pose(transforms, f"{PREFIX}robot/{link}")
        np.testing.assert_allclose(m[:3, 3], data.xpos[body], atol=1e-9)
        np.testing.assert_allclose(m[:3, :3], data.xmat[body].reshape(3, 3), atol=1e-9)
    wrist = objects[f"{PREFIX}robot/right_wrist/visual_0"]
    assert wrist["geometries"][0]["format"] == "dae"
    assert "<COLLADA" in wrist["geometries"][0]["data"]
    # the gripper frame the arm world reports sits below the wrist mesh's link, 0.27 m along z
    site = data.site_xpos[model.site("right_gripper").id]
    wrist_pose = world_pose(transforms, f"{PREFIX}robot/right_wrist")
    np.testing.assert_allclose(np.linalg.norm(site - wrist_pose[:3, 3]), 0.27, atol=0.01)


def test_arm_arrow_points_along_the_command_on_the_table(server, arm_world) -> None:
    vis = server.visualizer()
    viewer = ArmViewer(arm_world.model, arm_world.scene)
    viewer.setup(vis, arm_world.data)
    a_u = np.array([0.2, -0.1])
    apply(vis, viewer.frame(arm_world.data, state((0.1, 0.2), a_u, height=0.1)))
    transforms, _ = server_scene(vis)
    m = world_pose(transforms, f"{PREFIX}workspace/overlay/a_u")
    expected = np.append(planar_vector_to_base(a_u), 0.0)
    np.testing.assert_allclose(m[:3, 0], expected / np.linalg.norm(expected), atol=1e-9)
    shaft = world_pose(transforms, f"{PREFIX}workspace/overlay/a_u/shaft")
    np.testing.assert_allclose(
        np.linalg.norm(shaft[:3, 0]), ARROW_SCALE * np.hypot(*a_u), rtol=1e-9
    )


def test_planar_nodes_and_arrow_direction(server) -> None:
    scene = sample_scene("obstacles", 4)
    vis = server.visualizer()
    vis.delete()
    viewer = PlanarViewer(scene)
    viewer.setup(vis)
    a_u = np.array([-0.1, 0.25])
    apply(vis, viewer.frame(state(scene.start, a_u)))
    transforms, objects = server_scene(vis)
    for name in [
        "area",
        "place",
        "gripper/shape",
        *[f"object_{i}/shape" for i in range(4)],
        *[f"obstacle_{i}" for i in range(len(scene.obstacles))],
    ]:
        assert f"{PREFIX}workspace/scene/{name}" in objects, name
    m = world_pose(transforms, f"{PREFIX}workspace/overlay/a_u")
    np.testing.assert_allclose(m[:3, 0], np.append(a_u, 0) / np.hypot(*a_u), atol=1e-9)
    gripper = world_pose(transforms, f"{PREFIX}workspace/scene/gripper")
    origin = world_pose(transforms, f"{PREFIX}workspace")
    np.testing.assert_allclose(gripper[:2, 3] - origin[:2, 3], scene.start, atol=1e-12)
    # each object has its own block colour (test_viz_planar_colours); none is the target's
    # debugging colour unless debugging
    colors = [
        objects[f"{PREFIX}workspace/scene/object_{i}/shape"]["materials"][0]["color"]
        for i in range(4)
    ]
    assert len(set(colors)) == 4 and COLOR_TARGET not in colors


def test_urdf_colours_are_validated_naming_the_visual() -> None:
    from sa_arm.viz.baxter_meshes import DEFAULT_RGBA, parse_rgba, urdf_visuals
    from sa_arm.worlds.arm.urdf import UrdfError

    assert parse_rgba("0.1 0.2 0.3 0.4", "v") == (0.1, 0.2, 0.3, 0.4)
    assert parse_rgba(None, "v") == DEFAULT_RGBA
    for bad in ("0.1 0.2 0.3", "0.1 0.2 0.3 1.5", "nan 0 0 1", "red 0 0 1"):
        with pytest.raises(UrdfError, match=r"visual 0 of link 'head': rgba must be four"):
            parse_rgba(bad, "visual 0 of link 'head'")
    # the installed Baxter URDF's own colours all pass
    visuals = urdf_visuals()
    assert visuals and all(0.0 <= min(v.rgba) <= max(v.rgba) <= 1.0 for v in visuals)
