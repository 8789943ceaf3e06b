"""Quiver plot of the motion policy pi_r over the workspace (the bottom row of the paper's Fig. 2).

At every point of a grid over the workspace, with the gripper at rest, an arrow shows the
velocity command pi_r gives toward the goal; obstacles (with the optimizer's clearance margin),
the goal and the other candidate objects are drawn underneath. matplotlib's Agg backend, PNG.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from sa_arm.atomic import save_figure
from sa_arm.constants import WORKSPACE_SIZE
from sa_arm.policy.motion import MotionPolicy
from sa_arm.scene import Scene

if TYPE_CHECKING:
    from matplotlib.axes import Axes


def plot_motion_quiver(
    policy: MotionPolicy,
    scene: Scene,
    out: str | os.PathLike[str],
    goal: np.ndarray | None = None,
    grid: int = 24,
    title: str | None = None,
    ax: Axes | None = None,
) -> Path | None:
    """Draw pi_r's commands at rest over the workspace toward ``goal`` (default: the target).

    Args:
        policy: Motion policy.
        scene: Scene (objects, place location, obstacles).
        out: PNG path (ignored when ``ax`` is given).
        goal: Goal position (2,) [m]; default the scene's hidden target.
        grid: Arrows per side [-].
        title: Axes title.
        ax: Draw into these matplotlib axes instead of a new figure.

    Returns:
        The PNG path, or ``None`` when drawing into ``ax``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, Rectangle

    from sa_arm.geometry import scene_sdf

    goal = scene.target_position if goal is None else np.asarray(goal, dtype=float)
    w, h = WORKSPACE_SIZE
    xs = np.linspace(0.01, w - 0.01, grid)
    ys = np.linspace(0.01, h - 0.01, grid)
    pts = np.stack(np.meshgrid(xs, ys, indexing="xy"), axis=-1).reshape(-1, 2)
    obstacles = scene.obstacle_array()
    free = scene_sdf(pts, obstacles) > 0.0
    pts = pts[free]
    cmd = policy.act(
        pts,
        np.zeros_like(pts),
        np.broadcast_to(goal, pts.shape),
        np.broadcast_to(obstacles, (len(pts), *obstacles.shape)),
    )
    own = ax is None
    if ax is None:
        fig, ax = plt.subplots(figsize=(5, 5), dpi=120)
    for o in scene.obstacles:
        if hasattr(o, "radius"):
            ax.add_patch(Circle(o.center, o.radius, color="0.35"))
        else:
            hx, hy = o.half_extents
            ax.add_patch(
                Rectangle((o.center[0] - hx, o.center[1] - hy), 2 * hx, 2 * hy, color="0.35")
            )
    for i, (c, side) in enumerate(zip(scene.objects, scene.object_sides, strict=True)):
        is_goal = np.allclose(c, goal)
        ax.add_patch(
            Rectangle(
                (c[0] - side / 2, c[1] - side / 2),
                side,
                side,
                color="tab:orange" if is_goal else "0.7",
                zorder=2,
            )
        )
        ax.annotate(str(i), c, ha="center", va="center", fontsize=7, zorder=3)
    # matplotlib's stubs want a tuple centre; a (2,) array works the same.
    ax.add_patch(Circle(scene.place, scene.place_radius, color="tab:green", alpha=0.6))  # type: ignore[arg-type]
    speed = np.linalg.norm(cmd, axis=1)
    ax.quiver(
        pts[:, 0],
        pts[:, 1],
        cmd[:, 0],
        cmd[:, 1],
        speed,
        cmap="viridis",
        angles="xy",
        scale_units="xy",
        scale=8.0,
        width=0.004,
        zorder=4,
    )
    ax.plot(*goal, marker="*", color="tab:red", markersize=12, zorder=5)
    ax.set_xlim(0, w)
    ax.set_ylim(0, h)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title or f"pi_r toward the goal ({scene.family})", fontsize=9)
    if not own:
        return None
    fig.tight_layout()
    path = save_figure(fig, out)
    plt.close(fig)
    return path


def plot_motion_quiver_pair(
    open_policy: MotionPolicy,
    obstacles_policy: MotionPolicy,
    open_scene: Scene,
    obstacles_scene: Scene,
    out: str | os.PathLike[str],
) -> Path:
    """Side-by-side quivers without and with obstacles, like Fig. 2 (bottom) of the paper."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(9, 4.6), dpi=120)
    plot_motion_quiver(open_policy, open_scene, out, ax=axes[0], title="pi_r, no obstacles")
    plot_motion_quiver(
        obstacles_policy, obstacles_scene, out, ax=axes[1], title="pi_r, with obstacles"
    )
    fig.tight_layout()
    path = save_figure(fig, out)
    plt.close(fig)
    return path
