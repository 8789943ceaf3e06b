"""How long each gripper has been still: the stall measure of rollouts and of the override.

A gripper's *anchor* is where it last came to rest: it is reset to the current position
whenever the gripper is more than :data:`~sa_arm.constants.STILL_RADIUS` from it. The still
count is the number of steps since that reset, the resetting step included (1 on a step that
moved, +1 on each step that did not).
"""

from __future__ import annotations

import numpy as np

from sa_arm.constants import STILL_RADIUS


class Stillness:
    """Still-step counts of N grippers (see the module docstring).

    Args:
        radius: Distance from the anchor within which a gripper is still [m].
    """

    def __init__(self, radius: float = STILL_RADIUS) -> None:
        self.radius = float(radius)
        self.anchor: np.ndarray | None = None
        self.steps = np.zeros(0, dtype=np.int64)

    def reset(self) -> None:
        """Forget every anchor (the next :meth:`update` starts them)."""
        self.anchor = None

    def update(self, position: np.ndarray, live: np.ndarray | None = None) -> np.ndarray:
        """Count one step at ``position`` (N, 2) [m] for the ``live`` rows (default all).

        Returns:
            Still steps of each row (N,) (rows not live keep their count).
        """
        position = np.asarray(position, dtype=float)
        anchor = self._anchor(position)
        moved = np.linalg.norm(position - anchor, axis=1) > self.radius
        if live is not None:
            moved &= live
        anchor[moved] = position[moved]
        still = np.where(moved, 1, self.steps + 1)
        self.steps = still if live is None else np.where(live, still, self.steps)
        return self.steps

    def restart(self, position: np.ndarray, rows: np.ndarray) -> None:
        """Anchor the ``rows`` (N,) [bool] at ``position`` (N, 2) [m] with a count of 0."""
        position = np.asarray(position, dtype=float)
        self._anchor(position)[rows] = position[rows]
        self.steps = np.where(rows, 0, self.steps)

    def _anchor(self, position: np.ndarray) -> np.ndarray:
        """The anchors, started at ``position`` with counts of 0 after :meth:`reset`."""
        if self.anchor is None or len(self.anchor) != len(position):
            self.anchor = position.copy()
            self.steps = np.zeros(len(position), dtype=np.int64)
        return self.anchor
