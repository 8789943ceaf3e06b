"""Motion training: deterministic for a seed, checkpoint carries data hash and config."""

from __future__ import annotations

import torch

from sa_arm.data import content_hash
from sa_arm.expert import ExpertDatasetConfig, generate_expert_dataset
from sa_arm.policy.checkpoint import load_checkpoint
from sa_arm.policy.motion import MotionNet, MotionNetConfig
from sa_arm.policy.motion_train import MotionTrainConfig, train_motion


def test_training_is_deterministic_and_checkpoint_is_complete(tmp_path):
    data = tmp_path / "open.h5"
    generate_expert_dataset(
        ExpertDatasetConfig(
            scenes="open", trajectories=20, out=str(data), seed=5, backend="serial", progress=False
        )
    )
    outs = []
    for run in range(2):
        cfg = MotionTrainConfig(
            data=str(data),
            out=str(tmp_path / f"m{run}.pt"),
            net=MotionNetConfig(hidden=(16, 16)),
            epochs=2,
            batch_size=64,
            val_fraction=0.2,
            seed=1,
            progress=False,
        )
        summary = train_motion(cfg)
        outs.append(MotionNet.load(cfg.out))
    assert summary["samples_val"] > 0 and summary["samples_train"] > summary["samples_val"]
    for (k, a), (_, b) in zip(outs[0].state_dict().items(), outs[1].state_dict().items()):
        assert torch.equal(a, b), k
    ck = load_checkpoint(tmp_path / "m0.pt", "motion")
    assert ck.data_hash == content_hash(data)
    assert ck.config["train"]["epochs"] == 2 and ck.config["net"]["hidden"] == [16, 16]
    assert "in_mean" in ck.state_dict and "in_std" in ck.state_dict


def test_a_dataset_of_one_scene_is_refused_naming_the_split(tmp_path):
    """Whole scenes are held out for validation, so one scene would leave no training data."""
    import pytest

    from sa_arm.errors import DataFileError

    data = tmp_path / "one.h5"
    generate_expert_dataset(
        ExpertDatasetConfig(
            scenes="open", trajectories=4, out=str(data), seed=5, backend="serial", progress=False
        )
    )
    message = r"one.h5: 1 scene\(s\) with a converged trajectory .*need at least 2"
    with pytest.raises(DataFileError, match=message):
        train_motion(MotionTrainConfig(data=str(data), out=str(tmp_path / "m.pt"), progress=False))
    assert not (tmp_path / "m.pt").exists()


def test_a_diverged_training_run_keeps_the_existing_checkpoint(tmp_path):
    """``--lr`` so large that the weights overflow: nothing is written over the old file."""
    import pytest

    from sa_arm.errors import CheckpointError

    data = tmp_path / "open.h5"
    generate_expert_dataset(
        ExpertDatasetConfig(
            scenes="open", trajectories=12, out=str(data), seed=5, backend="serial", progress=False
        )
    )
    out = tmp_path / "m.pt"
    out.write_bytes(b"the checkpoint of yesterday")
    cfg = MotionTrainConfig(
        data=str(data),
        out=str(out),
        net=MotionNetConfig(hidden=(16, 16)),
        epochs=1,
        batch_size=64,
        val_fraction=0.2,
        lr=1e30,
        progress=False,
    )
    with pytest.raises(CheckpointError, match=r"m.pt: not written, the final training loss is nan"):
        train_motion(cfg)
    assert out.read_bytes() == b"the checkpoint of yesterday"
