"""Gymnasium wrapper of the arm world: ``sa_arm/BaxterPickPlace-v0``.

- Action: ``Box(3,)`` ``[vx, vy, grasp]``: planar velocity [m/s] (speed above ``MAX_SPEED`` is
  clipped by the world and flagged) and the grasp button (pressed when ``grasp > 0.5``).
- Observation: the planar view flattened by :func:`flatten_view` (:data:`OBSERVATION_SIZE`
  floats, the :class:`~sa_arm.worlds.base.PlanarView` fields in declaration order). The hidden
  target is not in it.
- Reward: 1 on the step that ends in SUCCESS, else 0.
- ``terminated`` on SUCCESS / WRONG_OBJECT / DROPPED, ``truncated`` on TIMEOUT; ``info`` is the
  world's step info plus ``outcome`` (an :class:`~sa_arm.worlds.base.Outcome` name).
- ``reset(seed=s, options={"scene": Scene | None, "family": "open" | "obstacles"})``: a given
  scene, or one sampled from the family with the seed.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from sa_arm.constants import MAX_OBSTACLES, MAX_SPEED, N_OBJECTS
from sa_arm.errors import InvalidCommandError
from sa_arm.geometry import OBSTACLE_FEATURES
from sa_arm.scene import Scene, check_family, sample_scene
from sa_arm.worlds.arm.world import ArmWorld
from sa_arm.worlds.base import Outcome, PlanarView

ENV_ID = "sa_arm/BaxterPickPlace-v0"
OBSERVATION_SIZE = 1 + 2 + 2 + 1 + 1 + 2 * N_OBJECTS + N_OBJECTS + 2 + 1 + (
    MAX_OBSTACLES * OBSTACLE_FEATURES) + 2
"""time, position, velocity, phase, held, objects, object_sides, place, place_radius,
obstacles, start."""


def flatten_view(view: PlanarView) -> np.ndarray:
    """The fields of an unbatched view concatenated in declaration order, float32."""
    parts = [np.ravel(np.asarray(v, dtype=np.float64)) for v in view.__dict__.values()]
    return np.concatenate(parts).astype(np.float32)


class BaxterPickPlaceEnv(gym.Env):
    """The arm world as a gymnasium environment (see module docstring).

    Args:
        family: Scene family sampled on reset when no scene is given.
        world_kwargs: Passed to :class:`~sa_arm.worlds.arm.world.ArmWorld`.
    """

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(self, family: str = "open", **world_kwargs: Any) -> None:
        self.family = check_family(family)
        self.world = ArmWorld(**world_kwargs)
        self.action_space = spaces.Box(
            low=np.array([-MAX_SPEED, -MAX_SPEED, 0.0], dtype=np.float32),
            high=np.array([MAX_SPEED, MAX_SPEED, 1.0], dtype=np.float32),
            dtype=np.float32,
        )
        self.observation_space = spaces.Box(-np.inf, np.inf, (OBSERVATION_SIZE,), np.float32)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        options = options or {}
        scene: Scene | None = options.get("scene")
        if scene is None:
            family = check_family(options.get("family", self.family))
            scene_seed = int(self.np_random.integers(2**31)) if seed is None else int(seed)
            scene = sample_scene(family, scene_seed)
        view = self.world.reset(scene)
        return flatten_view(view), {"scene": scene.to_dict()}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        a = np.asarray(action, dtype=float)
        if a.shape != (3,):
            raise InvalidCommandError(f"action: expected shape (3,), got {a.shape}")
        result = self.world.step(a[:2], bool(a[2] > 0.5))
        outcome = result.outcome
        info = dict(result.info, outcome=outcome.name)
        reward = 1.0 if outcome == Outcome.SUCCESS else 0.0
        truncated = result.done and outcome == Outcome.TIMEOUT
        terminated = result.done and not truncated
        return flatten_view(result.view), reward, terminated, truncated, info


def register() -> None:
    """Register :data:`ENV_ID` with gymnasium (idempotent)."""
    if ENV_ID not in gym.registry:
        gym.register(id=ENV_ID, entry_point="sa_arm.worlds.arm.gym_env:BaxterPickPlaceEnv")
