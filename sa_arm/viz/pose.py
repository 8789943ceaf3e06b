"""Homogeneous transforms [m, rad] used by the viewers."""

from __future__ import annotations

import numpy as np

from sa_arm.worlds.arm.constants import TABLE_ORIGIN, TABLE_ROTATION, TABLE_TOP_Z


def translation(x: float, y: float = 0.0, z: float = 0.0) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = (x, y, z)
    return m


def rotation_z(angle: float) -> np.ndarray:
    """Rotation about z by ``angle`` [rad]."""
    c, s = np.cos(angle), np.sin(angle)
    m = np.eye(4)
    m[:2, :2] = ((c, -s), (s, c))
    return m


def scaling(x: float, y: float = 1.0, z: float = 1.0) -> np.ndarray:
    return np.diag([x, y, z, 1.0])


def pose(position: np.ndarray, rotation: np.ndarray) -> np.ndarray:
    """4x4 transform of a position (3,) [m] and a rotation matrix (3, 3) or (9,)."""
    m = np.eye(4)
    m[:3, :3] = np.asarray(rotation, dtype=float).reshape(3, 3)
    m[:3, 3] = position
    return m


def quat_pose(position: np.ndarray, quat_wxyz: np.ndarray) -> np.ndarray:
    """4x4 transform of a position [m] and a unit quaternion (w, x, y, z)."""
    w, x, y, z = np.asarray(quat_wxyz, dtype=float) / np.linalg.norm(quat_wxyz)
    rot = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
    return pose(np.asarray(position, dtype=float), rot)


def table_frame() -> np.ndarray:
    """Planar workspace frame -> Baxter base frame: the rigid table map at the table top
    (see :mod:`sa_arm.worlds.arm.table_frame`)."""
    return translation(TABLE_ORIGIN[0], TABLE_ORIGIN[1], TABLE_TOP_Z) @ rotation_z(TABLE_ROTATION)


def arrow(origin: np.ndarray, height: float, vector: np.ndarray) -> np.ndarray:
    """Pose of an arrow group at planar ``origin`` (2,) [m] and ``height`` [m] whose +x axis
    points along the planar ``vector`` (2,)."""
    v = np.nan_to_num(np.asarray(vector, dtype=float))
    yaw = float(np.arctan2(v[1], v[0])) if np.hypot(*v) > 0 else 0.0
    return translation(float(origin[0]), float(origin[1]), height) @ rotation_z(yaw)
