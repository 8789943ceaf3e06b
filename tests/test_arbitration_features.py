"""The arbitration network's input features against the table of the ``arbitration`` module
docstring, worked by hand (the twin tests in test_shared compare the paths with each other)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from sa_arm.policy.arbitration import (
    N_FEATURES,
    arbitration_features,
    arbitration_features_torch,
)

U = 0.1 / 0.35  # a 0.1 m/s command / MAX_SPEED

# position, velocity, a_u, a_r, scores, carrying, goal; and the 19 features by hand
ROWS = [
    (
        # at the origin, a_u along +x, a_r along +y (theta_ur = +90 deg, counter-clockwise),
        # goal at the far corner: one workspace diagonal away
        ((0.0, 0.0), (0.0, 0.0), (0.1, 0.0), (0.0, 0.1), (3.0, 1.0, 0.0, 0.0), 0, (0.4, 0.4)),
        [-0.5, -0.5, 0, 0, U, 0, 0, U, 0, 1, U, 0.75, 0.25, 0, 0, 0.75, 0.5, 0, 1.0],
    ),
    (
        # a_u along -y, a_r along -x: theta_ur = -90 deg (clockwise); negative scores count 0
        ((0.2, 0.2), (0.0, 0.0), (0.0, -0.1), (-0.1, 0.0), (-1.0, 2.0, 2.0, 0.0), 0, (0.2, 0.2)),
        [0, 0, 0, 0, 0, -U, -U, 0, 0, -1, U, 0, 0.5, 0.5, 0, 0.5, 0, 0, 0],
    ),
    (
        # no user command: no angle (0, 0); no scores: uniform; carrying; goal 0.3 m away
        ((0.3, 0.1), (-0.35, 0.175), (0.0, 0.0), (0.2, 0.0), (0.0, 0.0, 0.0, 0.0), 1, (0.3, 0.4)),
        [
            *(0.25, -0.25, -1, 0.5, 0, 0, 0.2 / 0.35, 0, 0, 0, 0),
            *(0.25, 0.25, 0.25, 0.25, 0.25, 0, 1, 0.3 / (0.4 * math.sqrt(2))),
        ],
    ),
]


def _inputs() -> list[np.ndarray]:
    cols = list(zip(*[r[0] for r in ROWS]))
    return [np.array(c, dtype=float) for c in cols]


def test_hand_worked_feature_rows() -> None:
    """Position ``p / workspace - 0.5``; velocity and commands ``/ MAX_SPEED``; ``cos, sin`` of
    the signed angle from a_u to a_r (counter-clockwise positive, 0, 0 where a command is
    zero); user speed; scores normalised to sum 1 (uniform when all are zero); their top and
    top-minus-second; carrying; distance to the goal ``/ workspace diagonal`` (0.4 sqrt 2 m).
    The same numbers on the batch path, the one-row path and the torch twin."""
    want = np.array([r[1] for r in ROWS], dtype=float)
    assert want.shape == (len(ROWS), N_FEATURES)
    args = _inputs()
    np.testing.assert_allclose(arbitration_features(*args), want, atol=1e-6)
    for i in range(len(ROWS)):
        one = arbitration_features(*[x[i : i + 1] for x in args])
        np.testing.assert_allclose(one[0], want[i], atol=1e-6)
    t = arbitration_features_torch(*[torch.as_tensor(x) for x in args])
    np.testing.assert_allclose(t.numpy(), want, atol=1e-6)


def test_features_are_float32_and_unit_free_at_the_limits() -> None:
    """Full speed is 1, the workspace corners are +-0.5, the diagonal distance is 1."""
    out = arbitration_features(
        np.array([[0.4, 0.4]]),
        np.array([[0.35, -0.35]]),
        np.array([[0.35, 0.0]]),
        np.array([[0.0, -0.35]]),
        np.array([[1.0, 0.0, 0.0, 0.0]]),
        np.array([0]),
        np.array([[0.0, 0.0]]),
    )
    assert out.dtype == np.float32
    assert out[0, :4].tolist() == [0.5, 0.5, 1.0, -1.0]
    assert out[0, 8:11].tolist() == pytest.approx([0.0, -1.0, 1.0], abs=1e-7)
    assert out[0, 15:].tolist() == pytest.approx([1.0, 1.0, 0.0, 1.0], abs=1e-7)
