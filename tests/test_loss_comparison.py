"""The training-loss comparison of the report: action-loss arbiters, paired with alpha-MSE ones."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from sa_arm.loss_comparison import compare_losses
from sa_arm.study import EvaluateConfig, evaluate

EPISODES = 4
TINY = dict(pretrain_episodes=3, episodes_per_round=2, pretrain_epochs=1, round_epochs=1)


@pytest.fixture(scope="module")
def alpha_eval() -> dict:
    cfg = EvaluateConfig(
        json="", scenes="open", modes="learned,learned-linear", episodes=EPISODES, backend="serial"
    )
    return evaluate(cfg, progress=False)


def test_action_loss_arbiters_are_paired_episode_by_episode(tmp_path, alpha_eval) -> None:
    out = compare_losses(alpha_eval, tmp_path, EPISODES, rounds=1, backend="serial", **TINY)
    # Each blend's run trained with the action loss and that blend, recorded in the checkpoint.
    for blend, path in out["checkpoints"].items():
        trained = torch.load(path, weights_only=True)["config"]
        assert '"loss": "action"' in trained and f'"blend": "{blend}"' in trained
    assert [r["mode"] for r in out["results"]] == [
        "learned (alpha MSE)",
        "learned (action loss)",
        "learned-linear (alpha MSE)",
        "learned-linear (action loss)",
    ]
    # The paired difference is the mean over the episodes both completed, by episode index.
    ours = evaluate(
        EvaluateConfig(
            json="",
            scenes="open",
            modes="learned-linear",
            episodes=EPISODES,
            arbitration=out["checkpoints"]["linear"],
            backend="serial",
        ),
        progress=False,
    )["episodes"]["learned-linear"]
    ref = alpha_eval["episodes"]["learned-linear"]
    both = np.array(ours["success"]) & np.array(ref["success"])
    d = np.array(ours["completion_time"])[both] - np.array(ref["completion_time"])[both]
    p = out["paired"]["learned-linear: action - alpha"]
    assert p["pairs"] == both.sum()
    assert p["difference_mean"] == pytest.approx(d.mean())
    # A second call resumes the finished runs instead of training again.
    from pathlib import Path

    stamps = {b: Path(p).stat().st_mtime_ns for b, p in out["checkpoints"].items()}
    again = compare_losses(alpha_eval, tmp_path, EPISODES, rounds=1, backend="serial", **TINY)
    assert again["paired"] == out["paired"]
    assert {b: Path(p).stat().st_mtime_ns for b, p in again["checkpoints"].items()} == stamps


def test_refuses_an_alpha_evaluation_of_other_episodes(tmp_path, alpha_eval) -> None:
    with pytest.raises(ValueError, match="seed"):
        compare_losses(alpha_eval, tmp_path, EPISODES, seed=1, rounds=1, **TINY)
