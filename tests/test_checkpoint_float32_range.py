"""A float64 weight beyond float32's range is refused at load, like a NaN or inf one.

The networks hold float32, so ``load_state_dict`` turned a stored float64 1e300 into inf: an
arbiter with one such weight loaded, and ``sa-arm evaluate --modes learned --episodes 2`` ran on
it (both episodes falling back mid-way, alpha mean 0.95 from the saturated head; measured).
"""

from __future__ import annotations

import pytest
import torch

from sa_arm.errors import CheckpointError
from sa_arm.policy.arbitration import ArbitrationNet
from sa_arm.policy.checkpoint import load_checkpoint

IEEE_FLOAT32_MAX = 3.4028234663852886e38
"""The largest finite IEEE 754 single-precision number, (2 - 2**-23) * 2**127."""


def _arbiter_with(path, value: float) -> None:
    net = ArbitrationNet()
    sd = {k: v.double() for k, v in net.state_dict().items()}
    sd["head.2.weight"][0, 0] = value
    payload = torch.load(_saved(net, path), weights_only=True)
    payload["state_dict"] = sd
    torch.save(payload, path)


def _saved(net: ArbitrationNet, path) -> str:
    net.save(path, "", {})
    return str(path)


@pytest.mark.parametrize("value", [1e300, -1e39, 2 * IEEE_FLOAT32_MAX])
def test_a_weight_beyond_float32_is_refused(tmp_path, value: float) -> None:
    assert torch.tensor(value, dtype=torch.float64).float().isinf()  # inf once in the network
    path = tmp_path / "arbiter.pt"
    _arbiter_with(path, value)
    with pytest.raises(CheckpointError, match=r"'head.2.weight' holds 1 value\(s\) of 64 beyond"):
        ArbitrationNet.load(path)


@pytest.mark.parametrize("value", [IEEE_FLOAT32_MAX, -1e38, 0.5])
def test_float64_weights_within_float32_load(tmp_path, value: float) -> None:
    path = tmp_path / "arbiter.pt"
    _arbiter_with(path, value)
    net, _ = ArbitrationNet.load(path)
    assert torch.isfinite(net.head[2].weight).all()
    assert load_checkpoint(path, "arbitration").state_dict["head.2.weight"].dtype == torch.float64
