"""An intent checkpoint whose input normalisation holds an SD <= 0 is refused at load.

Such a checkpoint (``in_std[3] = 0`` in a copy of the shipped ``intent.pt``) loaded, and
``sa-arm evaluate --modes learned --intent`` ran every step of every episode in the fallback to
direct control (fallback_episodes 2 of 2, alpha mean 0; measured): the predictor folds
``1 / SD`` into the LSTM's weights, and 1 / 0 is inf.
"""

from __future__ import annotations

import pytest
import torch

from sa_arm.errors import CheckpointError
from sa_arm.policy.intent import IntentNet, IntentNetConfig


@pytest.mark.parametrize(("buffer", "kw"), [("in_std", {}), ("object_std", {"object_hidden": 4})])
@pytest.mark.parametrize("sd", [0.0, -0.5])
def test_a_non_positive_sd_is_refused(tmp_path, buffer: str, kw: dict, sd: float) -> None:
    torch.manual_seed(0)
    net = IntentNet(IntentNetConfig(hidden=8, channels=(4, 3), mixture=bool(kw), **kw))
    ok = tmp_path / "ok.pt"
    net.save(ok, {}, "")
    assert IntentNet.load(ok).cfg == net.cfg  # SDs of 1: loads
    with torch.no_grad():
        getattr(net, buffer)[3] = sd
    bad = tmp_path / "bad.pt"
    net.save(bad, {}, "")
    with pytest.raises(CheckpointError, match=rf"'{buffer}' holds 1 SD\(s\) <= 0"):
        IntentNet.load(bad)
