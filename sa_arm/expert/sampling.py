"""Start states and goals of expert problems, over the whole workspace.

The paper regresses the motion network "to the whole state space" so that it can act from any
state an operator drives the gripper to. Expert problems therefore start at positions uniform
over the workspace with velocities of random direction and speed (some at rest, some at the
scene's home position), toward a goal drawn from the scene's candidate goals: the four objects
(reach segment) and the place location (carry segment).
"""

from __future__ import annotations

import numpy as np

from sa_arm.constants import MAX_SPEED, N_OBJECTS, WORKSPACE_SIZE
from sa_arm.expert.problem import ProblemConfig
from sa_arm.geometry import scene_sdf
from sa_arm.scene import Scene

EDGE = 0.01
"""Distance of sampled start positions from the workspace edge [m]."""
P_AT_REST = 0.3
"""Probability that a start state is at rest [-]."""
P_HOME = 0.1
"""Probability that a start state is the scene's home position at rest [-]."""
BRAKE_ACCEL = 1.8
"""Deceleration assumed when checking that a start state can stop in free space [m/s^2]."""


def start_is_recoverable(
    position: np.ndarray, velocity: np.ndarray, obstacles: np.ndarray, margin: float
) -> bool:
    """Whether a state can brake to rest clear of obstacles (by ``margin``) and in the workspace.

    Straight-line braking at :data:`BRAKE_ACCEL` covers ``|v|^2 / (2 a)`` [m]; a state closer to
    an obstacle or the edge than that has no feasible trajectory and is not sampled.
    """
    speed = float(np.linalg.norm(velocity))
    stop = speed**2 / (2.0 * BRAKE_ACCEL)
    end = position + (velocity / speed * stop if speed > 0 else 0.0)
    hi = np.asarray(WORKSPACE_SIZE)
    if np.any(end < 0.003) or np.any(end > hi - 0.003):
        return False
    return bool(scene_sdf(position, obstacles) >= margin + stop + 0.002)


def sample_start(
    rng: np.random.Generator, scene: Scene, cfg: ProblemConfig
) -> tuple[np.ndarray, np.ndarray]:
    """A recoverable start state ``(position [m], velocity [m/s])`` for ``scene``."""
    obstacles = scene.obstacle_array()
    if rng.random() < P_HOME:
        return scene.start.copy(), np.zeros(2)
    hi = np.asarray(WORKSPACE_SIZE)
    for _ in range(1000):
        p = rng.uniform(EDGE, hi - EDGE)
        if rng.random() < P_AT_REST:
            v = np.zeros(2)
        else:
            ang = rng.uniform(0.0, 2.0 * np.pi)
            v = rng.uniform(0.0, MAX_SPEED) * np.array([np.cos(ang), np.sin(ang)])
        if start_is_recoverable(p, v, obstacles, cfg.margin):
            return p, v
    raise RuntimeError("could not sample a recoverable start state in 1000 tries")


def sample_goal(rng: np.random.Generator, scene: Scene) -> tuple[np.ndarray, int]:
    """A goal of ``scene``: object ``i`` (reach) or the place location (carry, index 4)."""
    k = int(rng.integers(N_OBJECTS + 1))
    goal = scene.place if k == N_OBJECTS else scene.objects[k]
    return np.asarray(goal, dtype=float).copy(), k
