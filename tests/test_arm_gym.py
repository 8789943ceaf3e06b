"""The arm world's gymnasium environment and bench functions."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np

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


def test_env_checker_passes() -> None:
    from gymnasium.utils.env_checker import check_env

    register()
    env = gym.make(ENV_ID)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check_env(env.unwrapped, skip_render_check=True)


def test_bench_tick_reports_percentiles() -> None:
    out = bench_tick(n=100)
    assert out["n"] == 100
    assert 0 < out["median_us"] <= out["p99_us"]
