"""Raw intent inputs of the wrong width are refused naming the input.

A position (or velocity, command, place, start) of 3 columns used to fail deep in the feature
arithmetic with numpy's or torch's broadcast error ("The size of tensor a (2) must match the size
of tensor b (3)"), naming neither the input nor the expected (x, y) width; ``IntentNet.infer``
raised that bare RuntimeError.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from sa_arm.errors import InvalidCommandError
from sa_arm.policy.intent import N_FEATURES, IntentNet, IntentNetConfig, intent_features

PLANAR = 2
"""Every point and velocity of the planar task is (x, y)."""
T = 3
"""Steps of the test sequences."""
INPUTS = ("position", "velocity", "a_u", "place", "start")


def _inputs(width: dict[str, int]) -> dict[str, np.ndarray]:
    """One (T, ...) sequence; the inputs named in ``width`` get that many columns."""
    rng = np.random.default_rng(0)
    out = {name: rng.uniform(0.0, 0.4, (T, width.get(name, PLANAR))) for name in INPUTS}
    out["objects"] = rng.uniform(0.0, 0.4, (T, 4, PLANAR))
    out["held"] = np.full(T, -1)
    out["obstacles"] = np.zeros((T, 3, 6))
    return out


def _features(q: dict[str, np.ndarray]) -> np.ndarray:
    keys = ("position", "velocity", "a_u", "objects", "place", "held", "obstacles", "start")
    return intent_features(*(q[k] for k in keys))


def test_the_right_widths_give_the_feature_width() -> None:
    assert _features(_inputs({})).shape == (T, N_FEATURES)


@pytest.mark.parametrize("name", INPUTS)
@pytest.mark.parametrize("as_torch", [False, True])
def test_a_wrong_width_is_named(name: str, as_torch: bool) -> None:
    q = _inputs({name: PLANAR + 1})
    if as_torch:
        q = {k: torch.as_tensor(v) for k, v in q.items()}
    with pytest.raises(InvalidCommandError, match=rf"^{name}: expected shape \(\.\.\., 2\)"):
        _features(q)


def test_infer_names_a_wrong_position_width() -> None:
    torch.manual_seed(0)
    net = IntentNet(IntentNetConfig(hidden=8, channels=(4, 3))).eval()
    b = 2
    args = [
        torch.rand(b, T, PLANAR + 1),  # position (x, y, z)
        torch.zeros(b, T, PLANAR),
        torch.zeros(b, T, PLANAR),
        torch.rand(b, T, 4, PLANAR) * 0.4,
        torch.rand(b, T, PLANAR) * 0.4,
        -torch.ones(b, T),
        torch.zeros(b, T, 3, 6),
        torch.full((b, T, 4), 0.04),
    ]
    with pytest.raises(InvalidCommandError, match=r"^position: expected shape \(\.\.\., 2\)"):
        net.infer(*args)
