"""``IntentNet.infer`` refuses object sides that are NaN, inf or not > 0 m, as the live
predictor does (``IntentPredictor.step``: "object_sides: expected finite sides > 0 m").

A NaN side used to read that object's score as exactly 0 with no error (no cell lies inside a
square of NaN side), so a bad input looked like an object nobody aims at.
"""

from __future__ import annotations

import math

import pytest
import torch

from sa_arm.errors import InvalidCommandError
from sa_arm.policy.intent import IntentNet, IntentNetConfig

B, T = 2, 3
"""Episodes and steps of the test sequences."""


def _args(sides: torch.Tensor) -> list[torch.Tensor]:
    torch.manual_seed(1)
    return [
        torch.rand(B, T, 2) * 0.4,
        torch.zeros(B, T, 2),
        torch.zeros(B, T, 2),
        torch.rand(B, T, 4, 2) * 0.4,
        torch.rand(B, T, 2) * 0.4,
        -torch.ones(B, T),
        torch.zeros(B, T, 3, 6),
        sides,
    ]


@pytest.mark.parametrize("bad", [math.nan, math.inf, 0.0, -0.04])
def test_a_bad_side_is_refused(bad: float) -> None:
    torch.manual_seed(0)
    net = IntentNet(IntentNetConfig(hidden=8, channels=(4, 3))).eval()
    sides = torch.full((B, T, 4), 0.04)
    scores, _, _ = net.infer(*_args(sides))
    assert scores.shape == (B, T, 4) and bool((scores >= 0).all())
    sides[1, 2, 0] = bad
    with pytest.raises(InvalidCommandError, match="sides: expected finite object sides > 0 m"):
        net.infer(*_args(sides))
    with pytest.raises(InvalidCommandError, match=r"sides: expected shape \(\.\.\., 4\)"):
        net.infer(*_args(torch.full((B, T, 3), 0.04)))
