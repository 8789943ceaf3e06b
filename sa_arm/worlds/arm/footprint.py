"""Planar footprint tests: does an axis-aligned rectangle clear the scene's obstacles?"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from sa_arm.scene import Disc, Obstacle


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
