"""The planar workspace's outline, drawn on the arm's table so the operator's region is visible.

Four flat strips of :data:`EDGE_WIDTH` lie on the table top just outside the rectangle
``[0, W] x [0, H]`` of the planar frame (their inner edges are its boundary), so they cover
neither the place marker nor the heatmap inside it. They are drawn under the ``workspace`` node,
whose transform is the table map (:func:`sa_arm.viz.pose.table_frame`): on the default table the
region is base x 0.42 .. 0.82 m, y -0.10 .. -0.50 m.
"""

from __future__ import annotations

import meshcat

from sa_arm.constants import WORKSPACE_SIZE
from sa_arm.viz import shapes
from sa_arm.viz.constants import COLOR_WORKSPACE
from sa_arm.viz.pose import translation

EDGE_WIDTH = 0.006
"""Width of each outline strip [m]."""
EDGE_THICKNESS = 0.0015
"""Thickness of the strips [m]: their top is above the place marker's (0.001 m, MJCF)."""


def outline_strips(
    size: tuple[float, float] = WORKSPACE_SIZE, width: float = EDGE_WIDTH
) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    """``((sx, sy), (cx, cy))`` [m] of the four strips in the planar frame: bottom, top, left,
    right; the corners are covered by the bottom and top strips."""
    w, h = size
    return [
        ((w + 2 * width, width), (w / 2, -width / 2)),
        ((w + 2 * width, width), (w / 2, h + width / 2)),
        ((width, h), (-width / 2, h / 2)),
        ((width, h), (w + width / 2, h / 2)),
    ]


def draw_outline(vis: meshcat.Visualizer, workspace: str) -> None:
    """Draw the strips below ``workspace`` (the planar frame node on the table top)."""
    for i, ((sx, sy), (cx, cy)) in enumerate(outline_strips()):
        path = f"{workspace}/outline/edge_{i}"
        vis[path].set_object(
            meshcat.geometry.Box([sx, sy, EDGE_THICKNESS]), shapes.material(COLOR_WORKSPACE)
        )
        vis[path].set_transform(translation(cx, cy, EDGE_THICKNESS / 2))
