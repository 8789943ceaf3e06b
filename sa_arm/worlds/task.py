"""The rules of the pick-and-place task, shared by every world.

- Reach: pressing grasp with the gripper within an object's grasp radius (half its side) grasps
  the nearest such object. Pressing it elsewhere does nothing. Grasping an object that is not the
  hidden target ends the episode with :attr:`Outcome.WRONG_OBJECT`.
- Grasp: the gripper closes (the planar world holds still for ``GRASP_DURATION``; the arm runs its
  descend-close-lift primitive), then the carry starts.
- Carry: pressing grasp within the place radius starts the place; pressing it elsewhere drops
  the object and ends the episode with :attr:`Outcome.DROPPED`.
- Place: the gripper opens; then the episode ends with :attr:`Outcome.SUCCESS`.
- Any phase: reaching the time limit ends the episode with :attr:`Outcome.TIMEOUT`.

Functions broadcast over a leading batch dimension.
"""

from __future__ import annotations

import numpy as np


def grasp_candidate(position: np.ndarray, objects: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """Index of the nearest object whose grasp radius contains the gripper, else -1.

    Args:
        position: Gripper position [..., 2] [m].
        objects: Object centres [..., 4, 2] [m].
        radii: Grasp radii [..., 4] [m].

    Returns:
        Object index [...] (int64), -1 where no object is within reach.
    """
    dist = np.linalg.norm(objects - np.asarray(position)[..., None, :], axis=-1)
    inside = dist <= radii
    nearest = np.argmin(np.where(inside, dist, np.inf), axis=-1)
    return np.where(inside.any(axis=-1), nearest, -1)


def in_place_zone(
    position: np.ndarray, place: np.ndarray, radius: np.ndarray | float
) -> np.ndarray:
    """Whether the gripper is within the place location [...] (bool)."""
    return np.linalg.norm(np.asarray(position) - place, axis=-1) <= radius
