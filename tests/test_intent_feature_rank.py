"""``IntentNet`` takes features (B, T, 55): episodes, steps, features, whatever the architecture.

Features of one episode without the batch axis (T, 55) used to run as torch's unbatched LSTM on
the plain model and fail in ``permute`` ("number of dimensions in the tensor input does not
match") on the object-wise one; (1, B, T, 55) failed in the LSTM; neither named the features.
"""

from __future__ import annotations

import pytest
import torch

from sa_arm.errors import InvalidCommandError
from sa_arm.policy.intent import N_FEATURES, IntentNet, IntentNetConfig

WIDTH = 55
"""Per-step inputs: p, v, a_u (6), 4 objects x 7, place - p (2), holding (1), 3 x 6 obstacles."""
T = 4
"""Steps of the test sequence."""


@pytest.mark.parametrize("kw", [{}, {"object_hidden": 4, "mixture": True}])
def test_features_without_or_with_an_extra_axis_are_named(kw: dict[str, object]) -> None:
    assert N_FEATURES == WIDTH
    torch.manual_seed(0)
    net = IntentNet(IntentNetConfig(hidden=8, channels=(4, 3), **kw)).eval()
    goals = torch.rand(1, T, 5, 2) * 0.4
    x = torch.zeros(1, T, WIDTH)
    with torch.no_grad():
        logits, _ = net(x, goals)
    assert logits.shape == (1, T, 28, 28)
    for bad in (x[0], x[None]):
        with pytest.raises(InvalidCommandError, match=rf"expected shape \(B, T, {WIDTH}\)"):
            net(bad, goals)
