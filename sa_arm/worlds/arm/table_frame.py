"""The rigid map between the planar workspace and the table rectangle (no rescaling).

``base_xy = TABLE_ORIGIN + R(TABLE_ROTATION) @ planar_xy`` with ``R`` a 2-D rotation: planar
``(0, 0)`` is base ``(0.42, -0.10)``, planar ``+y`` (away from the operator's side) is base
``+x`` (away from the robot), planar ``+x`` is base ``-y`` (the robot's right). Heights are
measured from the table top (:data:`~sa_arm.worlds.arm.constants.TABLE_TOP_Z`).
"""

from __future__ import annotations

import numpy as np

from sa_arm.constants import WORKSPACE_SIZE
from sa_arm.worlds.arm.constants import TABLE_ORIGIN, TABLE_ROTATION, TABLE_TOP_Z

_C, _S = np.cos(TABLE_ROTATION), np.sin(TABLE_ROTATION)
ROTATION = np.array([[_C, -_S], [_S, _C]])
"""Planar-to-base rotation (2, 2)."""
ORIGIN = np.array(TABLE_ORIGIN)
WORKSPACE = np.array(WORKSPACE_SIZE)


def planar_to_base(p: np.ndarray) -> np.ndarray:
    """Planar points [..., 2] [m] to base-frame (x, y) [..., 2] [m]."""
    return ORIGIN + np.asarray(p, dtype=float) @ ROTATION.T


def base_to_planar(xy: np.ndarray) -> np.ndarray:
    """Base-frame (x, y) [..., 2] [m] to planar points [..., 2] [m]."""
    return (np.asarray(xy, dtype=float)[..., :2] - ORIGIN) @ ROTATION


def planar_vector_to_base(v: np.ndarray) -> np.ndarray:
    """Planar vectors (velocities) [..., 2] to base-frame (x, y) vectors."""
    return np.asarray(v, dtype=float) @ ROTATION.T


def base_vector_to_planar(v: np.ndarray) -> np.ndarray:
    """Base-frame (x, y) vectors [..., 2] to planar vectors."""
    return np.asarray(v, dtype=float)[..., :2] @ ROTATION


def planar_to_point(p: np.ndarray, height: float) -> np.ndarray:
    """Planar point (2,) [m] and a height above the table [m] to a base-frame point (3,)."""
    xy = planar_to_base(p)
    return np.array([xy[0], xy[1], TABLE_TOP_Z + height])


def half_extents_to_base(half: np.ndarray) -> np.ndarray:
    """Half extents of a planar axis-aligned box to base-frame half extents (|R| h)."""
    return np.abs(ROTATION) @ np.asarray(half, dtype=float)
