"""Episodes on the Baxter arm: the same operators, modes and records as the planar rollouts.

The decision loop (operator -> assistance -> ``a_s``) runs at the planar decision rate ``DT``
on the arm world's planar view; the arm world runs its control ticks (ruckig -> mink ->
physics) in between. The adapters are the world's: its planar view through the rigid
planar-to-table transform, and, for the assistance networks only, the obstacles grown by the
gripper's footprint (:meth:`~sa_arm.worlds.arm.world.ArmWorld.assistance_view`; the person
sees the real ones). No network is retrained or sees anything else arm-specific. Episodes run
one at a time (MuJoCo is stepped per episode); chunks of them run in parallel on the backends.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sa_arm.errors import SceneError
from sa_arm.modes import build_mode
from sa_arm.rollout import (
    EpisodeResult,
    RolloutJob,
    _checked_operator_output,
    _Recorder,
    _safe,
    build_operators,
)
from sa_arm.scene import Scene
from sa_arm.worlds.base import Outcome, PlanarView

ARM_FIELDS = ("joint_q", "joint_qd", "ee_position", "ik_failed")


class _OneRow:
    """The batch-shaped state the recorder reads, for a single arm episode."""

    def __init__(self, scene: Scene) -> None:
        self.target = np.array([scene.target])
        self.done = np.zeros(1, dtype=bool)
        self.contact = np.zeros(1, dtype=bool)
        # the recorder's planar primitive count; the arm's primitive time is the world's own
        # tick count (primitive_time below), which replaces it in the attributes
        self.held_by_primitive = np.zeros(1, dtype=bool)
        self.position = scene.start[None, :].copy()
        self.outcome = np.zeros(1, dtype=np.int64)


def run_arm_episode(job: RolloutJob, k: int) -> EpisodeResult:
    """Run episode ``k`` of ``job`` on the arm."""
    from sa_arm.worlds.arm.world import ArmWorld

    spec = job.episodes[k]
    scene = Scene.from_json(spec.scene_json)
    world = ArmWorld(max_steps=job.max_steps, record=True, **job.world_options)
    try:
        view = world.reset(scene)
    except SceneError as exc:  # name the episode: the scene set's order is the episodes'
        seed = "" if scene.seed is None else f", sampled with seed {scene.seed}"
        raise SceneError(
            f"episode {spec.index} ({scene.family} scene{seed}) on the arm: {exc}"
        ) from None
    operators = build_operators([spec], [scene], job.operator)
    assist = build_mode(job.mode, job.mode_config)
    batch_view = PlanarView.stack([view])
    row = _OneRow(scene)
    networks_view = PlanarView.stack([world.assistance_view(view)])
    assist.reset(networks_view, targets=row.target.copy())
    rec = _Recorder(1, job.max_steps, job.record)
    logged = np.zeros(1, dtype=bool)  # the fallback of this episode was logged
    arm: dict[str, list[Any]] = {f: [] for f in ARM_FIELDS}
    primitive_time = 0.0
    ik_failures = 0
    clipped = 0
    edge_clamps = 0
    speed_limited = 0
    info: dict[str, Any] = {}
    while not row.done[0]:
        a_u, press = operators.act(batch_view)
        a_u = _checked_operator_output(a_u, press, 1)
        out = _safe(assist.step(networks_view, a_u), a_u, logged, rec.t)
        if out.grasp is not None:
            press = press | out.grasp
        rec.record(batch_view, row, a_u, out, press)
        if job.record:  # the arm's state at the start of the step, like every other field
            q, qd = world.joint_state()
            arm["joint_q"].append(q)
            arm["joint_qd"].append(qd)
            arm["ee_position"].append(world.ee_position())
        result = world.step(out.a_s[0], bool(press[0]))
        info = result.info
        if job.record:
            arm["ik_failed"].append(bool(info.get("ik_failed", False)))
        primitive_time += float(info.get("primitive_time", 0.0))
        ik_failures += bool(info.get("ik_failed", False))
        clipped += bool(info.get("clipped", False))
        edge_clamps += bool(info.get("edge_stop", False))
        speed_limited += bool(info.get("speed_limited", False))
        row.done[0] = result.done
        row.outcome[0] = int(result.outcome)
        row.contact[0] = bool(info.get("arm_contacts", 0))
        row.position = result.view.position[None, :]
        batch_view = PlanarView.stack([result.view])
        networks_view = PlanarView.stack([world.assistance_view(result.view)])
        rec.after_step(row)
    single = RolloutJob(
        job.world, job.mode, (spec,), job.operator, job.mode_config, job.max_steps, job.record
    )
    res = rec.results(single, [scene], operators, row.outcome)[0]
    if job.record:
        for f in ("joint_q", "joint_qd", "ee_position"):
            res.steps[f] = np.array(arm[f], dtype=float)
        res.steps["ik_failed"] = np.array(arm["ik_failed"], dtype=bool)
    from sa_arm.worlds.arm.tracking import episode_metrics

    metrics = episode_metrics(np.array(world.records)) if world.records else {}
    moving = metrics.get("moving_ticks", 0)
    res.attrs.update(
        {
            "tracking_rms_m": float(np.sqrt(metrics["ee_sq_error_sum"] / moving))
            if moving
            else 0.0,
            "tracking_max_m": metrics.get("ee_max_error_m", 0.0),
            "height_max_deviation_m": metrics.get("height_max_deviation_m", 0.0),
            "joint_limit_violations": metrics.get("joint_limit_violations", 0),
            "velocity_limit_violations": metrics.get("velocity_limit_violations", 0),
            "penetration_ticks": metrics.get("penetrations", 0),
            "ee_sq_error_sum": metrics.get("ee_sq_error_sum", 0.0),
            "moving_ticks": moving,
            "primitive_time": primitive_time,
            "ik_failure_steps": ik_failures,
            "clipped_steps": clipped,
            "edge_clamp_steps": edge_clamps,
            "speed_limited_steps": speed_limited,
            "completion_time_planar": res.attrs["completion_time"] - primitive_time,
        }
    )
    if row.outcome[0] == int(Outcome.FAULT):
        res.attrs["fault"] = str(info.get("fault", ""))
    return res


def run_arm(job: RolloutJob) -> list[EpisodeResult]:
    """Run every episode of a chunk on the arm, one after another."""
    return [run_arm_episode(job, k) for k in range(len(job.episodes))]
