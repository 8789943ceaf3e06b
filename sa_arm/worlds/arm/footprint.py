"""The gripper's planar footprint, and obstacles seen from it.

- :func:`hand_footprint`: the rectangle the gripper covers in the plane at hover height.
- :func:`rectangle_clear`: does an axis-aligned rectangle clear the scene's obstacles?
- :func:`configuration_space_obstacles`: the obstacles grown by a rectangle (the space the
  rectangle's centre cannot enter), in the planar encoding of :mod:`sa_arm.geometry`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from sa_arm.scene import Disc, Obstacle
from sa_arm.worlds.arm.gripper import PAD_HALF_WIDTH, PAD_INNER_OFFSET, PAD_THICKNESS


def hand_footprint(held_side: float | None, margin: float = 0.0) -> np.ndarray:
    """Planar half extents (x, y) of the gripper at hover height, plus ``margin`` [m].

    The closed finger paddles (planar y is the closing axis, the hand's yaw held), or, while
    carrying, the paddles around the held block of side ``held_side`` [m] (the block hangs
    between them, below the hover height of the gripper frame, as high as the obstacles).
    """
    if held_side is None:
        half = np.array([PAD_HALF_WIDTH, PAD_INNER_OFFSET + PAD_THICKNESS])
    else:
        half = np.array([max(PAD_HALF_WIDTH, held_side / 2), held_side / 2 + PAD_THICKNESS])
    return half + margin


def configuration_space_obstacles(encoded: np.ndarray, half: np.ndarray) -> np.ndarray:
    """Obstacles (K, 6) (present, is_box, centre, size) grown by a rectangle of ``half`` [m].

    A box grows by ``half`` on each side: exactly the set of centres at which the rectangle
    would overlap it (a Minkowski sum). The sum of a disc of radius ``r`` and the rectangle is a
    rounded rectangle, which the encoding cannot hold: it becomes the box of half extents
    ``r + half`` that bounds it, exact along both axes and beyond it only at the corners, by
    ``(sqrt(2) - 1) r`` [m] along the diagonal. (A disc of radius ``r + max(half)`` would
    close gaps the paddles pass through sideways.) Absent slots stay zero.
    """
    out = np.array(encoded, dtype=float)
    present = out[:, 0] > 0.5
    out[present, 1] = 1.0
    out[present, 4:6] += half
    return out


def rectangle_clear(
    centers: np.ndarray, half: np.ndarray, obstacles: Sequence[Obstacle]
) -> np.ndarray:
    """Whether axis-aligned rectangles clear every obstacle (touching counts as clear).

    Args:
        centers: Rectangle centres [..., 2] [m] (planar frame).
        half: Half extents (x, y) [m].
        obstacles: Discs and axis-aligned boxes of a scene.

    Returns:
        [...] bool.
    """
    centers = np.asarray(centers, dtype=float)
    half = np.asarray(half, dtype=float)
    free = np.ones(centers.shape[:-1], dtype=bool)
    for obs in obstacles:
        d = np.abs(centers - np.array(obs.center))
        if isinstance(obs, Disc):
            gap = np.maximum(d - half, 0.0)
            hit = (gap**2).sum(axis=-1) < obs.radius**2
        else:
            hit = np.all(d < half + np.array(obs.half_extents), axis=-1)
        free &= ~hit
    return free
