"""A factory that returns one object for every episode: refused, naming the factory. The
episodes of a planar chunk run side by side, so each ``reset`` overwrote the last one's target
(the README's operator, so shared, succeeded in 1 of 20 open scenes instead of 20)."""

import sys

import numpy as np
import pytest

from sa_arm.errors import OperatorError
from sa_arm.rollout import OperatorSpec, make_jobs, run_rollouts
from sa_arm.scene import Scene, sample_scenes
from sa_arm.study import episode_specs

sys.path.insert(0, __file__.rsplit("/", 1)[0])


def _run(factory: str, n: int = 3):
    specs = episode_specs(sample_scenes("open", n, 2), n, 0, "train")
    op = OperatorSpec(f"_bad_operator:{factory}")
    return specs, run_rollouts(
        make_jobs("planar", "direct", specs, op, max_steps=20), backend="serial", progress=False
    )


def test_one_object_for_every_episode_is_refused():
    with pytest.raises(OperatorError, match=r"_bad_operator:one_object: factory\(\d+\) and "):
        _run("one_object")


def test_a_new_object_per_episode_heads_for_each_episodes_own_target():
    specs, results = _run("new_object")
    for spec, result in zip(specs, results):
        target = Scene.from_json(spec.scene_json).target_position
        pos = result.steps["position"]
        # every episode closes in on its own target (not another episode's)
        assert np.linalg.norm(pos[-1] - target) < np.linalg.norm(pos[0] - target) - 0.05
