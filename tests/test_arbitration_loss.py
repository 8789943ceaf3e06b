"""The arbiter's training losses (``arbitration_train.loss_fn``) on batches worked by hand.

A stub network returns feature 0 as alpha, so every loss below is a closed form of the module
docstring: the alpha MSE over the valid steps, ``|| a_s / |a_u| - a_h / |a_h| ||^2 =
2 (1 - cos)`` through the geometric blend, and ``|| a_s - a_h ||^2 / MAX_SPEED^2`` through the
linear one. Each batch holds a masked step whose error is large, so a loss that lets padded or
invalid steps in is off by far more than rounding.
"""

from __future__ import annotations

import math

import pytest
import torch

from sa_arm.constants import MAX_SPEED
from sa_arm.policy.arbitration_train import loss_fn


class FeatureZeroIsAlpha(torch.nn.Module):
    """A stand-in arbiter: alpha is feature 0 of each step."""

    def forward(self, features: torch.Tensor) -> tuple[torch.Tensor, None]:
        return features[..., 0], None


def _batch(alpha, a_u, a_r, a_h, target, mask) -> dict[str, torch.Tensor]:
    """One episode (B = 1) of len(alpha) steps, alpha predicted through feature 0."""
    features = torch.zeros(1, len(alpha), 19, dtype=torch.float32)
    features[0, :, 0] = torch.tensor(alpha, dtype=torch.float32)
    one = {"a_u": a_u, "a_r": a_r, "a_h": a_h, "alpha": target}
    batch = {k: torch.tensor([v], dtype=torch.float64) for k, v in one.items()}
    return {**batch, "features": features, "mask": torch.tensor([mask])}


def _unit(deg: float, speed: float = 1.0) -> list[float]:
    return [speed * math.cos(math.radians(deg)), speed * math.sin(math.radians(deg))]


def test_alpha_loss_is_the_mse_over_the_valid_steps() -> None:
    """Predictions (0.2, 0.9, 0.0) against hindsight alpha (0, 0.5, 1), the middle step masked:
    (0.2^2 + 1^2) / 2 = 0.52. With the masked step let in it would be 1.2 / 3 = 0.4."""
    zero = [[0.0, 0.0]] * 3
    batch = _batch([0.2, 0.9, 0.0], zero, zero, zero, [0.0, 0.5, 1.0], [True, False, True])
    loss = loss_fn(FeatureZeroIsAlpha(), batch, "alpha", "geometric")
    assert float(loss) == pytest.approx(0.52, abs=1e-6)


def test_geometric_action_loss_is_two_one_minus_cos_over_the_valid_steps() -> None:
    """a_u at 0 deg (0.2 m/s), a_r at 90 deg (0.1 m/s), a_h at 30 deg (0.3 m/s). The geometric
    blend turns a_u by alpha * 90 deg at a_u's speed: alpha = 1/3 points it along a_h (error 0),
    alpha = 0 leaves it 30 deg off (error 2 (1 - cos 30 deg)); the speeds must not enter. A
    third, masked step (alpha 0, a_h opposite a_u: error 4) is left out: the mean over the two
    valid steps is 1 - cos 30 deg = 0.1339746."""
    a_u = [_unit(0, 0.2)] * 3
    a_r = [_unit(90, 0.1)] * 3
    a_h = [_unit(30, 0.3), _unit(30, 0.3), _unit(180, 0.3)]
    batch = _batch([1 / 3, 0.0, 0.0], a_u, a_r, a_h, [0.0] * 3, [True, True, False])
    loss = loss_fn(FeatureZeroIsAlpha(), batch, "action", "geometric")
    assert 1.0 - math.cos(math.radians(30)) == pytest.approx(0.1339746, abs=1e-7)
    assert float(loss) == pytest.approx(1.0 - math.cos(math.radians(30)), abs=1e-6)


def test_linear_action_loss_is_the_squared_command_error_over_max_speed_squared() -> None:
    """a_u = (0.2, 0), a_r = (0, 0.2). alpha = 1/2 blends them to (0.1, 0.1) = a_h: error 0.
    alpha = 0 leaves (0.2, 0) against a_h = (0, 0.1): 0.05 / MAX_SPEED^2. A masked step with
    a_h = (-0.3, 0) is left out; the mean over the two valid steps is 0.025 / MAX_SPEED^2."""
    a_u = [[0.2, 0.0]] * 3
    a_r = [[0.0, 0.2]] * 3
    a_h = [[0.1, 0.1], [0.0, 0.1], [-0.3, 0.0]]
    batch = _batch([0.5, 0.0, 0.0], a_u, a_r, a_h, [0.0] * 3, [True, True, False])
    loss = loss_fn(FeatureZeroIsAlpha(), batch, "action", "linear")
    assert float(loss) == pytest.approx(0.025 / MAX_SPEED**2, abs=1e-6)
