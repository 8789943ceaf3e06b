"""Still-step counts (``still_time_at_end``, the override's stall test), worked by hand."""

from __future__ import annotations

import numpy as np

from sa_arm.constants import STILL_RADIUS
from sa_arm.stillness import Stillness


def test_counts_reset_when_the_gripper_leaves_its_anchor() -> None:
    s = Stillness()
    r = STILL_RADIUS
    # x positions of one gripper [m]: the anchor is 0 until 1.1 r (more than r from it), then
    # 1.1 r until 2.15 r (1.05 r from it), then 2.15 r
    xs = [0.0, 0.0, 0.9 * r, 1.1 * r, 1.1 * r, 2.15 * r, 2.2 * r]
    got = [int(s.update(np.array([[x, 0.0]]))[0]) for x in xs]
    assert got == [1, 2, 3, 1, 2, 1, 2]


def test_rows_that_are_not_live_keep_their_count() -> None:
    s = Stillness()
    p = np.zeros((2, 2))
    s.update(p)
    live = np.array([True, False])
    for _ in range(3):
        counts = s.update(p, live)
    assert counts.tolist() == [4, 1]
    moved = p + np.array([[0.0, 0.0], [0.1, 0.0]])  # the finished row's position changes
    assert s.update(moved, live).tolist() == [5, 1]  # ... and is neither counted nor reset
    s.reset()
    assert s.update(moved).tolist() == [1, 1]
