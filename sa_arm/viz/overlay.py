"""What the shared controller does, drawn on the workspace: the commands a_u (person), a_r
(robot) and a_s (shared) as arrows from the gripper, alpha as a bar and a coloured trail, and the
intent as a heatmap texture on the workspace or as per-object score bars.

Everything lives under one node whose transform maps the planar workspace (x, y, 0) [m] into
the world (identity-like for the planar world, the table map for the arm), so the overlay is the
same code for both worlds.
"""

from __future__ import annotations

from dataclasses import dataclass

import meshcat
import numpy as np

from sa_arm.constants import INTENT_GRID, N_OBJECTS, WORKSPACE_SIZE
from sa_arm.viz import shapes
from sa_arm.viz.constants import (
    ARROW_SCALE,
    BAR_SIZE,
    COLOR_A_R,
    COLOR_A_S,
    COLOR_A_U,
    MIN_ARROW,
    OVERLAY_LIFT,
)
from sa_arm.viz.frame import SHAPE, Frame
from sa_arm.viz.pose import arrow, scaling, translation

ARROWS = {"a_u": COLOR_A_U, "a_r": COLOR_A_R, "a_s": COLOR_A_S}
"""Arrow node names and colours."""
ALPHA_BAR_AT = (-0.03, 0.02)
"""Planar position of the alpha bar [m] (left of the workspace, operator's side)."""
MIN_BAR = 1e-3
"""Smallest drawn bar height fraction (a zero scale would be a singular transform)."""


@dataclass(frozen=True)
class OverlayState:
    """What the overlay shows at one instant (planar frame).

    Attributes:
        position: Gripper position (2,) [m].
        height: Height above the workspace plane at which the arrows start [m].
        a_u: The person's command (2,) [m/s].
        a_r: The robot's command (2,) [m/s] (NaN: none).
        a_s: The shared command (2,) [m/s].
        alpha: Arbitration weight in [0, 1].
        objects: Object centres (4, 2) [m].
        object_sides: Object sides (4,) [m].
        scores: Per-object intent scores (4,) in [0, 1], or None.
    """

    position: np.ndarray
    height: float
    a_u: np.ndarray
    a_r: np.ndarray
    a_s: np.ndarray
    alpha: float
    objects: np.ndarray
    object_sides: np.ndarray
    scores: np.ndarray | None = None


class Overlay:
    """The overlay nodes under ``root`` (the planar workspace frame node).

    Args:
        root: Path of the workspace frame node (e.g. ``sa_arm/workspace``).
        scores: Draw the per-object score bars.
    """

    def __init__(self, root: str, scores: bool = True) -> None:
        self.root = root
        self.path = f"{root}/overlay"
        self.scores = scores

    def node(self, name: str) -> str:
        return f"{self.path}/{name}"

    def setup(self, vis: meshcat.Visualizer) -> None:
        """Create the overlay's objects (once)."""
        for name, color in ARROWS.items():
            mat = shapes.material(color)
            vis[self.node(f"{name}/shaft/{SHAPE}")].set_object(shapes.unit_shaft(), mat)
            vis[self.node(f"{name}/head/{SHAPE}")].set_object(shapes.arrow_head(), mat)
        bar = shapes.unit_bar(BAR_SIZE)
        lift = translation(0.0, 0.0, 0.5)
        vis[self.node(f"alpha/{SHAPE}")].set_object(bar, shapes.material(COLOR_A_R))
        vis[self.node(f"alpha/{SHAPE}")].set_transform(lift)
        vis[self.node("alpha_frame")].set_object(
            shapes.unit_bar(BAR_SIZE), shapes.material(0x999999, opacity=0.25)
        )
        vis[self.node("alpha_frame")].set_transform(
            translation(*ALPHA_BAR_AT, BAR_SIZE[2] / 2) @ scaling(1.0, 1.0, BAR_SIZE[2])
        )
        if self.scores:
            for i in range(N_OBJECTS):
                vis[self.node(f"score_{i}/{SHAPE}")].set_object(bar, shapes.material(0x9467BD))
                vis[self.node(f"score_{i}/{SHAPE}")].set_transform(lift)

    def frame(self, s: OverlayState) -> Frame:
        """Node transforms for state ``s``."""
        f = Frame()
        for name in ARROWS:
            v = np.nan_to_num(np.asarray(getattr(s, name), dtype=float))
            length = float(np.hypot(*v)) * ARROW_SCALE
            length = length if length > MIN_ARROW else 0.0
            f.transform(self.node(name), arrow(s.position, s.height, v))
            f.transform(self.node(f"{name}/shaft"), scaling(max(length, 1e-6)))
            head = 1.0 if length > 0 else 1e-6
            f.transform(self.node(f"{name}/head"), translation(length) @ scaling(head, head, head))
        a = float(np.clip(s.alpha, 0.0, 1.0))
        f.transform(
            self.node("alpha"),
            translation(*ALPHA_BAR_AT) @ scaling(1.0, 1.0, max(a, MIN_BAR) * BAR_SIZE[2]),
        )
        if self.scores:
            scores = np.zeros(N_OBJECTS) if s.scores is None else np.asarray(s.scores, float)
            for i in range(N_OBJECTS):
                x, y = np.asarray(s.objects[i], dtype=float)
                x += float(s.object_sides[i]) / 2 + 0.012
                h = max(float(np.clip(scores[i], 0.0, 1.0)), MIN_BAR) * BAR_SIZE[2]
                f.transform(self.node(f"score_{i}"), translation(x, y) @ scaling(1.0, 1.0, h))
        return f

    # --- heatmap and trail ------------------------------------------------------------------
    @staticmethod
    def heatmap_object(heatmap: np.ndarray) -> meshcat.geometry.Mesh:
        """The workspace-sized textured plane of a (28, 28) heatmap."""
        h = np.asarray(heatmap, dtype=float)
        if h.shape != (INTENT_GRID, INTENT_GRID):
            raise ValueError(f"heatmap: expected shape {(INTENT_GRID,) * 2}, got {h.shape}")
        return shapes.heatmap_plane(h, WORKSPACE_SIZE)

    @staticmethod
    def heatmap_pose() -> np.ndarray:
        return translation(WORKSPACE_SIZE[0] / 2, WORKSPACE_SIZE[1] / 2, OVERLAY_LIFT)

    @staticmethod
    def trail_object(points: np.ndarray, alphas: np.ndarray) -> meshcat.geometry.LineSegments:
        """Gripper path (N, 2) [m] at the plane, segment i coloured by ``alphas[i]``."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        xyz = np.column_stack([p, np.full(len(p), OVERLAY_LIFT * 2)])
        return shapes.trail(xyz, alphas)
