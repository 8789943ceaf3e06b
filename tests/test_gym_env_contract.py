"""The gymnasium environments' documented contract: ``info`` keys (the outcomes are the
Outcome enum's names)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import sa_arm  # noqa: F401  (registers the environments)
from sa_arm.worlds.base import Outcome

OUTCOMES = {o.name.lower() for o in Outcome}
ARM_INFO = {
    "outcome",
    "q",
    "qdot",
    "ee_position",
    "ee_target",
    "clipped",
    "ik_failed",
    "no_solution",
    "edge_stop",
    "speed_limited",
    "target_error_max",
    "grasp_failed",
    "primitive_time",
    "arm_contacts",
}
"""The keys :mod:`sa_arm.worlds.arm.gym_env`'s docstring lists (``fault`` only on FAULT)."""


@pytest.mark.parametrize(
    ("env_id", "keys"),
    [
        ("sa_arm/PlanarPickPlace-v0", {"outcome", "contact"}),
        ("sa_arm/BaxterPickPlace-v0", ARM_INFO),
    ],
)
def test_info_holds_the_documented_keys_through_to_the_timeout(env_id, keys) -> None:
    env = gym.make(env_id, **({"max_steps": 5} if "Baxter" in env_id else {}))
    _, info = env.reset(seed=4)
    assert set(info) == {"scene"}
    seen = []
    for _ in range(600):
        _, _, terminated, truncated, info = env.step(np.zeros(3, np.float32))
        assert set(info) == keys and info["outcome"] in OUTCOMES
        seen.append(info["outcome"])
        if terminated or truncated:
            break
    assert seen[-1] == "timeout" and truncated and not terminated
    assert set(seen[:-1]) == {"running"}
    env.close()
