"""The planar world in meshcat: workspace, objects, place location, obstacles, gripper, and the
shared-control overlay (:mod:`sa_arm.viz.overlay`).

The workspace ``[0, W] x [0, H]`` lies in the world's z = 0 plane, centred at the origin. Object
``i`` has the colour of the arm world's ``block_i`` (:data:`~sa_arm.viz.constants.OBJECT_COLORS`),
so the same object can be found in both views; the operator's hidden target is not marked
unless ``debug_target`` is set.
"""

from __future__ import annotations

import meshcat
import numpy as np

from sa_arm.constants import WORKSPACE_SIZE
from sa_arm.scene import Box, Disc, Scene
from sa_arm.viz import shapes
from sa_arm.viz.constants import (
    COLOR_GRIPPER,
    COLOR_OBSTACLE,
    COLOR_PLACE,
    COLOR_TARGET,
    COLOR_WORKSPACE,
    OBJECT_COLORS,
    PLACE_DISC_HEIGHT,
    PLANAR_HEIGHT,
    ROOT,
)
from sa_arm.viz.frame import SHAPE, Frame
from sa_arm.viz.overlay import Overlay, OverlayState
from sa_arm.viz.pose import translation
from sa_arm.viz.stage import setup_stage

OBJECT_HEIGHT = 0.01
"""Drawn thickness of objects and obstacles [m]."""
GRIPPER_RADIUS = 0.01
"""Drawn radius of the point gripper [m]."""
EYE = (0.0, -0.42, 0.55)
"""Camera position [m]: above the operator's side of the workspace."""


class PlanarViewer:
    """Draws one planar scene and poses it from :class:`OverlayState` s.

    Args:
        scene: The scene.
        debug_target: Colour the hidden target (debugging only: the operator's target is
            hidden from everyone else).
        root: Root node path.
    """

    def __init__(self, scene: Scene, debug_target: bool = False, root: str = ROOT) -> None:
        self.scene = scene
        self.debug_target = debug_target
        self.root = root
        self.workspace = f"{root}/workspace"
        self.overlay = Overlay(self.workspace)

    def node(self, name: str) -> str:
        return f"{self.workspace}/scene/{name}"

    def workspace_pose(self) -> np.ndarray:
        """Planar frame -> world: the workspace centred at the origin."""
        return translation(-WORKSPACE_SIZE[0] / 2, -WORKSPACE_SIZE[1] / 2, 0.0)

    def setup(self, vis: meshcat.Visualizer) -> None:
        """Create every object (once) and place the camera."""
        s = self.scene
        setup_stage(vis, EYE)
        vis[self.workspace].set_transform(self.workspace_pose())
        w, h = WORKSPACE_SIZE
        vis[self.node("area")].set_object(
            meshcat.geometry.Box([w, h, 0.002]), shapes.material(COLOR_WORKSPACE)
        )
        vis[self.node("area")].set_transform(translation(w / 2, h / 2, -0.001))
        vis[self.node("place")].set_object(
            shapes.cylinder_z(s.place_radius, PLACE_DISC_HEIGHT / 2),
            shapes.material(COLOR_PLACE, opacity=0.7),
        )
        vis[self.node("place")].set_transform(
            translation(s.place[0], s.place[1], PLACE_DISC_HEIGHT / 2)
        )
        for i, obs in enumerate(s.obstacles):
            path = self.node(f"obstacle_{i}")
            if isinstance(obs, Disc):
                geom = shapes.cylinder_z(obs.radius, OBJECT_HEIGHT)
            elif isinstance(obs, Box):
                hx, hy = obs.half_extents
                geom = meshcat.geometry.Box([2 * hx, 2 * hy, 2 * OBJECT_HEIGHT])
            vis[path].set_object(geom, shapes.material(COLOR_OBSTACLE))
            vis[path].set_transform(translation(*obs.center, OBJECT_HEIGHT))
        for i, side in enumerate(s.object_sides):
            color = OBJECT_COLORS[i % len(OBJECT_COLORS)]
            if self.debug_target and i == s.target:
                color = COLOR_TARGET
            vis[self.node(f"object_{i}/{SHAPE}")].set_object(
                meshcat.geometry.Box([side, side, OBJECT_HEIGHT]), shapes.material(color)
            )
            vis[self.node(f"object_{i}/{SHAPE}")].set_transform(
                translation(0.0, 0.0, OBJECT_HEIGHT / 2)
            )
        vis[self.node(f"gripper/{SHAPE}")].set_object(
            shapes.cylinder_z(GRIPPER_RADIUS, 0.004), shapes.material(COLOR_GRIPPER)
        )
        vis[self.node(f"gripper/{SHAPE}")].set_transform(translation(0.0, 0.0, PLANAR_HEIGHT))
        self.overlay.setup(vis)

    def frame(self, state: OverlayState) -> Frame:
        """Gripper, objects and overlay for ``state``."""
        f = Frame()
        f.transform(self.node("gripper"), translation(*state.position))
        for i, p in enumerate(np.asarray(state.objects)):
            f.transform(self.node(f"object_{i}"), translation(*p))
        f.extend(self.overlay.frame(state))
        return f
