"""Reachability of the table rectangle by the right arm with the gripper pointing down."""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from sa_arm.constants import WORKSPACE_SIZE
from sa_arm.scene import sample_scene
from sa_arm.worlds.arm.constants import GRASP_HEIGHT, HOVER_HEIGHT, arm_limits
from sa_arm.worlds.arm.ik import solve_pose
from sa_arm.worlds.arm.scene_mjcf import ik_mjcf
from sa_arm.worlds.arm.table_frame import planar_to_point

REACH_TOLERANCE = 1e-4
"""Pose error [m] and [rad] below which a grid point counts as reached."""


def reachability_check(
    n_per_side: int = 9,
    heights: tuple[float, ...] = (HOVER_HEIGHT, GRASP_HEIGHT),
    tolerance: float = REACH_TOLERANCE,
) -> dict[str, Any]:
    """Solve static IK on a grid over the planar workspace at each height above the table.

    Args:
        n_per_side: Grid points per side of the workspace (corners included).
        heights: Heights of the gripper frame above the table top [m].
        tolerance: Position [m] and rotation [rad] error below which a point is reached.

    Returns:
        ``{"points", "reached", "max_position_error_m", "max_rotation_error_rad",
        "min_joint_limit_margin_rad", "unreached"}``; ``unreached`` lists
        ``[planar_x, planar_y, height]`` of each point missed.
    """
    model = mujoco.MjModel.from_xml_string(ik_mjcf(sample_scene("open", 0)))
    lim = arm_limits()
    xs = np.linspace(0.0, WORKSPACE_SIZE[0], n_per_side)
    ys = np.linspace(0.0, WORKSPACE_SIZE[1], n_per_side)
    reached = 0
    max_pos = max_rot = 0.0
    margin = np.inf
    unreached: list[list[float]] = []
    for h in heights:
        for x in xs:
            for y in ys:
                sol = solve_pose(model, planar_to_point(np.array([x, y]), h))
                max_pos = max(max_pos, sol.position_error)
                max_rot = max(max_rot, sol.rotation_error)
                margin = min(
                    margin, float(np.min(np.minimum(sol.q - lim.lower, lim.upper - sol.q)))
                )
                if sol.position_error <= tolerance and sol.rotation_error <= tolerance:
                    reached += 1
                else:
                    unreached.append([float(x), float(y), float(h)])
    return {
        "points": len(heights) * n_per_side**2,
        "reached": reached,
        "max_position_error_m": max_pos,
        "max_rotation_error_rad": max_rot,
        "min_joint_limit_margin_rad": margin,
        "unreached": unreached,
    }
