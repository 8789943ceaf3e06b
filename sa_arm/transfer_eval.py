"""``sa-arm transfer``: the same modes on identical episodes in the planar world and on the arm.

For each mode the planar and arm rows (the ``evaluate`` fields) are computed on the same
scenes, participants and seeds, with the networks trained in 2-D used unchanged on the arm.
The adapters are the arm world's (:mod:`sa_arm.arm_rollout`): the rigid planar-to-table map,
and, for the networks only, obstacles grown by the gripper's footprint (without it, assisted
success on ``obstacles`` falls from 97-99 % planar to 75-79 % on the arm; with it, see the
arm world's README).

- ``success_ratio``: arm success rate / planar success rate.
- ``completion_time_ratio``: arm / planar mean completion time *without* the grasp and place
  phases, over the episodes both worlds completed (paired). The vertical primitives of the arm
  (descend, close, lift) take much longer than the planar world's grasp phase and are traded
  control on the vertical axis; their time is reported on its own (``primitive_time_mean``).
- arm tracking: RMS end-effector error to the smoothed target while moving, the largest error
  and height deviation, and counts of joint-limit, joint-velocity-limit and penetration ticks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sa_arm import __version__
from sa_arm.atomic import write_text
from sa_arm.evaluation import fmt, mean_ci95, summarize, write_json
from sa_arm.modes import parse_modes, preflight_modes
from sa_arm.operators.population import participants
from sa_arm.parallel import imap_jobs
from sa_arm.rollout import OperatorSpec, make_jobs, run_job
from sa_arm.scene import check_family, evaluation_scenes
from sa_arm.scene_preflight import preflight_scenes
from sa_arm.study import arm_options, episode_specs, mode_config


@dataclass(frozen=True)
class TransferConfig:
    """``sa-arm transfer``: planar against arm on identical episodes.

    Attributes:
        json: Output path.
        markdown: Where the markdown table also goes: ``""`` (the default) beside ``json``
            with the suffix ``.md``; ``None``: nowhere.
        scenes: Scene family (its shipped evaluation set, mapped onto the table).
        modes: Comma-separated modes.
        episodes: Episodes per mode and world.
        seed: Run seed.
        participants: Participant split.
        operator: ``module:factory`` of your own operator model.
        corruption: ``laggy:P`` or ``noisy:EPS`` applied to every operator, in both worlds.
        backend: ``process``, ``ray`` or ``serial``.
        workers: Worker processes.
        rescue: The motion policy's deadlock rescue (:mod:`sa_arm.policy.motion_rescue`), in
            both worlds; ``--no-rescue`` runs the network alone.
        arm_jerk: Jerk limit of the arm's smoothed end-effector target [m/s^3] (default: the
            arm's ``EE_MAX_JERK``); how fast the arm takes up a change of the command.
        arm_grown_obstacles: The arm's assistance networks see the obstacles grown by the
            gripper's footprint; ``--no-arm-grown-obstacles`` shows them the real ones.
        scene_set: A JSON scene set of the ``--scenes`` family to run on instead of the shipped
            evaluation set (see ``sa-arm evaluate --scene-set``).
        intent: Intent checkpoint override (both worlds).
        motion: Motion checkpoint override (both worlds).
        arbitration: Arbitration checkpoint override of the learned modes (both worlds).
    """

    json: str = "results/transfer.json"
    markdown: str | None = ""
    scenes: str = "open"
    modes: str = "direct,linear-aggressive,learned,learned-linear"
    episodes: int = 40
    seed: int = 0
    participants: str = "heldout"
    operator: str | None = None
    corruption: str | None = None
    backend: str = "process"
    workers: int | None = None
    rescue: bool = True
    arm_jerk: float | None = None
    arm_grown_obstacles: bool = True
    scene_set: str | None = None
    intent: str | None = None
    motion: str | None = None
    arbitration: str | None = None


def _time_excl_primitives(attrs: list[dict[str, Any]]) -> dict[int, float]:
    return {a["index"]: a["completion_time_planar"] for a in attrs if a["success"]}


def paired_advantage(
    attrs: dict[tuple[str, str], list[dict[str, Any]]], modes: list[str]
) -> dict[str, dict[str, dict[str, float]]]:
    """Direct control's time minus each mode's, episode by episode [s], in each world.

    Over the episodes that both direct control and the mode completed (time without the
    primitives): ``{mode: {world: {"mean", "ci95", "n"}}}``, the mean difference and the
    half-width of its Student-t 95 % interval. Positive: the mode is faster. A sign is only
    read from a mean whose interval excludes 0.
    """
    if "direct" not in modes:
        return {}
    out: dict[str, dict[str, dict[str, float]]] = {}
    for mode in modes:
        if mode == "direct":
            continue
        out[mode] = {}
        for world in ("planar", "arm"):
            d = _time_excl_primitives(attrs[("direct", world)])
            m = _time_excl_primitives(attrs[(mode, world)])
            common = sorted(set(d) & set(m))
            mean, ci = mean_ci95([d[i] - m[i] for i in common])
            out[mode][world] = {"mean": mean, "ci95": ci, "n": len(common)}
    return out


def arm_tracking(attrs: list[dict[str, Any]]) -> dict[str, Any]:
    """Tracking and limit figures of arm episodes (``edge_clamp_steps``: decision steps in
    which the moving smoothed target was clamped at the table-rectangle edge, a one-tick stop
    of the velocity it still had there; ``TickReport.edge_stop``: a target restarted outside
    the rectangle after an IK failure is not counted; ``speed_limited_steps``: decision steps
    in which the commanded velocity was slowed to what the joints can follow,
    :mod:`sa_arm.worlds.arm.speed_limit`)."""
    moving = sum(a.get("moving_ticks", 0) for a in attrs)
    sq = sum(a.get("ee_sq_error_sum", 0.0) for a in attrs)
    return {
        "tracking_rms_m": math.sqrt(sq / moving) if moving else math.nan,
        "tracking_max_m": max((a.get("tracking_max_m", 0.0) for a in attrs), default=math.nan),
        "height_max_deviation_m": max(
            (a.get("height_max_deviation_m", 0.0) for a in attrs), default=math.nan
        ),
        "joint_limit_violations": int(sum(a.get("joint_limit_violations", 0) for a in attrs)),
        "velocity_limit_violations": int(sum(a.get("velocity_limit_violations", 0) for a in attrs)),
        "penetration_ticks": int(sum(a.get("penetration_ticks", 0) for a in attrs)),
        "ik_failure_steps": int(sum(a.get("ik_failure_steps", 0) for a in attrs)),
        "edge_clamp_steps": int(sum(a.get("edge_clamp_steps", 0) for a in attrs)),
        "speed_limited_steps": int(sum(a.get("speed_limited_steps", 0) for a in attrs)),
    }


def transfer_row(
    mode: str, planar: list[dict[str, Any]], arm: list[dict[str, Any]], scenes: str
) -> dict[str, Any]:
    p_row = summarize(planar, "planar", scenes, mode)
    a_row = summarize(arm, "arm", scenes, mode)
    a_row.update(arm_tracking(arm))
    tp, ta = _time_excl_primitives(planar), _time_excl_primitives(arm)
    common = sorted(set(tp) & set(ta))
    ratios = [ta[i] / tp[i] for i in common if tp[i] > 0]
    ratio_mean, ratio_ci = mean_ci95(ratios)
    p_time = np.mean([tp[i] for i in common]) if common else math.nan
    a_time = np.mean([ta[i] for i in common]) if common else math.nan
    return {
        "mode": mode,
        "planar": p_row,
        "arm": a_row,
        "success_ratio": a_row["success_rate"] / p_row["success_rate"]
        if p_row["success_rate"]
        else math.nan,
        "completion_time_ratio": float(a_time / p_time) if common else math.nan,
        "completion_time_ratio_paired_mean": ratio_mean,
        "completion_time_ratio_paired_ci95": ratio_ci,
        "paired_episodes": len(common),
    }


def transfer(cfg: TransferConfig, progress: bool = True) -> dict[str, Any]:
    """Run every mode on the same episodes in the planar world and on the arm; returns the
    payload it writes to ``cfg.json`` (``results``: one row per mode with its ``planar`` and
    ``arm`` summaries and the arm / planar ratios; ``advantage_over_direct_s`` [s],
    ``advantage_over_direct_paired``, ``config``), and the markdown table to
    :func:`markdown_path` unless that is None.
    """
    check_family(cfg.scenes)
    modes = parse_modes(cfg.modes)
    participants(cfg.participants)
    options = arm_options(cfg.arm_jerk, cfg.arm_grown_obstacles)
    scenes = evaluation_scenes(cfg.scenes, cfg.scene_set)
    if cfg.scene_set is not None:  # the shipped sets pass (tests/test_scene_preflight.py)
        preflight_scenes(scenes, ("planar", "arm"), cfg.scene_set)
    preflight_modes(modes, mode_config(cfg), cfg.participants)
    specs = episode_specs(scenes, cfg.episodes, cfg.seed, cfg.participants)
    # Every mode and world in one pool: one worker start-up, and no idle worker at the end of
    # each mode's arm episodes (jobs are pure, so the results do not depend on the grouping).
    groups = [(mode, world) for mode in modes for world in ("planar", "arm")]
    jobs = [
        job
        for mode, world in groups
        for job in make_jobs(
            world,
            mode,
            specs,
            OperatorSpec(cfg.operator, cfg.corruption),
            mode_config(cfg),
            record=False,
            world_options=options if world == "arm" else None,
        )
    ]
    attrs: dict[tuple[str, str], list[dict[str, Any]]] = {g: [] for g in groups}
    results = imap_jobs(run_job, jobs, cfg.backend, cfg.workers, "transfer (jobs)", progress)
    for job, episodes in zip(jobs, results):
        attrs[(job.mode, job.world)] += [r.attrs for r in episodes]
    rows = [
        transfer_row(mode, attrs[(mode, "planar")], attrs[(mode, "arm")], cfg.scenes)
        for mode in modes
    ]
    advantage = {}
    if "direct" in modes:
        d = next(r for r in rows if r["mode"] == "direct")
        for r in rows:
            if r["mode"] != "direct":
                advantage[r["mode"]] = {
                    w: d[w]["completion_time_excl_primitives_mean"]
                    - r[w]["completion_time_excl_primitives_mean"]
                    for w in ("planar", "arm")
                }
    paired = paired_advantage(attrs, modes)
    payload = {
        "results": rows,
        "advantage_over_direct_s": advantage,
        "advantage_over_direct_paired": paired,
        "config": {**cfg.__dict__, "modes": modes, "sa_arm_version": __version__},
    }
    write_json(cfg.json, payload)
    md = markdown_path(cfg)
    if md:
        write_text(md, markdown(rows) + advantage_markdown(paired))
    return payload


def markdown_path(cfg: TransferConfig) -> str | None:
    """Where ``cfg``'s markdown table goes: ``cfg.markdown``, or beside ``cfg.json`` (``.md``)
    when it is ``""``; None for nowhere."""
    if cfg.markdown is None:
        return None
    return cfg.markdown or str(Path(cfg.json).with_suffix(".md"))


def advantage_markdown(paired: dict[str, dict[str, dict[str, float]]]) -> str:
    """The paired advantage over direct control (:func:`paired_advantage`) as a table."""
    if not paired:
        return ""
    lines = [
        "",
        "Direct time - mode time on the same episodes [s] (95 % CI; > 0: faster than direct):",
        "",
        "| mode | planar | arm | episodes planar / arm |",
        "|---|---|---|---|",
    ]
    for mode, w in paired.items():
        p, a = w["planar"], w["arm"]
        lines.append(
            f"| {mode} | {fmt(p['mean'], '+.3f')} ± {fmt(p['ci95'], '.3f')} | "
            f"{fmt(a['mean'], '+.3f')} ± {fmt(a['ci95'], '.3f')} | {p['n']} / {a['n']} |"
        )
    return "\n".join(lines) + "\n"


def markdown(rows: list[dict[str, Any]]) -> str:
    """The transfer table: success, time without the primitives [s] and their ratios, alpha,
    disagreement [deg] and the arm's tracking [mm] (see :data:`TIME_FOOTNOTE`)."""
    head = (
        "| mode | planar success | arm success | ratio | planar time* [s] | arm time* [s] | "
        "time ratio | arm primitives [s] | alpha planar / arm | disagreement planar / arm [deg] | "
        "tracking RMS [mm] | limit violations |"
    )
    lines = [head, "|" + "---|" * 12]
    for r in rows:
        p, a = r["planar"], r["arm"]
        lines.append(
            f"| {r['mode']} | {fmt(p['success_rate'], '.1f', 100, ' %')} | "
            f"{fmt(a['success_rate'], '.1f', 100, ' %')} | {fmt(r['success_ratio'], '.3f')} | "
            f"{fmt(p['completion_time_excl_primitives_mean'], '.2f')} | "
            f"{fmt(a['completion_time_excl_primitives_mean'], '.2f')} | "
            f"{fmt(r['completion_time_ratio'], '.3f')} | {fmt(a['primitive_time_mean'], '.2f')} | "
            f"{fmt(p['alpha_mean'], '.2f')} / {fmt(a['alpha_mean'], '.2f')} | "
            f"{fmt(p['disagreement_deg_mean'], '.1f')} / "
            f"{fmt(a['disagreement_deg_mean'], '.1f')} | "
            f"{fmt(a['tracking_rms_m'], '.2f', 1000)} | "
            f"{a['joint_limit_violations'] + a['velocity_limit_violations']} |"
        )
    return "\n".join(lines) + TIME_FOOTNOTE


TIME_FOOTNOTE = (
    "\n\n*time without the grasp and place phases, mean over each world's own successes; the "
    "time ratio is arm / planar of the means over the episodes both worlds completed "
    "(``paired_episodes``), so it differs from the ratio of the two columns when their "
    "successes differ.\n"
)
"""Footnote of :func:`markdown`: what its time columns and time ratio average over."""
