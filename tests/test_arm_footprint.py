"""The gripper's planar footprint and the configuration-space obstacles of the arm's view."""

from __future__ import annotations

import numpy as np

from sa_arm.scene import Box, Disc
from sa_arm.worlds.arm.footprint import (
    configuration_space_obstacles,
    hand_footprint,
    rectangle_clear,
)

HALF = np.array([0.01, 0.0275])


def test_a_grown_box_is_where_the_rectangle_overlaps_the_box() -> None:
    box = Box((0.2, 0.18), (0.04, 0.02))
    grown = configuration_space_obstacles(np.array([box.encode(), [0.0] * 6]), HALF)
    np.testing.assert_allclose(grown[0], [1, 1, 0.2, 0.18, 0.05, 0.0475])  # by hand
    np.testing.assert_array_equal(grown[1], 0.0)  # an absent slot stays absent
    pts = np.random.default_rng(0).uniform(0.0, 0.4, (20000, 2))
    inside = np.all(np.abs(pts - grown[0, 2:4]) < grown[0, 4:6], axis=-1)
    np.testing.assert_array_equal(inside, ~rectangle_clear(pts, HALF, [box]))


def test_a_disc_becomes_the_box_that_bounds_its_overlaps() -> None:
    disc = Disc((0.2, 0.18), 0.03)
    grown = configuration_space_obstacles(np.array([disc.encode()]), HALF)
    np.testing.assert_allclose(grown[0], [1, 1, 0.2, 0.18, 0.04, 0.0575])  # by hand
    pts = np.random.default_rng(1).uniform(0.0, 0.4, (20000, 2))
    hit = ~rectangle_clear(pts, HALF, [disc])
    inside = np.all(np.abs(pts - grown[0, 2:4]) < grown[0, 4:6], axis=-1)
    assert hit.any() and (inside[hit]).all()  # it covers every overlap
    for axis in (0, 1):  # and is exact along both axes
        for eps, overlaps in ((1e-6, False), (-1e-6, True)):
            p = np.array([[0.2, 0.18]])
            p[0, axis] += grown[0, 4 + axis] + eps
            assert bool(~rectangle_clear(p, HALF, [disc])[0]) == overlaps


def test_the_carry_footprint_holds_the_block_between_the_paddles() -> None:
    closed, carrying = hand_footprint(None), hand_footprint(0.05)
    assert carrying[0] == 0.025 and carrying[1] > closed[1] > carrying[1] - 0.025
    np.testing.assert_allclose(hand_footprint(None, 0.005), closed + 0.005)
