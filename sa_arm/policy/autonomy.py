"""The ``autonomy`` mode: the robot alone, driven by the motion policy toward the TRUE goal.

An oracle upper bound on assistance (it is given the hidden target at reset): ``a_s = a_r =
pi_r(state, true goal)`` and ``alpha = 1``. The robot also presses grasp itself when the gripper
is over the goal (within half its grasp radius, or of the place radius) and nearly at rest
(below :data:`GRASP_SPEED`), so the mode completes the task on its own; the operator's presses
still count.
"""

from __future__ import annotations

import numpy as np

from sa_arm.constants import N_OBJECTS
from sa_arm.modes import ModeConfig, register_mode
from sa_arm.policy.base import AssistOutput, PlanarObservation
from sa_arm.policy.defaults import default_checkpoint
from sa_arm.policy.motion import MotionPolicy
from sa_arm.policy.motion_rescue import MotionRescue

GRASP_SPEED = 0.03
"""The robot presses grasp only below this speed [m/s]."""
CARRY = 2


def true_goal(obs: PlanarObservation, targets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Current true goal position (N, 2) [m] and its tolerance (N,) [m]."""
    rows = np.arange(len(targets))
    carry = obs.phase >= CARRY
    goal = np.where(carry[:, None], obs.place, obs.objects[rows, targets])
    tol = np.where(carry, obs.place_radius, obs.object_sides[rows, targets] / 2.0)
    return goal, tol


class Autonomy:
    """Full autonomy toward the true goal (see the module docstring)."""

    def __init__(self, motion: MotionPolicy, rescue: bool = True) -> None:
        self.motion = motion
        self.rescue = MotionRescue(motion) if rescue else None

    def reset(self, obs: PlanarObservation, targets: np.ndarray | None = None) -> None:
        if targets is None:
            raise ValueError("autonomy: needs the true targets (it is an oracle mode)")
        self.targets = np.asarray(targets, dtype=np.int64)
        if np.any((self.targets < 0) | (self.targets >= N_OBJECTS)):
            raise ValueError(f"autonomy: targets must be object indices, got {self.targets}")
        if self.rescue is not None:
            self.rescue.reset(len(self.targets))

    def step(self, obs: PlanarObservation, a_u: np.ndarray) -> AssistOutput:
        goal, tol = true_goal(obs, self.targets)
        a_r = self.motion.act(obs.position, obs.velocity, goal, obs.obstacles)
        if self.rescue is not None:
            a_r = self.rescue(obs, goal, a_r)
        near = np.linalg.norm(obs.position - goal, axis=-1) <= 0.5 * tol
        slow = np.linalg.norm(obs.velocity, axis=-1) <= GRASP_SPEED
        n = len(a_u)
        return AssistOutput(
            a_s=a_r,
            alpha=np.ones(n),
            a_r=a_r,
            scores=None,
            fallback=np.zeros(n, dtype=bool),
            grasp=near & slow,
            rescue=None if self.rescue is None else self.rescue.active.copy(),
        )


def _build(config: ModeConfig, name: str) -> Autonomy:
    path = default_checkpoint("motion", config.scenes, config.checkpoints)
    return Autonomy(MotionPolicy.from_checkpoint(path), rescue=config.rescue)


register_mode("autonomy", _build)
