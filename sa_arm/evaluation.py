"""Metrics of evaluated episodes: success, completion time with a 95 % CI, path length,
disagreement angle and mean alpha; JSON summaries and markdown tables.

Definitions (per mode, over its episodes):

- ``success_rate``: fraction of episodes that ended in :attr:`Outcome.SUCCESS`.
- ``completion_time_mean`` [s]: mean time from start to the end of the place phase over the
  *successful* episodes; ``completion_time_ci95`` is the half-width of its Student-t 95 %
  confidence interval (NaN for fewer than two successes, 0 when their times are all equal).
  (Failures are counted by the success rate, not folded into the time.)
- ``completion_time_median``, ``completion_time_p90`` [s]: median and 90th percentile of the
  same times, the percentile interpolated linearly between order statistics (numpy's default:
  rank ``0.9 (n - 1)`` from 0); NaN without a success.
- ``path_length_mean`` [m]: mean distance travelled by the gripper (successful episodes).
- ``disagreement_deg_mean`` [deg]: mean over episodes of the mean angle between ``a_u`` and
  ``a_s`` over the steps where both are non-zero (an episode without such a step has NaN and
  is left out).
- ``alpha_mean``: mean over episodes of the mean arbitration value.
- ``goal_error_reach``: intent accuracy *under this mode's own assistance*: mean over episodes
  of the fraction of reach steps in which the predicted goal ``g*`` that the robot assisted
  toward was not the hidden target (NaN for modes without an intent model, and for oracle
  modes that assist toward the true goal). Direct-control accuracy (``sa-arm
  evaluate-intent``) does not see the feedback loop in which assistance moves the gripper
  toward ``g*`` and the model reads that motion back.
- ``stalled_episodes``: failed episodes whose gripper had stayed within
  :data:`~sa_arm.constants.STILL_RADIUS` of one point for at least :data:`STALL_TIME` at the end
  (``still_time_at_end``): stuck, as opposed to slow or wrong.
- ``override_time_mean`` [s]: mean time per episode in which the person had taken authority
  back from a stalled assistance (modes ``NAME+override``; NaN for the others).
- ``rescued_episodes``: episodes in which the motion policy's deadlock rescue drove a_r
  (:mod:`sa_arm.policy.motion_rescue`; 0 for modes without pi_r).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from scipy import stats

from sa_arm.atomic import write_text
from sa_arm.policy.override import SUFFIX as OVERRIDE_SUFFIX
from sa_arm.signed_rank import signed_rank_p

RESULT_FIELDS = (
    "world",
    "scenes",
    "mode",
    "episodes",
    "success_rate",
    "completion_time_mean",
    "completion_time_ci95",
    "path_length_mean",
    "disagreement_deg_mean",
    "alpha_mean",
)


STALL_TIME = 5.0
"""Still time at the end of a failed episode from which it counts as a stall [s] (a sixth of the
30 s time limit; the stalls measured on ``obstacles`` were still for 18-30 s)."""


def mean_ci95(values: Sequence[float] | np.ndarray) -> tuple[float, float]:
    """Mean and half-width of the Student-t 95 % confidence interval (nan for no data)."""
    x = np.asarray(values, dtype=float)
    if x.size == 0:
        return math.nan, math.nan
    if x.size == 1:
        return float(x[0]), math.nan
    half = stats.t.ppf(0.975, x.size - 1) * x.std(ddof=1) / math.sqrt(x.size)
    return float(x.mean()), float(half)


def summarize(
    attrs: Sequence[dict[str, Any]], world: str, scenes: str, mode: str
) -> dict[str, Any]:
    """One results row of the ``sa-arm evaluate`` JSON contract from episode attributes.

    Beyond the contract's fields: ``primitive_time_mean``, the time of the grasp and place
    primitives [s] (the arm's vertical descents and lifts; the planar world's grasp and release
    holds), and ``completion_time_excl_primitives_mean``, completion time without them [s],
    both over successful episodes."""
    success = np.array([bool(a["success"]) for a in attrs])
    ok = [a for a, s in zip(attrs, success) if s]
    ct_mean, ct_ci = mean_ci95([a["completion_time"] for a in ok])
    outcomes: dict[str, int] = {}
    for a in attrs:
        outcomes[a["outcome"]] = outcomes.get(a["outcome"], 0) + 1
    return {
        "world": world,
        "scenes": scenes,
        "mode": mode,
        "episodes": len(attrs),
        "success_rate": float(success.mean()) if len(attrs) else math.nan,
        "completion_time_mean": ct_mean,
        "completion_time_ci95": ct_ci,
        "completion_time_median": float(np.median([a["completion_time"] for a in ok]))
        if ok
        else math.nan,
        "completion_time_p90": float(np.percentile([a["completion_time"] for a in ok], 90))
        if ok
        else math.nan,
        "completion_time_excl_primitives_mean": _nanmean(
            [a.get("completion_time_planar", math.nan) for a in ok]
        ),
        "primitive_time_mean": _nanmean([a.get("primitive_time", math.nan) for a in ok]),
        "path_length_mean": float(np.mean([a["path_length"] for a in ok])) if ok else math.nan,
        "disagreement_deg_mean": _nanmean([a["disagreement_deg_mean"] for a in attrs]),
        "alpha_mean": float(np.mean([a["alpha_mean"] for a in attrs])),
        "goal_error_reach": _nanmean([a.get("goal_error_reach", math.nan) for a in attrs]),
        "outcomes": outcomes,
        "fallback_episodes": int(sum(bool(a.get("fallback")) for a in attrs)),
        "override_time_mean": _nanmean([a.get("override_time", math.nan) for a in attrs]),
        "rescued_episodes": int(sum(a.get("rescue_time", 0.0) > 0.0 for a in attrs)),
        "stalled_episodes": int(
            sum(not a["success"] and a.get("still_time_at_end", 0.0) >= STALL_TIME for a in attrs)
        ),
    }


def _nanmean(values: Sequence[float]) -> float:
    """Mean over the finite values (NaN if there are none)."""
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    return float(x.mean()) if x.size else math.nan


def episode_rows(columns: dict[str, list[Any]]) -> list[dict[str, Any]]:
    """Column-wise per-episode attributes (the ``episodes`` of an evaluation) -> one dict each."""
    return [
        dict(zip(columns, values, strict=True)) for values in zip(*columns.values(), strict=True)
    ]


def paired_comparison(a: Sequence[dict[str, Any]], b: Sequence[dict[str, Any]]) -> dict[str, float]:
    """Paired differences ``a - b`` of completion time [s] and of disagreement angle [deg].

    Episodes are paired by their ``index`` attribute (same scene, participant and seed).
    Completion time is paired on the episodes both modes completed: the mean difference, its
    95 % CI half-width, the number of pairs and the Wilcoxon signed-rank p-value
    (``difference_mean``, ``difference_ci95``, ``pairs``, ``wilcoxon_p``). The episode-mean
    disagreement angle between ``a_u`` and ``a_s`` is paired on every episode where both are
    defined, successful or not, as ``disagreement_`` + the same four names.
    """
    time = paired_field(a, b, "completion_time", successful_only=True)
    angle = paired_field(a, b, "disagreement_deg_mean", successful_only=False)
    return {**time, **{f"disagreement_{k}": v for k, v in angle.items()}}


def paired_comparisons(per_mode: Mapping[str, Sequence[dict[str, Any]]]) -> dict[str, Any]:
    """The evaluation's paired comparisons (:func:`paired_comparison`).

    Each learned mode against each mode that is not learned (``"LM-vs-MODE"``), and each
    ``NAME+override`` against ``NAME`` when both ran, in the order of ``per_mode``.
    """
    modes = list(per_mode)
    paired = {}
    for lm in (m for m in modes if m.startswith("learned")):
        for mode in modes:
            if not mode.startswith("learned"):
                paired[f"{lm}-vs-{mode}"] = paired_comparison(per_mode[lm], per_mode[mode])
    for mode in modes:  # each NAME+override against NAME, when both ran
        inner = mode.removesuffix(OVERRIDE_SUFFIX)
        if inner != mode and inner in per_mode:
            paired[f"{mode}-vs-{inner}"] = paired_comparison(per_mode[mode], per_mode[inner])
    return paired


RANK_DECIMALS = 9
"""Decimals the paired differences are rounded to before ranking (:func:`paired_field`)."""


def paired_field(
    a: Sequence[dict[str, Any]], b: Sequence[dict[str, Any]], field: str, successful_only: bool
) -> dict[str, float]:
    """Mean, 95 % CI, pairs and Wilcoxon p of ``a[field] - b[field]`` over finite pairs.

    ``wilcoxon_p`` is Wilcoxon's two-sided signed-rank test, exact, with zero differences
    dropped and ties at mid-ranks (:func:`sa_arm.signed_rank.signed_rank_p`); NaN for fewer
    than two pairs or no non-zero difference (``pairs`` counts the zeros). It ranks the
    differences rounded to :data:`RANK_DECIMALS` decimals: times are whole steps (or ticks),
    and ``length * DT`` leaves differences equal in steps unequal in the last bits, which would
    break their tie."""

    def values(episodes: Sequence[dict[str, Any]]) -> dict[Any, float]:
        return {
            x["index"]: float(x[field])
            for x in episodes
            if (x["success"] or not successful_only)
            and x.get(field) is not None
            and math.isfinite(x[field])
        }

    va, vb = values(a), values(b)
    common = sorted(set(va) & set(vb))
    d = np.array([va[i] - vb[i] for i in common])
    mean, ci = mean_ci95(d)
    r = np.round(d, RANK_DECIMALS)
    p = signed_rank_p(r) if r.size > 1 else math.nan
    return {"pairs": int(d.size), "difference_mean": mean, "difference_ci95": ci, "wilcoxon_p": p}


def json_ready(x: Any) -> Any:
    """``x`` with every NaN or inf float (in nested dicts, lists and tuples) as None: strict
    JSON, as any reader accepts."""
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: json_ready(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [json_ready(v) for v in x]
    return x


def write_json(path: str | os.PathLike[str], payload: dict[str, Any]) -> None:
    """Write JSON atomically (NaN and inf become null, so any JSON reader accepts it)."""
    write_text(path, json.dumps(json_ready(payload), indent=2))


def fmt(x: float | None, spec: str, scale: float = 1.0, suffix: str = "") -> str:
    """``format(scale * x, spec) + suffix``, or ``-`` for a missing value.

    Missing is NaN or inf in memory and ``null`` in a JSON file read back (:func:`write_json`
    writes non-finite numbers as ``null``), e.g. the completion time of a mode with no success.
    """
    if x is None or not math.isfinite(x):
        return "-"
    return format(scale * x, spec) + suffix


def _percent(x: float | None) -> str:
    return fmt(x, ".1f", 100.0, " %")


def markdown_table(rows: Sequence[dict[str, Any]]) -> str:
    """A markdown table of results rows."""
    head = (
        "| world | scenes | mode | episodes | success | time [s] (95% CI) | path [m] | "
        "disagreement [deg] | alpha | g* wrong in reach | stalls | rescued |"
    )
    lines = [head, "|" + "---|" * 12]
    for r in rows:
        ci = r["completion_time_ci95"]
        ci_s = f" ± {ci:.2f}" if ci is not None and math.isfinite(ci) else ""
        lines.append(
            f"| {r['world']} | {r['scenes']} | {r['mode']} | {r['episodes']} | "
            f"{_percent(r['success_rate'])} | {fmt(r['completion_time_mean'], '.2f')}{ci_s} | "
            f"{fmt(r['path_length_mean'], '.3f')} | {fmt(r['disagreement_deg_mean'], '.1f')} | "
            f"{fmt(r['alpha_mean'], '.2f')} | {_percent(r.get('goal_error_reach'))} | "
            f"{r.get('stalled_episodes', '')} | {r.get('rescued_episodes', '')} |"
        )
    return "\n".join(lines) + "\n"
