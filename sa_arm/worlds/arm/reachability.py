"""Reachability of the table rectangle by the right arm with the gripper pointing down."""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from sa_arm.constants import WORKSPACE_SIZE
from sa_arm.scene import sample_scene
from sa_arm.worlds.arm.checks import check_count, check_heights
from sa_arm.worlds.arm.constants import (
    EE_FRAME,
    EE_MAX_SPEED,
    GRASP_HEIGHT,
    HOVER_HEIGHT,
    IK_SPEED_MARGIN,
    arm_limits,
    ik_velocity_limit,
)
from sa_arm.worlds.arm.ik import solve_pose
from sa_arm.worlds.arm.scene_mjcf import ik_mjcf
from sa_arm.worlds.arm.speed_limit import worst_planar_speed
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
        "min_joint_limit_margin_rad", "min_planar_speed_m_s", "speed_limited_points",
        "unreached", "planar_speed_m_s"}``. ``unreached`` lists ``[planar_x, planar_y,
        height]`` of each point missed. ``planar_speed_m_s`` lists ``[planar_x, planar_y,
        height, speed]`` of each point: the worst over 32 planar directions of the speed the
        joints can follow within their IK velocity caps
        (:func:`~sa_arm.worlds.arm.speed_limit.worst_planar_speed`); ``speed_limited_points``
        counts the points where :data:`~sa_arm.worlds.arm.constants.IK_SPEED_MARGIN` times it
        is below the planar speed limit, so the controller slows a full-speed command in some
        direction there.
    """
    n_per_side = check_count(n_per_side, "n_per_side", 2)
    heights = check_heights(heights)
    model = mujoco.MjModel.from_xml_string(ik_mjcf(sample_scene("open", 0)))
    lim = arm_limits()
    cap = ik_velocity_limit()
    xs = np.linspace(0.0, WORKSPACE_SIZE[0], n_per_side)
    ys = np.linspace(0.0, WORKSPACE_SIZE[1], n_per_side)
    reached = 0
    max_pos = max_rot = 0.0
    margin = np.inf
    unreached: list[list[float]] = []
    speeds: list[list[float]] = []
    for h in heights:
        for x in xs:
            for y in ys:
                sol = solve_pose(model, planar_to_point(np.array([x, y]), h))
                max_pos = max(max_pos, sol.position_error)
                max_rot = max(max_rot, sol.rotation_error)
                margin = min(
                    margin, float(np.min(np.minimum(sol.q - lim.lower, lim.upper - sol.q)))
                )
                speed = worst_planar_speed(model, EE_FRAME, sol.q, cap)
                speeds.append([float(x), float(y), float(h), speed])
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
        "min_planar_speed_m_s": min(s[3] for s in speeds),
        "speed_limited_points": sum(IK_SPEED_MARGIN * s[3] < EE_MAX_SPEED for s in speeds),
        "unreached": unreached,
        "planar_speed_m_s": speeds,
    }
