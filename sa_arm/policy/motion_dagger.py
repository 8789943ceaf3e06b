"""Aggregation of on-policy states for the motion network (DAgger / DART style).

A network trained only on optimal trajectories drifts off them in closed loop, and a few
millimetres of drift near an obstacle end in a contact stop it has never seen. This module rolls
the current policy out in the planar world with injected command noise (DART, Laskey et al.
2017), picks states it visits (with preference for states near obstacles and contact states),
and asks the optimizer what to do from each: new expert trajectories, written in the expert
dataset layout (:mod:`sa_arm.expert.dataset`) so that :func:`train_motion` can aggregate them.

A state closer to an obstacle than the margin is labelled with the margin relaxed to what the
state still allows (so that the label says "get clear, then go on"); states whose collision is
unavoidable are skipped. Scenes use training seeds (the evaluation seed is refused).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sa_arm.expert.dataset import (
    PER_TRAJECTORY,
    SEED_STRIDE,
    append_row,
    dataset_attrs,
    write_expert_file,
)
from sa_arm.expert.optimizer import SolverConfig, optimize_trajectory
from sa_arm.expert.sampling import BRAKE_ACCEL, sample_goal, sample_start
from sa_arm.geometry import scene_sdf
from sa_arm.parallel import map_jobs
from sa_arm.policy.motion import MotionPolicy
from sa_arm.scene import EVAL_SET_SEED, Scene, sample_scene

CHUNK = 40


@dataclass(frozen=True)
class MotionAggregateConfig:
    """Configuration of :func:`aggregate_motion_states`.

    Attributes:
        checkpoint: Motion checkpoint whose rollouts are relabelled.
        out: Output HDF5 (expert dataset layout).
        scenes: Scene family.
        episodes: Rollouts (one scene, start and goal each) [-].
        states_per_episode: Visited states relabelled per rollout [-].
        steps: Rollout length [steps].
        noise: Standard deviation of the injected command noise [m/s].
        seed: Seed of scenes, starts and noise (not the evaluation seed).
        backend: Parallel backend for the relabelling.
        workers: Worker processes.
        progress: Show a progress bar.
        solver: Optimizer settings.
    """

    checkpoint: str = "assets/checkpoints/motion_obstacles.pt"
    out: str = "data/expert_obstacles_dagger1.h5"
    scenes: str = "obstacles"
    episodes: int = 3000
    states_per_episode: int = 4
    steps: int = 80
    noise: float = 0.05
    seed: int = 2
    backend: str = "process"
    workers: int | None = None
    progress: bool = True
    solver: SolverConfig = dataclasses.field(default_factory=SolverConfig)


def _rollout_states(cfg: MotionAggregateConfig, scenes: list[Scene]) -> list[dict[str, Any]]:
    from sa_arm.worlds.planar import PlanarWorldBatch

    policy = MotionPolicy.from_checkpoint(cfg.checkpoint)
    rng = np.random.default_rng([cfg.seed, 0xDA66])
    n = len(scenes)
    starts, vels, goals, kinds = [], [], [], []
    for scene in scenes:
        p, v = sample_start(rng, scene, cfg.solver.problem)
        g, k = sample_goal(rng, scene)
        starts.append(p)
        vels.append(v)
        goals.append(g)
        kinds.append(k)
    goals_a = np.array(goals)
    obstacles = np.stack([s.obstacle_array() for s in scenes])
    world = PlanarWorldBatch(scenes)
    world.reset()
    world.position = np.array(starts)
    world.velocity = np.array(vels)
    pos = np.empty((cfg.steps, n, 2))
    vel = np.empty((cfg.steps, n, 2))
    for t in range(cfg.steps):
        pos[t], vel[t] = world.position, world.velocity
        a = policy.act(world.position, world.velocity, goals_a, obstacles)
        a = a + cfg.noise * rng.standard_normal(a.shape)
        world.step(a, np.zeros(n, dtype=bool))
    out = []
    for i in range(n):
        d = scene_sdf(pos[:, i], obstacles[i])
        weight = 1.0 / (np.minimum(d, 0.2) + 0.01)
        weight[np.linalg.norm(pos[:, i] - goals_a[i], axis=1) < 0.01] = 0.0
        if weight.sum() <= 0:
            continue
        picks = rng.choice(cfg.steps, size=cfg.states_per_episode, p=weight / weight.sum())
        for t in picks:
            out.append(
                {
                    "scene": i,
                    "p": pos[t, i].copy(),
                    "v": vel[t, i].copy(),
                    "goal": goals_a[i],
                    "kind": kinds[i],
                }
            )
    return out


@dataclass(frozen=True)
class _Job:
    problems: list[dict[str, Any]]
    scenes: dict[int, str]
    solver: SolverConfig


def _relabel(job: _Job) -> dict[str, list[Any]]:
    rows: dict[str, list[Any]] = {k: [] for k in PER_TRAJECTORY}
    margin = job.solver.problem.margin
    for prob in job.problems:
        scene = Scene.from_json(job.scenes[prob["scene"]])
        obstacles = scene.obstacle_array()
        p, v = prob["p"], prob["v"]
        speed = float(np.linalg.norm(v))
        room = float(scene_sdf(p, obstacles))
        if speed > 0.0:
            room -= speed**2 / (2 * BRAKE_ACCEL) + 0.001
        if room < 0.0:
            continue  # contact can no longer be avoided from here
        solver = job.solver
        if room < margin:
            solver = dataclasses.replace(
                solver, problem=dataclasses.replace(solver.problem, margin=room)
            )
        r = optimize_trajectory(p, v, prob["goal"], obstacles, solver)
        append_row(rows, r, p, v, prob["goal"], prob["kind"], prob["scene"], obstacles)
    return rows


def _check_counts(cfg: MotionAggregateConfig) -> None:
    """Refuse counts below 1 and a noise SD that is not finite and >= 0, naming the field."""
    for name in ("episodes", "states_per_episode", "steps"):
        v = getattr(cfg, name)
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise ValueError(f"{name}: expected a whole number >= 1, got {v!r}")
    if not (np.isfinite(cfg.noise) and cfg.noise >= 0):
        raise ValueError(f"noise: expected a finite SD >= 0 [m/s], got {cfg.noise!r}")


def aggregate_motion_states(cfg: MotionAggregateConfig) -> dict[str, Any]:
    """Roll out ``cfg.checkpoint``, relabel visited states with the optimizer, write ``cfg.out``.

    Raises:
        ValueError: the evaluation-set seed, a count below 1 or a noise SD that is not finite
            and >= 0 (before any rollout), or no visited state that could be relabelled
            (nothing written).

    Returns:
        Summary: ``path``, ``trajectories``, ``converged_fraction``.
    """
    if cfg.seed == EVAL_SET_SEED:
        raise ValueError(f"seed {cfg.seed} is the evaluation-set seed; use another")
    _check_counts(cfg)
    scenes = [sample_scene(cfg.scenes, cfg.seed * SEED_STRIDE + i) for i in range(cfg.episodes)]
    problems = _rollout_states(cfg, scenes)
    scene_json = {i: s.to_json() for i, s in enumerate(scenes)}
    jobs = []
    for a in range(0, len(problems), CHUNK):
        chunk = problems[a : a + CHUNK]
        used = {p["scene"] for p in chunk}
        jobs.append(_Job(chunk, {i: scene_json[i] for i in used}, cfg.solver))
    cols: dict[str, list[Any]] = {k: [] for k in PER_TRAJECTORY}
    for rows in map_jobs(_relabel, jobs, cfg.backend, cfg.workers, "relabel", cfg.progress):
        for k in PER_TRAJECTORY:
            cols[k].extend(rows[k])
    if not cols["goals"]:
        raise ValueError(
            f"none of the {len(problems)} visited states of {cfg.episodes} rollouts could be "
            f"relabelled (each rests at its goal or can no longer avoid contact); {cfg.out} is "
            "not written"
        )
    arrays = {k: np.asarray(cols[k], dtype=dt) for k, dt in PER_TRAJECTORY.items()}
    attrs = dataset_attrs(
        cfg.scenes,
        cfg.seed,
        cfg.solver,
        arrays,
        len(arrays["goals"]),
        aggregated_from=str(cfg.checkpoint),
    )
    write_expert_file(Path(cfg.out), arrays, [scene_json[i] for i in range(len(scenes))], attrs)
    return {
        "path": cfg.out,
        "trajectories": len(arrays["goals"]),
        "converged_fraction": float(arrays["converged"].mean()),
    }
