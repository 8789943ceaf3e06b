"""corrupt() takes the batched form; a single-episode Operator used to fail deep inside
(``_Corrupted.reset() missing 1 required positional argument: 'seeds'``) though the module
said both forms were wrapped."""

import numpy as np
import pytest

from sa_arm.operators.base import BatchOfOperators
from sa_arm.operators.corruptions import corrupt
from sa_arm.operators.pursuit import NoisyPursuit
from sa_arm.scene import sample_scenes
from sa_arm.worlds.planar import PlanarWorldBatch


def test_a_single_episode_operator_is_refused_with_the_way_to_wrap_it():
    with pytest.raises(TypeError, match=r"laggy: NoisyPursuit is not an OperatorBatch"):
        corrupt(NoisyPursuit(0), "laggy:0.2")
    scenes = sample_scenes("open", 1, 0)
    wrapped = corrupt(BatchOfOperators([NoisyPursuit(0)]), "laggy:1")  # always the previous
    wrapped.reset(scenes, [5])
    vel, _ = wrapped.act(PlanarWorldBatch(scenes).view())
    np.testing.assert_array_equal(vel, np.zeros((1, 2)))  # the previous command of step 0: none
