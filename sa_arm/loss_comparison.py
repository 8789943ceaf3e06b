"""The two training losses of the learned arbiter, compared on the same episodes.

The paper trains the arbiter on hindsight alpha with an MSE (``loss="alpha"``, Eq. 3 targets).
Because the shared policy is one differentiable graph, the arbiter can instead be trained
through the blend on the action-space loss ``|a_s(alpha) - a_h|^2`` (``loss="action"``,
:mod:`sa_arm.policy.arbitration_train`). This module runs the aggregation recipe of the shipped
arbiters (100 direct-control pretraining episodes, then 4 rounds of 30 shared-control episodes,
``open``, training participants) with ``loss="action"`` for both blends, evaluates the final
round on the held-out evaluation episodes, and pairs it episode by episode with the shipped
alpha-MSE arbiter of the same blend (``learned`` / ``learned-linear``) on the same episodes.

Used by ``sa-arm report`` (section "Training loss"); the aggregation runs are resumable, so a
second report reuses them.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from sa_arm.evaluation import episode_rows, paired_comparison

BLEND_MODES = {"geometric": "learned", "linear": "learned-linear"}
"""Blend of each aggregation run -> the evaluation mode that uses an arbiter of that blend."""
SCENES = "open"
"""Scene family of the comparison (the family of the paper's E1 headline)."""


def action_loss_runs(
    out: Path, rounds: int = 4, seed: int = 0, progress: bool = False, **recipe: Any
) -> dict[str, Path]:
    """Run (or resume) the ``loss="action"`` aggregations; returns blend -> final checkpoint.

    ``recipe``: further :class:`~sa_arm.aggregation.AggregateConfig` fields (default: the shipped
    arbiters' recipe; tests pass smaller ones).
    """
    from sa_arm.aggregation import AggregateConfig, Aggregation

    finals = {}
    for blend in BLEND_MODES:
        run = Aggregation(
            AggregateConfig(
                out=str(out / f"aggregate_{SCENES}_action_{blend}"),
                scenes=SCENES,
                rounds=rounds,
                seed=seed,
                loss="action",
                blend=blend,
                **recipe,
            ),
            progress=progress,
        )
        run.run()
        finals[blend] = run.checkpoint(rounds)
    return finals


def compare_losses(
    alpha_eval: dict[str, Any],
    out: Path,
    episodes: int = 200,
    seed: int = 0,
    rounds: int = 4,
    backend: str = "process",
    workers: int | None = None,
    **recipe: Any,
) -> dict[str, Any]:
    """Evaluate the action-loss arbiters and pair them with ``alpha_eval``.

    Args:
        alpha_eval: An ``sa-arm evaluate`` payload on ``open`` with the modes ``learned`` and
            ``learned-linear`` of the shipped (alpha-MSE) arbiters, same episodes and seed.
        out: Folder of the aggregation runs.
        episodes: Evaluation episodes per mode (as in ``alpha_eval``).
        seed: Run seed (as in ``alpha_eval``).
        rounds: Aggregation rounds (the shipped arbiters: 4).
        backend: ``process``, ``ray`` or ``serial``.
        workers: Worker processes.
        recipe: Aggregation settings other than the shipped recipe (:func:`action_loss_runs`).

    Returns:
        ``{"results": [rows of both losses], "paired": {"<mode>: action - alpha": ...},
        "checkpoints": {...}}``.

    Raises:
        ValueError: ``alpha_eval`` lacks a mode, or was run on other scenes or seeds.
    """
    from sa_arm.study import EvaluateConfig, evaluate

    config = alpha_eval.get("config", {})
    if config.get("scenes") != SCENES or config.get("seed") != seed:
        raise ValueError(
            f"alpha_eval: expected scenes {SCENES!r} and seed {seed}, got "
            f"{config.get('scenes')!r} and {config.get('seed')!r}"
        )
    finals = action_loss_runs(out, rounds, seed, **recipe)
    rows, paired = [], {}
    for blend, mode in BLEND_MODES.items():
        if mode not in alpha_eval["episodes"]:
            raise ValueError(f"alpha_eval: no {mode!r} episodes to pair with")
        action = evaluate(
            EvaluateConfig(
                json="",
                scenes=SCENES,
                modes=mode,
                episodes=episodes,
                seed=seed,
                arbitration=str(finals[blend]),
                backend=backend,
                workers=workers,
            ),
            progress=False,
        )
        alpha_row = next(r for r in alpha_eval["results"] if r["mode"] == mode)
        rows += [
            {**alpha_row, "mode": f"{mode} (alpha MSE)"},
            {**action["results"][0], "mode": f"{mode} (action loss)"},
        ]
        paired[f"{mode}: action - alpha"] = paired_comparison(
            episode_rows(action["episodes"][mode]), episode_rows(alpha_eval["episodes"][mode])
        )
    return {
        "results": rows,
        "paired": paired,
        "checkpoints": {b: str(p) for b, p in finals.items()},
    }


__all__ = ["BLEND_MODES", "action_loss_runs", "compare_losses"]
