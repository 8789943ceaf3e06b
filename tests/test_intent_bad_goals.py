"""The decoder's goals (B, T, 5, 2) [m] are checked like the features are.

A NaN in one goal used to make that step's heatmap all NaN with no error (the rasters of the
scene-skip term are Gaussians of the goal), and goals of 4 candidates instead of 5 failed in
``einsum`` ("subscript k has size 4 ... 5") without naming the argument.
"""

from __future__ import annotations

import math

import pytest
import torch

from sa_arm.errors import InvalidCommandError
from sa_arm.policy.intent import N_FEATURES, IntentNet, IntentNetConfig

CANDIDATES = 5
"""The decoder's candidate goals: the 4 objects and the place location."""


def _net(**kw: object) -> IntentNet:
    torch.manual_seed(0)
    return IntentNet(IntentNetConfig(hidden=8, channels=(4, 3), **kw)).eval()


@pytest.mark.parametrize("kw", [{}, {"object_hidden": 4, "mixture": True}])
def test_nan_or_misshapen_goals_are_named(kw: dict[str, object]) -> None:
    net = _net(**kw)
    x = torch.zeros(2, 3, N_FEATURES)
    goals = torch.rand(2, 3, CANDIDATES, 2) * 0.4
    with torch.no_grad():
        heat = net.heatmap(x, goals)
    torch.testing.assert_close(heat.sum((-2, -1)), torch.ones(2, 3))  # a distribution per step
    bad = goals.clone()
    bad[1, 2, 4, 0] = math.nan
    with pytest.raises(InvalidCommandError, match="goals: contain NaN or inf"):
        net.heatmap(x, bad)
    with pytest.raises(InvalidCommandError, match=r"goals: expected shape \(\.\.\., 5, 2\)"):
        net(x, goals[..., :4, :])
    with pytest.raises(InvalidCommandError, match=r"for steps \(2, 3\).*got \(4, 3, 5, 2\)"):
        net(x, torch.rand(4, 3, CANDIDATES, 2))


def test_goals_shared_by_every_step_still_broadcast() -> None:
    """One layout (1, 1, 5, 2) for all steps is the same as that layout repeated per step."""
    net = _net()
    x = torch.randn(2, 3, N_FEATURES)
    layout = torch.rand(1, 1, CANDIDATES, 2) * 0.4
    with torch.no_grad():
        once, _ = net(x, layout)
        repeated, _ = net(x, layout.expand(2, 3, CANDIDATES, 2))
    torch.testing.assert_close(once, repeated)
