"""The noisily optimal operator: its rule against geometry worked by hand, in both worlds."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sa_arm.constants import MAX_SPEED
from sa_arm.geometry import scene_sdf
from sa_arm.operators.base import Operator
from sa_arm.operators.pursuit import (
    ACCURACY,
    CLEARANCE,
    NOISE_RANGE,
    SLOW_RADIUS,
    SPEED_RANGE,
    NoisyPursuit,
    factory,
)
from sa_arm.scene import Box, Scene
from sa_arm.worlds.base import Outcome, Phase
from sa_arm.worlds.planar import PlanarWorld


def _scene(obstacles=()) -> Scene:
    return Scene(
        objects=np.array([[0.1, 0.3], [0.2, 0.3], [0.3, 0.3], [0.35, 0.2]]),
        object_sides=np.full(4, 0.04),
        target=0,
        place=np.array([0.3, 0.08]),
        start=np.array([0.1, 0.05]),
        obstacles=obstacles,
    )


def _quiet(seed: int = 3) -> NoisyPursuit:
    op = NoisyPursuit(seed)
    op.noise = 0.0  # the rule without its noise
    return op


def test_parameters_lie_in_their_ranges_and_follow_the_seed():
    ops = [factory(s) for s in range(50)]
    assert isinstance(ops[0], Operator)
    speeds = np.array([o.speed for o in ops]) / MAX_SPEED
    noise = np.array([o.noise / o.speed for o in ops])
    assert SPEED_RANGE[0] <= speeds.min() and speeds.max() <= SPEED_RANGE[1]
    assert NOISE_RANGE[0] <= noise.min() and noise.max() <= NOISE_RANGE[1]
    assert len(set(speeds.round(9))) == 50  # distinct people
    assert NoisyPursuit(7).describe() == NoisyPursuit(7).describe()


def test_heads_straight_at_the_target_at_its_speed_and_slows_on_it():
    scene = _scene()
    view = PlanarWorld().reset(scene)
    op = _quiet()
    op.reset(scene)
    cmd = op.act(view)
    to_target = scene.objects[0] - scene.start
    assert np.linalg.norm(cmd.velocity) == pytest.approx(op.speed, rel=1e-12)
    cross = cmd.velocity[0] * to_target[1] - cmd.velocity[1] * to_target[0]
    assert abs(cross) < 1e-12 and cmd.velocity @ to_target > 0 and not cmd.grasp
    # 2 cm short of the target: speed v * d / SLOW_RADIUS, no press (0.02 > 0.6 * 0.02)
    near = dataclasses.replace(view, position=scene.objects[0] - np.array([0.0, 0.02]))
    cmd = op.act(near)
    assert np.linalg.norm(cmd.velocity) == pytest.approx(op.speed * 0.02 / SLOW_RADIUS)
    assert not cmd.grasp
    # inside ACCURACY x the grasp radius (half the 4 cm side): pressed
    inside = dataclasses.replace(
        view, position=scene.objects[0] - np.array([0.0, 0.99 * ACCURACY * 0.02])
    )
    assert op.act(inside).grasp
    # the world holds the gripper in the grasp primitive: no command
    held = dataclasses.replace(view, phase=np.asarray(int(Phase.GRASP)))
    assert not np.any(op.act(held).velocity) and not op.act(held).grasp


def _run(op: NoisyPursuit, scene: Scene):
    world = PlanarWorld()
    view = world.reset(scene)
    op.reset(scene)
    path, reach_length = [view.position.copy()], None
    while True:
        cmd = op.act(view)
        result = world.step(cmd.velocity, cmd.grasp)
        view = result.view
        path.append(view.position.copy())
        if reach_length is None and int(view.phase) != Phase.REACH:
            reach_length = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
        if result.done:
            return result.outcome, np.array(path), reach_length


def test_goes_around_a_wall_on_a_near_shortest_path():
    # a 14 x 3 cm wall across the straight line from the start to the target
    wall = Box(center=(0.1, 0.18), half_extents=(0.07, 0.015))
    scene = _scene((wall,))
    outcome, path, reach = _run(_quiet(), scene)
    assert outcome == Outcome.SUCCESS
    assert scene_sdf(path, scene.obstacle_array()).min() >= 0.5 * CLEARANCE
    # shortest route keeping CLEARANCE: around a corner of the wall grown by it, worked by hand
    corner_low, corner_high = np.array([0.015, 0.15]), np.array([0.015, 0.21])
    route = (
        np.linalg.norm(corner_low - scene.start)
        + np.linalg.norm(corner_high - corner_low)
        + np.linalg.norm(scene.objects[0] - corner_high)
    )
    assert route - 0.02 <= reach <= 1.1 * route  # it stops within 1.2 cm of the centre


def test_noise_has_its_standard_deviation_and_the_episode_still_succeeds():
    scene = _scene()
    # a person slow enough that speed + 3.5 SD stays under MAX_SPEED (clipped < 0.3 %)
    seed = next(s for s in range(1000) if (o := factory(s)).speed + 3.5 * o.noise < MAX_SPEED)
    op = NoisyPursuit(seed)
    op.reset(scene)
    view = PlanarWorld().reset(scene)
    draws = np.array([op.act(view).velocity for _ in range(4000)])
    mean = (
        op.speed * (scene.objects[0] - scene.start) / np.linalg.norm(scene.objects[0] - scene.start)
    )
    np.testing.assert_allclose(draws.mean(0), mean, atol=4 * op.noise / np.sqrt(4000))
    np.testing.assert_allclose(draws.std(0), op.noise, rtol=0.05)
    outcome, _, _ = _run(NoisyPursuit(seed), scene)
    assert outcome == Outcome.SUCCESS


def test_drives_the_arm_as_a_plug_in(tmp_path):
    from sa_arm.cli import main

    out = tmp_path / "arm.json"
    argv = ["evaluate", "--world", "arm", "--episodes", "1", "--modes", "direct"]
    argv += ["--operator", "sa_arm.operators.pursuit:factory", "--json", str(out)]
    assert main(argv) == 0
    import json

    (row,) = json.loads(out.read_text())["results"]
    assert row["success_rate"] == 1.0
