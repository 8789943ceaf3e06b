"""The arm world's gymnasium environment and bench functions."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest

from sa_arm.worlds.arm.bench import bench_tick
from sa_arm.worlds.arm.gym_env import ENV_ID, register


def test_registered_env_steps() -> None:
    register()
    register()  # idempotent
    env = gym.make(ENV_ID, scenes="obstacles")
    obs, info = env.reset(seed=1)
    assert env.observation_space.contains(obs)
    obs, reward, terminated, truncated, info = env.step(np.array([0.1, 0.0, 0.0], np.float32))
    assert obs.shape == env.observation_space.shape
    assert reward == 0.0 and not terminated and not truncated
    assert info["q"].shape == (7,)


def test_arm_env_observes_the_scene_and_moves_along_the_planar_command() -> None:
    """The module docstring: the same observation as the planar env (``flatten_view``: the
    scene's objects (x, y, side), place (x, y, r), obstacles and start at their documented
    offsets, the gripper at the start at rest), and the action a planar velocity: 6 steps
    (0.3 s) of vx = 0.1 m/s move the gripper along planar +x by at most 0.1 x 0.3 m (less the
    ruckig and arm start-up), and not along y."""
    register()
    env = gym.make(ENV_ID, scenes="obstacles")
    obs, info = env.reset(seed=1)
    scene = info["scene"]
    f32 = np.float32
    np.testing.assert_allclose(obs[:2], scene.start, atol=1e-4)
    np.testing.assert_array_equal(obs[2:7], np.array([0, 0, 0, 0, -1], f32))
    want = np.column_stack([scene.objects, scene.object_sides]).astype(f32)
    np.testing.assert_allclose(obs[7:19].reshape(4, 3), want, atol=1e-6)
    np.testing.assert_array_equal(obs[19:22], np.array([*scene.place, scene.place_radius], f32))
    np.testing.assert_array_equal(obs[22:40], scene.obstacle_array().ravel().astype(f32))
    np.testing.assert_array_equal(obs[40:42], scene.start.astype(f32))
    start = obs[:2].copy()
    for _ in range(6):
        obs, *_ = env.step(np.array([0.1, 0.0, 0.0], np.float32))
    moved = obs[:2] - start
    assert 0.015 < moved[0] <= 0.1 * 0.3 + 1e-3, moved
    assert abs(moved[1]) < 2e-3, moved
    assert obs[2] == pytest.approx(0.1, abs=0.01) and obs[4] == pytest.approx(0.3)


def test_env_checker_passes() -> None:
    """gymnasium's checker reports spec violations as warnings: every warning is an error here
    except the two about the deliberately unbounded observation box (module docstring of
    ``sa_arm.worlds.gym_env``)."""
    from gymnasium.utils.env_checker import check_env

    register()
    env = gym.make(ENV_ID)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for bound in ("minimum value is -infinity", "maximum value is infinity"):
            warnings.filterwarnings("ignore", message=f".*A Box observation space {bound}")
        check_env(env.unwrapped, skip_render_check=True)


def test_bench_tick_reports_percentiles() -> None:
    out = bench_tick(n=100)
    assert out["n"] == 100
    assert 0 < out["median_us"] <= out["p99_us"]
