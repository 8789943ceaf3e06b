"""aggregate_motion_states refuses counts it cannot run and writes no file without trajectories.

Before: steps=0 or states_per_episode=0 wrote a 0-trajectory file (summary converged_fraction
nan) that load_expert_dataset refuses ("dataset 'positions' has shape (0,), expected (0, 61,
2)"), episodes=0 died in numpy's 'need at least one array to stack', and noise=nan failed in the
world ('a_s: NaN or inf in the command of episodes [0, 1]') (measured).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

import sa_arm.policy.motion_dagger as md
from sa_arm.policy.motion_dagger import MotionAggregateConfig, aggregate_motion_states


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("episodes", 0, "episodes: expected a whole number >= 1, got 0"),
        ("steps", 0, "steps: expected a whole number >= 1, got 0"),
        ("states_per_episode", 0, "states_per_episode: expected a whole number >= 1, got 0"),
        ("episodes", True, "episodes: expected a whole number >= 1, got True"),
        ("noise", float("nan"), r"noise: expected a finite SD >= 0 \[m/s\], got nan"),
        ("noise", -0.1, r"noise: expected a finite SD >= 0 \[m/s\], got -0.1"),
    ],
)
def test_counts_and_noise_are_checked_first(
    tmp_path: Path, field: str, value: object, message: str
) -> None:
    out = tmp_path / "d.h5"
    cfg = MotionAggregateConfig(out=str(out), episodes=2, backend="serial", progress=False)
    with pytest.raises(ValueError, match=message):
        aggregate_motion_states(dataclasses.replace(cfg, **{field: value}))
    assert not out.exists()


def test_no_relabelled_state_writes_nothing(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.setattr(md, "_rollout_states", lambda cfg, scenes: [])  # every state skipped
    out = tmp_path / "d.h5"
    cfg = MotionAggregateConfig(out=str(out), episodes=2, backend="serial", progress=False)
    with pytest.raises(ValueError, match="none of the 0 visited states of 2 rollouts"):
        aggregate_motion_states(cfg)
    assert not out.exists()
