"""The gymnasium environments' documented contract: ``info`` keys, actions outside the box and
the reset RNG, each checked against an independent fact (the Outcome enum, the speed-limit rule
applied by hand, gymnasium's own seeding)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils import seeding

import sa_arm  # noqa: F401  (registers the environments)
from sa_arm.constants import MAX_SPEED
from sa_arm.scene import sample_scene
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


@pytest.mark.parametrize("env_id", ["sa_arm/PlanarPickPlace-v0", "sa_arm/BaxterPickPlace-v0"])
def test_an_action_outside_the_box_moves_as_its_speed_capped_direction(env_id) -> None:
    """The docstring: a finite action outside the box is scaled to norm MAX_SPEED, direction
    kept, and its grasp pressed when > 0.5: the same trajectory as that capped action."""
    env = gym.make(env_id).unwrapped
    wild = np.array([3.0, -4.0, 7.0])  # norm 5 m/s, grasp far above the box
    capped = np.array([0.6 * MAX_SPEED, -0.8 * MAX_SPEED, 1.0])
    assert not env.action_space.contains(wild.astype(np.float32))
    runs = []
    for action in (wild, capped):
        env.reset(seed=2)
        runs.append([env.step(action)[0] for _ in range(8)])
    np.testing.assert_allclose(runs[0], runs[1], rtol=0, atol=1e-12)
    env.close()


def test_reset_without_a_seed_continues_gymnasiums_seeded_generator() -> None:
    """``reset(seed=s)`` draws the scene seed from gymnasium's ``np_random(s)``; a later
    ``reset()`` takes the generator's next draw (gymnasium's documented seeding)."""
    env = gym.make("sa_arm/PlanarPickPlace-v0", scenes="obstacles")
    rng, _ = seeding.np_random(11)
    _, first = env.reset(seed=11)
    _, second = env.reset()
    for info in (first, second):
        want = sample_scene("obstacles", int(rng.integers(2**31 - 1)))
        assert info["scene"] == want


def test_reset_refuses_an_unknown_option_and_gymnasiums_checker_still_passes() -> None:
    """``options={"scenes": scene}`` ran a sampled scene, not the one given, without a word."""
    import warnings

    from gymnasium.utils.env_checker import check_env

    env = gym.make("sa_arm/PlanarPickPlace-v0").unwrapped
    scene = sample_scene("obstacles", 3)
    with pytest.raises(ValueError, match=r"options: unknown key\(s\) \['scenes'\]"):
        env.reset(seed=0, options={"scenes": scene})
    assert env.reset(options={"scene": scene})[1]["scene"] is scene
    assert env.reset(options={})[1]["scene"] != scene
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for bound in ("minimum value is -infinity", "maximum value is infinity"):
            warnings.filterwarnings("ignore", message=f".*A Box observation space {bound}")
        check_env(env)
