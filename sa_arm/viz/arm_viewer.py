"""The arm world in meshcat: Baxter's visual meshes posed from MuJoCo, the compiled MuJoCo geoms
(a toggle), the table, blocks, place marker and obstacles, and the shared-control overlay on the
table.

Nodes (under ``sa_arm/``):

- ``robot/<link>``: one group per URDF link with visuals, at ``xpos/xmat`` of the MuJoCo body the
  link lives in times the link's fixed offset (:func:`sa_arm.viz.baxter_meshes.link_anchors`);
  its visuals below it (``robot/<link>/visual_<k>``).
- ``mujoco/<geom>``: one group per compiled robot geom at ``geom_xpos/geom_xmat`` (collision
  primitives and placeholders), hidden unless ``collision`` is set.
- ``env/<geom>``: the table, obstacles, place marker and blocks, one group per compiled geom,
  posed from ``geom_xpos/geom_xmat`` as well.
- ``workspace``: the planar workspace frame on the table top; the outline of the operator's
  region (``workspace/outline``, :mod:`sa_arm.viz.workspace_outline`) and the overlay live
  below it.
"""

from __future__ import annotations

import meshcat
import mujoco
import numpy as np

from sa_arm.scene import Scene
from sa_arm.viz import shapes
from sa_arm.viz.baxter_meshes import link_anchors, urdf_visuals, visual_geometry
from sa_arm.viz.constants import COLOR_TARGET, ROOT
from sa_arm.viz.frame import SHAPE, Frame
from sa_arm.viz.overlay import Overlay, OverlayState
from sa_arm.viz.pose import pose, table_frame
from sa_arm.viz.stage import setup_stage
from sa_arm.viz.workspace_outline import draw_outline

ENV_GEOMS = ("table", "place")
"""Environment geoms besides ``obstacle_<i>`` and ``block_<i>``."""
EYE = (1.45, -1.35, 0.55)
"""Camera position [m] (front right of the robot, above the table)."""
TARGET = (0.45, -0.25, -0.05)
"""Point the camera orbits [m] (between the robot and the table rectangle)."""


def geom_name(model: mujoco.MjModel, i: int) -> str:
    return model.geom(i).name or f"geom_{i}"


def is_env_geom(name: str) -> bool:
    return name in ENV_GEOMS or name.startswith(("obstacle_", "block_"))


def mujoco_geometry(model: mujoco.MjModel, i: int) -> meshcat.geometry.Geometry:
    """meshcat geometry of compiled geom ``i`` in its own frame (MuJoCo conventions)."""
    kind = int(model.geom_type[i])
    size = model.geom_size[i]
    t = mujoco.mjtGeom
    if kind == t.mjGEOM_BOX:
        return meshcat.geometry.Box((2 * size).tolist())
    if kind == t.mjGEOM_CYLINDER:
        return shapes.cylinder_z(float(size[0]), float(size[1]))
    if kind == t.mjGEOM_CAPSULE:
        return shapes.capsule_z(float(size[0]), float(size[1]))
    if kind == t.mjGEOM_SPHERE:
        return meshcat.geometry.Sphere(float(size[0]))
    if kind == t.mjGEOM_ELLIPSOID:
        return meshcat.geometry.Ellipsoid(size.tolist())
    if kind == t.mjGEOM_PLANE:
        return meshcat.geometry.Box([2 * float(size[0]), 2 * float(size[1]), 1e-3])
    raise ValueError(f"geom {geom_name(model, i)!r}: type {kind} is not drawn")


class ArmViewer:
    """Draws the arm world of one scene and poses it from a MuJoCo ``data``.

    Args:
        model: The compiled physics model (``ArmWorld.model`` or the same MJCF).
        scene: The scene the model was built for.
        collision: Show the compiled MuJoCo geoms of the robot.
        debug_target: Outline the hidden target block (debugging only).
        root: Root node path.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        scene: Scene,
        collision: bool = False,
        debug_target: bool = False,
        root: str = ROOT,
    ) -> None:
        self.model = model
        self.scene = scene
        self.collision = collision
        self.debug_target = debug_target
        self.root = root
        self.workspace = f"{root}/workspace"
        self.overlay = Overlay(self.workspace)
        anchors = link_anchors(model)
        self.visuals = [v for v in urdf_visuals() if v.link in anchors]
        self.links = sorted({v.link for v in self.visuals})
        self.anchors = {link: anchors[link] for link in self.links}
        self.moving_links = [k for k in self.links if self.anchors[k][0] != 0]
        names = [geom_name(model, i) for i in range(model.ngeom)]
        self.env_geoms = [i for i, n in enumerate(names) if is_env_geom(n)]
        self.robot_geoms = [i for i, n in enumerate(names) if not is_env_geom(n)]
        self.moving_env = [i for i in self.env_geoms if model.geom_bodyid[i] != 0]
        self.geom_names = names

    # --- paths -------------------------------------------------------------------------------
    def link_path(self, link: str) -> str:
        return f"{self.root}/robot/{link}"

    def geom_path(self, i: int) -> str:
        group = "env" if i in self.env_geoms else "mujoco"
        return f"{self.root}/{group}/{self.geom_names[i]}"

    # --- drawing -----------------------------------------------------------------------------
    def setup(self, vis: meshcat.Visualizer, data: mujoco.MjData) -> None:
        """Create every object (once), pose the static ones from ``data``, place the camera."""
        setup_stage(vis, EYE, TARGET)
        for item in self.visuals:
            color, opacity = shapes.rgba_color(item.rgba)
            path = f"{self.link_path(item.link)}/visual_{item.index}"
            vis[path].set_object(visual_geometry(item), shapes.material(color, opacity))
            vis[path].set_transform(item.origin)
        model = self.model
        for i in self.env_geoms + self.robot_geoms:
            color, opacity = shapes.rgba_color(model.geom_rgba[i])
            if self.debug_target and self.geom_names[i] == f"block_{self.scene.target}":
                color = COLOR_TARGET
            vis[f"{self.geom_path(i)}/{SHAPE}"].set_object(
                mujoco_geometry(model, i), shapes.material(color, opacity)
            )
        vis[f"{self.root}/mujoco"].set_property("visible", bool(self.collision))
        vis[self.workspace].set_transform(table_frame())
        draw_outline(vis, self.workspace)
        self.overlay.setup(vis)
        static = Frame()
        for link in self.links:
            if link not in self.moving_links:
                static.transform(self.link_path(link), self.link_pose(data, link))
        for i in self.env_geoms + self.robot_geoms:
            static.transform(self.geom_path(i), self.geom_pose(data, i))
        from sa_arm.viz.frame import apply

        apply(vis, static)

    def link_pose(self, data: mujoco.MjData, link: str) -> np.ndarray:
        """World pose of a URDF link: its body's ``xpos/xmat`` times the fixed offset."""
        body, offset = self.anchors[link]
        return pose(data.xpos[body], data.xmat[body]) @ offset

    @staticmethod
    def geom_pose(data: mujoco.MjData, i: int) -> np.ndarray:
        return pose(data.geom_xpos[i], data.geom_xmat[i])

    def frame(
        self, data: mujoco.MjData, state: OverlayState | None = None, collision: bool | None = None
    ) -> Frame:
        """Poses of every moving node for ``data`` (and the overlay for ``state``).

        Args:
            data: MuJoCo data after ``mj_kinematics`` / ``mj_step``.
            state: Overlay state in the planar frame, or None.
            collision: Pose the robot's MuJoCo geoms too (default: when they are shown).
        """
        f = Frame()
        for link in self.moving_links:
            f.transform(self.link_path(link), self.link_pose(data, link))
        for i in self.moving_env:
            f.transform(self.geom_path(i), self.geom_pose(data, i))
        if self.collision if collision is None else collision:
            for i in self.robot_geoms:
                if self.model.geom_bodyid[i] != 0:
                    f.transform(self.geom_path(i), self.geom_pose(data, i))
        if state is not None:
            f.extend(self.overlay.frame(state))
        return f
