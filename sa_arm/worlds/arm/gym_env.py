"""Gymnasium wrapper of the arm world: ``sa_arm/BaxterPickPlace-v0``.

The same environment as ``sa_arm/PlanarPickPlace-v0`` (:class:`sa_arm.worlds.gym_env.
PickPlaceEnv`: action ``Box(3,)`` ``[vx, vy, grasp]`` with grasp pressed when > 0.5, observation
the planar view flattened by :func:`sa_arm.worlds.gym_env.flatten_view`, reward 1 on success,
``truncated`` on timeout) with the world swapped for :class:`~sa_arm.worlds.arm.world.ArmWorld`,
so a policy trained on one sees the same vectors on the other. ``info`` of ``step`` carries
``outcome`` and the arm world's step info (:meth:`~sa_arm.worlds.arm.world.ArmWorld.step`):
``q``, ``qdot`` (7,) joint positions [rad] and velocities [rad/s]; ``ee_position``,
``ee_target`` (3,) the gripper frame and its smoothed target in the base frame [m];
``clipped`` (the command's norm was capped at ``MAX_SPEED``); the step's controller flags
``ik_failed``, ``no_solution``, ``edge_stop``, ``speed_limited`` and ``target_error_max`` [m];
``grasp_failed``; ``primitive_time`` [s] of the step spent in a grasp or place primitive;
``arm_contacts`` (penetrating arm contacts, should be 0); and ``fault`` (why) on a FAULT end.

This module is imported when ``sa_arm`` registers its environments, so it imports the MuJoCo
stack only when an environment is made.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym

from sa_arm.worlds.gym_env import PickPlaceEnv, check_render_mode

ENV_ID = "sa_arm/BaxterPickPlace-v0"


class BaxterPickPlaceEnv(PickPlaceEnv):
    """The arm world as a gymnasium environment.

    Args:
        scenes: Scene family sampled on reset (``open`` or ``obstacles``).
        render_mode: Only ``None`` (as :class:`~sa_arm.worlds.gym_env.PickPlaceEnv`).
        world_kwargs: Passed to :class:`~sa_arm.worlds.arm.world.ArmWorld` (``control_rate``,
            ``substeps``, ``max_steps``, ``record``).
    """

    def __init__(
        self, scenes: str = "open", render_mode: str | None = None, **world_kwargs: Any
    ) -> None:
        from sa_arm.worlds.arm.world import ArmWorld

        check_render_mode(render_mode)  # before the MuJoCo model is built
        super().__init__(world=ArmWorld(**world_kwargs), scenes=scenes)


def register() -> None:
    """Register :data:`ENV_ID` with gymnasium (idempotent)."""
    if ENV_ID not in gym.registry:
        gym.register(id=ENV_ID, entry_point="sa_arm.worlds.arm.gym_env:BaxterPickPlaceEnv")
