"""A plug-in's view is read-only: writing to it in place raises at the plug-in's line. It
used to change the position the assistance and the recorder read on that step (the world's
state is copied into each view, so only that step was affected)."""

import sys

import numpy as np
import pytest

from sa_arm.operators.base import BatchOfOperators, OperatorCommand
from sa_arm.rollout import OperatorSpec, make_jobs, run_rollouts
from sa_arm.scene import sample_scenes
from sa_arm.study import episode_specs
from sa_arm.worlds.planar import PlanarWorldBatch

sys.path.insert(0, __file__.rsplit("/", 1)[0])


def test_an_in_place_write_to_the_view_raises():
    specs = episode_specs(sample_scenes("open", 1, 2), 1, 0, "train")
    jobs = make_jobs("planar", "direct", specs, OperatorSpec("_bad_operator:writes_view"))
    with pytest.raises(ValueError, match="read-only"):
        run_rollouts(jobs, backend="serial", progress=False)


class _Reader:
    def reset(self, scene):
        pass

    def act(self, view):
        return OperatorCommand(view.start - view.position, False)  # reads only


def test_the_batch_view_is_untouched_and_reading_still_works():
    scenes = sample_scenes("open", 3, 4)
    world = PlanarWorldBatch(scenes)
    ops = BatchOfOperators([_Reader() for _ in scenes])
    ops.reset(scenes, [0, 1, 2])
    view = world.view()
    vel, _ = ops.act(view)
    # the gripper starts at each scene's start: a_u is zero, and the batch's arrays stay writable
    np.testing.assert_array_equal(vel, np.zeros((3, 2)))
    np.testing.assert_array_equal(view.position, np.stack([s.start for s in scenes]))
    assert view.position.flags.writeable
