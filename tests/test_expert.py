"""Trajectory optimizer against facts that do not come from its code."""

from __future__ import annotations

import numpy as np
import pytest

from sa_arm.constants import DT, MAX_ACCEL, MAX_SPEED
from sa_arm.errors import InvalidCommandError, SceneError
from sa_arm.expert import (
    InfeasibleProblemError,
    ProblemConfig,
    SolverConfig,
    optimize_trajectory,
)
from sa_arm.geometry import sdf_obstacles
from sa_arm.scene import Box, Disc, sample_scene


def test_min_acceleration_is_the_analytic_cubic():
    # Minimising the sum of squared second differences with both end positions and velocities
    # fixed gives zero fourth differences: the cubic through (-1, x0), (0, x0), (T, g), (T+1, g).
    cfg = SolverConfig(problem=ProblemConfig(w_goal=0.0))
    start, goal = np.array([0.10, 0.08]), np.array([0.27, 0.30])
    r = optimize_trajectory(start, [0.0, 0.0], goal, None, cfg)
    T = cfg.problem.horizon
    t = np.arange(T + 1)
    for d in range(2):
        coef = np.polyfit([-1, 0, T, T + 1], [start[d], start[d], goal[d], goal[d]], 3)
        np.testing.assert_allclose(r.positions[:, d], np.polyval(coef, t), atol=1e-7)
    assert r.converged


def test_min_acceleration_with_start_velocity_is_the_analytic_cubic():
    cfg = SolverConfig(problem=ProblemConfig(w_goal=0.0))
    start, v0, goal = np.array([0.2, 0.2]), np.array([0.05, -0.04]), np.array([0.1, 0.3])
    r = optimize_trajectory(start, v0, goal, None, cfg)
    T = cfg.problem.horizon
    back = start - v0 * DT
    for d in range(2):
        coef = np.polyfit([-1, 0, T, T + 1], [back[d], start[d], goal[d], goal[d]], 3)
        np.testing.assert_allclose(r.positions[:, d], np.polyval(coef, np.arange(T + 1)), atol=1e-7)


def test_free_space_rest_to_rest_is_a_straight_line_to_the_goal():
    start, goal = np.array([0.05, 0.05]), np.array([0.35, 0.30])
    r = optimize_trajectory(start, [0.0, 0.0], goal)
    assert r.converged
    u = (goal - start) / np.linalg.norm(goal - start)
    off_line = (r.positions - start) @ np.array([-u[1], u[0]])
    assert np.max(np.abs(off_line)) < 1e-6
    np.testing.assert_allclose(r.positions[-1], goal, atol=1e-12)
    assert np.linalg.norm(r.velocities[-1]) < 1e-9 or np.allclose(r.positions[-1], goal)


def test_limits_of_the_planar_world_hold():
    r = optimize_trajectory([0.02, 0.02], [0.3, 0.0], [0.38, 0.38])
    assert r.converged
    assert np.max(np.linalg.norm(r.velocities, axis=1)) <= MAX_SPEED + 1e-9
    assert np.max(np.linalg.norm(r.commands, axis=1)) <= MAX_SPEED + 1e-9
    acc = np.diff(r.velocities, axis=0) / DT
    assert np.max(np.linalg.norm(acc, axis=1)) <= MAX_ACCEL + 1e-9


def test_commands_replayed_in_the_planar_world_reproduce_the_trajectory():
    from sa_arm.worlds.planar import PlanarWorldBatch

    scene = sample_scene("open", 3)
    goal = scene.objects[0]
    r = optimize_trajectory(scene.start, [0.0, 0.0], goal)
    world = PlanarWorldBatch([scene])
    world.reset()
    for t in range(len(r.commands) - 1):
        world.step(r.commands[t][None], np.zeros(1, dtype=bool))
        np.testing.assert_allclose(world.position[0], r.positions[t + 1], atol=1e-6)


@pytest.mark.parametrize("obstacle", [Disc((0.2, 0.2), 0.05), Box((0.2, 0.2), (0.08, 0.02))])
def test_clearance_at_least_margin_around_a_blocking_obstacle(obstacle):
    obstacles = np.zeros((3, 6))
    obstacles[0] = obstacle.encode()
    r = optimize_trajectory([0.2, 0.05], [0.0, 0.0], [0.2, 0.35], obstacles)
    assert r.converged, r.status
    d = sdf_obstacles(r.positions, obstacles)[:, 0]
    assert np.min(d) >= ProblemConfig().margin - 1e-9
    # The segments between waypoints stay outside too (the world sweeps them).
    mid = 0.5 * (r.positions[1:] + r.positions[:-1])
    assert np.min(sdf_obstacles(mid, obstacles)[:, 0]) > 0


def test_clearance_in_sampled_obstacle_scenes():
    rng = np.random.default_rng(1)
    margin = ProblemConfig().margin
    for seed in range(5):
        scene = sample_scene("obstacles", 500 + seed)
        obs = scene.obstacle_array()
        for goal in (scene.objects[rng.integers(4)], scene.place):
            r = optimize_trajectory(scene.start, [0.0, 0.0], goal, obs)
            assert r.converged, r.status
            assert np.min(sdf_obstacles(r.positions, obs)) >= margin - 1e-9


def test_a_wall_across_the_workspace_is_reported_not_converged():
    wall = np.zeros((3, 6))
    wall[0] = Box((0.2, 0.2), (0.21, 0.02)).encode()
    r = optimize_trajectory([0.2, 0.05], [0.0, 0.0], [0.2, 0.35], wall)
    assert not r.converged
    assert r.violation.clearance > 0 or "limit" in r.status or "decrease" in r.status


def test_bad_inputs_raise_named_errors():
    obstacles = np.zeros((3, 6))
    obstacles[0] = Disc((0.2, 0.2), 0.05).encode()
    with pytest.raises(SceneError, match="goal"):
        optimize_trajectory([0.1, 0.1], [0, 0], [0.5, 0.1])
    with pytest.raises(InfeasibleProblemError, match="goal"):
        optimize_trajectory([0.1, 0.1], [0, 0], [0.2, 0.21], obstacles)
    with pytest.raises(InvalidCommandError, match="start_velocity"):
        optimize_trajectory([0.1, 0.1], [np.nan, 0], [0.2, 0.3])
    with pytest.raises(InvalidCommandError, match="start"):
        optimize_trajectory([0.1], [0, 0], [0.2, 0.3])
