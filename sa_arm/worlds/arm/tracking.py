"""Tracking evaluation of the arm world under a scripted pick-and-place operator.

Over random ``obstacles`` and ``open`` scenes, the :class:`~sa_arm.worlds.arm.scripted.
ScriptedOperator` visits every object, grasps the target and places it. Every control tick is
recorded (:attr:`ArmWorld.records`) and summarised:

- end-effector error: physical gripper frame vs. the ruckig-smoothed target, during planar
  motion (REACH / CARRY, no primitive running) -- RMS and maximum;
- height deviation from the hover height during planar motion -- maximum;
- joint-limit violations: ticks with a physical arm joint outside its URDF range;
- joint-velocity-limit violations: ticks with a physical or commanded arm joint speed above its
  URDF velocity limit;
- penetrations: ticks with a penetrating contact between the arm and the table or an obstacle;
- success rate of the scripted pick-and-place.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sa_arm.scene import Scene, sample_scene
from sa_arm.worlds.arm.checks import check_count
from sa_arm.worlds.arm.constants import HOVER_HEIGHT, TABLE_TOP_Z, arm_limits
from sa_arm.worlds.arm.scripted import ScriptedOperator
from sa_arm.worlds.arm.world import ArmWorld
from sa_arm.worlds.base import Outcome

# Columns of ArmWorld.records.
_MOVING, _PHASE, _IK_FAILED, _CONTACTS = 0, 1, 2, 3
_EE = slice(4, 7)
_TARGET = slice(7, 10)
_Q = slice(10, 17)
_QD = slice(17, 24)
_QD_CMD = slice(24, 31)


def run_scripted_episode(world: ArmWorld, scene: Scene) -> tuple[Outcome, np.ndarray, int]:
    """Run one scripted episode; returns the outcome, the tick records and the steps taken."""
    world.record = True
    view = world.reset(scene)
    operator = ScriptedOperator(scene)
    while True:
        a, press = operator.act(view)
        result = world.step(a, press)
        view = result.view
        if result.done:
            return result.outcome, np.array(world.records), world.steps


def episode_metrics(records: np.ndarray) -> dict[str, int | float]:
    """Tracking figures of one episode's tick records (see module docstring): counts (ticks)
    as ints, errors [m] as floats."""
    lim = arm_limits()
    moving = records[:, _MOVING] > 0.5
    err = np.linalg.norm(records[:, _EE] - records[:, _TARGET], axis=1)[moving]
    height = np.abs(records[moving, 6] - (TABLE_TOP_Z + HOVER_HEIGHT))
    q, qd, qd_cmd = records[:, _Q], records[:, _QD], records[:, _QD_CMD]
    return {
        "moving_ticks": int(moving.sum()),
        "ee_sq_error_sum": float(np.sum(err**2)),
        "ee_max_error_m": float(err.max(initial=0.0)),
        "height_max_deviation_m": float(height.max(initial=0.0)),
        "joint_limit_violations": int(np.any((q < lim.lower) | (q > lim.upper), axis=1).sum()),
        "velocity_limit_violations": int(np.any(np.abs(qd) > lim.velocity, axis=1).sum()),
        "command_velocity_limit_violations": int(
            np.any(np.abs(qd_cmd) > lim.velocity * (1 + 1e-9), axis=1).sum()
        ),
        "penetrations": int((records[:, _CONTACTS] > 0).sum()),
        "ik_failed_ticks": int(records[:, _IK_FAILED].sum()),
    }


def tracking_evaluation(
    n_scenes: int = 100,
    seed: int = 0,
    world_options: dict[str, Any] | None = None,
    progress: bool = False,
) -> dict[str, Any]:
    """Scripted pick-and-place over ``n_scenes`` scenes, alternating ``obstacles`` and ``open``.

    Args:
        n_scenes: Scenes to run (scene ``i`` is ``sample_scene(family, seed * 100_003 + i)``,
            family ``obstacles`` for even ``i``, ``open`` for odd).
        seed: Seed of the scene set.
        world_options: Keyword arguments of :class:`ArmWorld` (e.g. ``ee_max_jerk``).
        progress: Show a progress bar on stderr (one step per scene, ~4 s each).

    Returns:
        ``{"scenes", "ee_max_jerk", "success_rate", "outcomes", "ee_rms_error_m",
        "ee_rms_error_worst_scene_m", "ee_max_error_m", "height_max_deviation_m",
        "joint_limit_violations", "velocity_limit_violations",
        "command_velocity_limit_violations", "penetrations", "ik_failed_ticks",
        "mean_episode_time_s", "failures", "flagged"}``; ``failures`` lists
        the scenes that did not succeed, ``flagged`` those with a violation or an IK failure
        tick, with their figures.
    """
    n_scenes = check_count(n_scenes, "n_scenes")
    world = ArmWorld(record=True, **(world_options or {}))
    outcomes: dict[str, int] = {}
    sq = 0.0
    ticks: float = 0  # sums of episode_metrics values (ints at runtime)
    worst_rms = 0.0
    totals: dict[str, float] = dict.fromkeys(
        (
            "joint_limit_violations",
            "velocity_limit_violations",
            "command_velocity_limit_violations",
            "penetrations",
            "ik_failed_ticks",
        ),
        0,
    )
    ee_max = height_max = 0.0
    times = []
    failures = []
    flagged = []
    from tqdm.auto import tqdm

    for i in tqdm(range(n_scenes), desc="arm-tracking", disable=not progress, leave=False):
        family = "obstacles" if i % 2 == 0 else "open"
        scene_seed = seed * 100_003 + i
        scene = sample_scene(family, scene_seed)
        outcome, records, steps = run_scripted_episode(world, scene)
        outcomes[outcome.name.lower()] = outcomes.get(outcome.name.lower(), 0) + 1
        if outcome != Outcome.SUCCESS:
            failures.append({"family": family, "seed": scene_seed, "outcome": outcome.name.lower()})
        m = episode_metrics(records)
        issues = [k for k in totals if m[k]]
        if issues:
            flagged.append(
                {
                    "family": family,
                    "seed": scene_seed,
                    "outcome": outcome.name.lower(),
                    **{k: m[k] for k in issues},
                    "ee_max_error_m": m["ee_max_error_m"],
                }
            )
        sq += m["ee_sq_error_sum"]
        ticks += m["moving_ticks"]
        if m["moving_ticks"]:
            worst_rms = max(worst_rms, float(np.sqrt(m["ee_sq_error_sum"] / m["moving_ticks"])))
        ee_max = max(ee_max, m["ee_max_error_m"])
        height_max = max(height_max, m["height_max_deviation_m"])
        for k in totals:
            totals[k] += m[k]
        times.append(steps * world.dt)
    return {
        "scenes": int(n_scenes),
        "ee_max_jerk": world.ee_max_jerk,
        "success_rate": outcomes.get("success", 0) / max(n_scenes, 1),
        "outcomes": outcomes,
        "ee_rms_error_m": float(np.sqrt(sq / max(ticks, 1))),
        "ee_rms_error_worst_scene_m": worst_rms,
        "ee_max_error_m": ee_max,
        "height_max_deviation_m": height_max,
        **totals,
        "mean_episode_time_s": float(np.mean(times)) if times else 0.0,
        "failures": failures,
        "flagged": flagged,
    }
