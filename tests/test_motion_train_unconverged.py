"""A dataset whose trajectories all failed to converge is named for that, not as holding no
scenes: 'train motion --data' on 100 trajectories over 25 scenes, none converged, said
'0 scene(s); need at least 2' (measured)."""

from __future__ import annotations

from pathlib import Path

import h5py
import pytest

from sa_arm.errors import DataFileError
from sa_arm.expert import ExpertDatasetConfig, generate_expert_dataset, load_expert_dataset
from sa_arm.policy.motion_train import MotionTrainConfig, train_motion


def test_no_converged_trajectory_is_named(tmp_path: Path) -> None:
    data = tmp_path / "none.h5"
    cfg = ExpertDatasetConfig(
        trajectories=8, out=str(data), seed=5, per_scene=2, backend="serial", progress=False
    )
    generate_expert_dataset(cfg)
    with h5py.File(data, "r+") as f:  # as if the solver had failed everywhere
        f["converged"][...] = False
    assert len(load_expert_dataset(data).scenes) == 4  # 8 trajectories, 2 per scene
    out = tmp_path / "m.pt"
    message = r"none.h5: 0 scene\(s\) with a converged trajectory \(0 converged trajectories"
    with pytest.raises(DataFileError, match=message):
        train_motion(MotionTrainConfig(data=str(data), out=str(out), progress=False))
    assert not out.exists()
