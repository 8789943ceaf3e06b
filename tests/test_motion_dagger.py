"""On-policy state aggregation writes relabelled expert trajectories in the dataset layout."""

from __future__ import annotations

import numpy as np

from sa_arm.expert import load_expert_dataset
from sa_arm.geometry import scene_sdf
from sa_arm.policy.motion import MotionNet, MotionNetConfig
from sa_arm.policy.motion_dagger import MotionAggregateConfig, aggregate_motion_states
from sa_arm.policy.motion_train import motion_samples
from sa_arm.scene import Scene


def test_aggregated_states_are_relabelled_and_readable(tmp_path):
    ckpt = tmp_path / "m.pt"
    MotionNet(MotionNetConfig(hidden=(8,))).save(ckpt, {}, "")
    out = tmp_path / "agg.h5"
    cfg = MotionAggregateConfig(
        checkpoint=str(ckpt),
        out=str(out),
        episodes=4,
        states_per_episode=2,
        steps=10,
        backend="serial",
        progress=False,
    )
    summary = aggregate_motion_states(cfg)
    ds = load_expert_dataset(out)
    assert len(ds) == summary["trajectories"] > 0
    a = ds.arrays
    assert a["converged"].any()  # the loop below checks something
    for i in np.where(a["converged"])[0]:
        scene = Scene.from_json(ds.scenes[a["scene_index"][i]])
        # Every relabelled trajectory starts at the visited state and stays out of obstacles.
        np.testing.assert_allclose(a["positions"][i, 0], a["starts"][i, :2], atol=1e-6)
        assert np.min(scene_sdf(a["positions"][i].astype(float), scene.obstacle_array())) > 0
    assert len(motion_samples(str(out))["command"]) > 0
