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
    # ... at rest: the first-order velocity state has decayed below 1 mm/s by the last step
    assert np.linalg.norm(r.velocities[-1]) < 1e-3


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
    # the wall blocks the way: the best trajectory still passes through it
    assert r.violation.clearance > 0 and "infeasible" in r.status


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


# --- fallback: problems the direct and the detour attempts both fail --------------------------
def _replay_in_world(r, obstacles):
    """Drive the planar world with the trajectory's commands from its start state."""
    from sa_arm.scene import Scene
    from sa_arm.worlds.planar import PlanarWorldBatch

    present = [o for o in obstacles if o[0] > 0.5]
    shapes = tuple(
        Box(tuple(o[2:4]), tuple(o[4:6])) if o[1] > 0.5 else Disc(tuple(o[2:4]), o[4])
        for o in present
    )
    corners = [[0.02, 0.38], [0.38, 0.38], [0.38, 0.02], [0.2, 0.39]]
    scene = Scene(corners, [0.03] * 4, 0, [0.2, 0.01], r.positions[0], shapes, "obstacles")
    world = PlanarWorldBatch([scene])
    world.reset()
    world.velocity = r.velocities[:1].copy()
    for t in range(len(r.commands) - 1):
        world.step(r.commands[t][None], np.zeros(1, dtype=bool))
        assert not world.contact[0], f"contact at step {t}"
        np.testing.assert_allclose(world.position[0], r.positions[t + 1], atol=1e-6)


def _assert_clear_and_inside(r, obstacles):
    margin = ProblemConfig().margin
    assert np.min(sdf_obstacles(r.positions, obstacles)) >= margin - 1e-9
    # The segments the world sweeps between waypoints, sampled every 1/40 of a step.
    s = np.linspace(0.0, 1.0, 41)[:, None, None]
    seg = (1.0 - s) * r.positions[None, :-1] + s * r.positions[None, 1:]
    assert np.min(sdf_obstacles(seg.reshape(-1, 2), obstacles)) >= margin - 1e-9
    assert np.min(r.positions) >= 0.0 and np.max(r.positions) <= 0.4
    assert np.max(np.linalg.norm(r.velocities[1:], axis=1)) <= MAX_SPEED + 1e-9
    assert np.max(np.linalg.norm(r.commands, axis=1)) <= MAX_SPEED + 1e-9
    acc = np.diff(r.velocities, axis=0) / DT
    assert np.max(np.linalg.norm(acc, axis=1)) <= MAX_ACCEL + 1e-9


def _obstacles(*shapes):
    out = np.zeros((3, 6))
    for i, s in enumerate(shapes):
        out[i] = s.encode()
    return out


def test_fallback_solves_a_fast_start_the_first_attempts_drive_through_an_obstacle():
    # Moving at 0.31 m/s away from the goal, above three obstacles (rounded from a failure of
    # the expert-dataset distribution): the direct and the detour attempts both settle in a
    # local minimum that crosses an obstacle.
    obstacles = _obstacles(
        Box((0.25, 0.19), (0.04, 0.02)), Disc((0.15, 0.18), 0.03), Box((0.16, 0.18), (0.05, 0.02))
    )
    args = ([0.17, 0.31], [-0.26, -0.17], [0.32, 0.11], obstacles)
    before = optimize_trajectory(*args, SolverConfig(fallback=False))
    assert not before.converged and before.violation.clearance > 0.005
    r = optimize_trajectory(*args)
    assert r.converged, r.status
    assert "fallback" in r.status
    _assert_clear_and_inside(r, obstacles)
    _replay_in_world(r, obstacles)
    np.testing.assert_allclose(r.positions[-1], [0.32, 0.11], atol=1e-12)


def test_fallback_keeps_a_path_past_a_disc_near_the_edge_inside_the_workspace():
    # A 2 cm gap between the disc and the left edge, narrower than the preferred clearance
    # (4 cm): without the fallback, the stationary point leaves the workspace.
    obstacles = _obstacles(Disc((0.06, 0.15), 0.04))
    args = ([0.05, 0.05], [0.0, 0.0], [0.04, 0.29], obstacles)
    before = optimize_trajectory(*args, SolverConfig(fallback=False))
    assert not before.converged and before.violation.workspace > 1e-4
    assert np.min(before.positions) < 0.0
    r = optimize_trajectory(*args)
    assert r.converged, r.status
    assert "w_limit x10" in r.status
    _assert_clear_and_inside(r, obstacles)
    _replay_in_world(r, obstacles)


def test_a_start_that_cannot_brake_before_an_obstacle_is_reported_not_converged():
    # 5 mm below a disc, moving toward it at 0.3 m/s: one step can change the velocity by
    # MAX_ACCEL * DT = 0.1 m/s only, so x_1 is at least 1 cm further up, inside the disc.
    obstacles = _obstacles(Disc((0.2, 0.2), 0.05))
    r = optimize_trajectory([0.2, 0.145], [0.0, 0.3], [0.2, 0.35], obstacles)
    assert not r.converged
    assert not r.violation.feasible


def test_fallback_leaves_problems_solved_without_it_unchanged():
    from sa_arm.expert.sampling import sample_goal, sample_start

    rng = np.random.default_rng(11)
    cfg = SolverConfig(fallback=False)
    for seed in range(12):
        scene = sample_scene("obstacles", 800 + seed)
        for _ in range(2):
            p0, v0 = sample_start(rng, scene, cfg.problem)
            goal, _ = sample_goal(rng, scene)
            a = optimize_trajectory(p0, v0, goal, scene.obstacle_array(), cfg)
            b = optimize_trajectory(p0, v0, goal, scene.obstacle_array())
            if a.converged:
                np.testing.assert_array_equal(a.positions, b.positions)
                assert (a.cost, a.iterations, a.status) == (b.cost, b.iterations, b.status)
