"""Closed-loop evaluation of the motion policy pi_r in the planar world.

From random recoverable start states (position anywhere in the workspace, random velocity;
:mod:`sa_arm.expert.sampling`) of held-out scenes, pi_r drives the planar world alone toward
the true goal: the scene's hidden target (reach segment) for even episodes, the place location
(carry segment) for odd ones. The same starts are solved by the optimizer, which gives the
reference path length and the held-out imitation error.

Metrics:
- ``success_rate``: reached the goal (within the object's grasp radius or the place radius)
  at rest (speed below :data:`REST_SPEED`) within :data:`HORIZON_S`;
- ``contact_rate``: episodes with an obstacle contact stop; ``penetrations``: states inside an
  obstacle (the world forbids them; counted as a check);
- ``path_ratio_mean``: path length until first entering the goal region, over the optimizer's
  path length until the same, from the same start (successful episodes);
- ``angle_deg_median`` / ``angle_deg_p95``: angle between pi_r and the optimizer's command
  along the optimizer's held-out trajectories, where the optimizer moves faster than 2 cm/s.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sa_arm.constants import N_OBJECTS
from sa_arm.expert.optimizer import SolverConfig, optimize_trajectory
from sa_arm.expert.sampling import sample_start
from sa_arm.geometry import scene_sdf
from sa_arm.policy.motion import MotionPolicy
from sa_arm.scene import Scene, eval_scene_set

REST_SPEED = 0.02
"""Speed below which the gripper counts as at rest [m/s]."""
HORIZON_S = 10.0
"""Time allowed to reach the goal [s]."""


def _scenes(family: str, n: int) -> list[Scene]:
    """The first ``n`` shipped evaluation scenes of ``family``, cycled if ``n`` exceeds them.

    Raises:
        SceneError: the shipped scene file is missing or corrupt (never silently resampled:
            figures on other scenes would not compare with the shipped ones).
    """
    scenes = eval_scene_set(family)
    return [scenes[i % len(scenes)] for i in range(n)]


def evaluate_motion(
    policy: MotionPolicy,
    family: str = "obstacles",
    episodes: int = 200,
    seed: int = 0,
    solver: SolverConfig | None = None,
) -> dict[str, Any]:
    """Roll pi_r out in the planar world on held-out scenes; see the module docstring.

    Args:
        policy: The motion policy.
        family: Scene family (held-out evaluation scenes of ``sa_arm.scene``).
        episodes: Number of episodes (one start state each).
        seed: Seed of the start states.
        solver: Optimizer settings for the reference trajectories.

    Returns:
        The metrics of the module docstring plus ``episodes``, ``family``, ``optimizer_converged``.

    Raises:
        ValueError: ``episodes`` is not a whole number >= 1.
    """
    from sa_arm.worlds.planar import PlanarWorldBatch

    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise ValueError(f"episodes: expected a whole number >= 1, got {episodes!r}")
    solver = solver or SolverConfig()
    scenes = _scenes(family, episodes)
    rng = np.random.default_rng([seed, 0x3E7A])
    starts, vels, goals, radii = [], [], [], []
    for i, scene in enumerate(scenes):
        p, v = sample_start(rng, scene, solver.problem)
        carry = i % 2 == 1
        goals.append(scene.place if carry else scene.objects[scene.target])
        radii.append(scene.place_radius if carry else scene.grasp_radii[scene.target])
        starts.append(p)
        vels.append(v)
    starts_a, vels_a, goals_a = np.array(starts), np.array(vels), np.array(goals)
    radii_a = np.array(radii)
    obstacles = np.stack([s.obstacle_array() for s in scenes])

    world = PlanarWorldBatch(scenes)
    world.reset()
    world.position = starts_a.copy()
    world.velocity = vels_a.copy()
    steps = round(HORIZON_S / world.dt)
    n = len(scenes)
    success = np.zeros(n, dtype=bool)
    contact = np.zeros(n, dtype=bool)
    penetrations = 0
    length = np.zeros(n)
    entry_length = np.full(n, np.nan)
    no_grasp = np.zeros(n, dtype=bool)
    for _ in range(steps):
        active = ~success
        if not active.any():
            break
        a_r = policy.act(world.position, world.velocity, goals_a, obstacles)
        a_r[~active] = 0.0
        prev = world.position.copy()
        world.step(a_r, no_grasp)
        length += np.where(active, np.linalg.norm(world.position - prev, axis=1), 0.0)
        contact |= world.contact & active
        penetrations += int(np.sum(scene_sdf(world.position, obstacles) < 0.0))
        at_goal = np.linalg.norm(world.position - goals_a, axis=1) <= radii_a
        entry_length = np.where(np.isnan(entry_length) & at_goal, length, entry_length)
        at_rest = np.linalg.norm(world.velocity, axis=1) < REST_SPEED
        success |= active & at_goal & at_rest

    ratios, angles, converged = [], [], 0
    for i in range(n):
        r = optimize_trajectory(starts_a[i], vels_a[i], goals_a[i], obstacles[i], solver)
        if not r.converged:
            continue
        converged += 1
        steps_len = np.linalg.norm(np.diff(r.positions, axis=0), axis=1)
        inside = np.linalg.norm(r.positions[1:] - goals_a[i], axis=1) <= radii_a[i]
        ref = float(np.sum(steps_len[: int(np.argmax(inside)) + 1]))
        if success[i] and ref > 1e-3:
            ratios.append(entry_length[i] / ref)
        pred = policy.act(r.positions[:-1], r.velocities[:-1], goals_a[i], obstacles[i])
        u = r.commands[:-1]
        moving = np.linalg.norm(u, axis=1) > 0.02
        cos = np.sum(pred * u, axis=1) / np.maximum(
            np.linalg.norm(pred, axis=1) * np.linalg.norm(u, axis=1), 1e-12
        )
        angles.extend(np.degrees(np.arccos(np.clip(cos[moving], -1.0, 1.0))).tolist())
    return {
        "family": family,
        "episodes": n,
        "success_rate": float(success.mean()),
        "contact_rate": float(contact.mean()),
        "penetrations": penetrations,
        "path_ratio_mean": float(np.mean(ratios)) if ratios else float("nan"),
        "angle_deg_median": float(np.median(angles)) if angles else float("nan"),
        "angle_deg_p95": float(np.percentile(angles, 95)) if angles else float("nan"),
        "optimizer_converged": converged / n,
        "objects": N_OBJECTS,
    }
