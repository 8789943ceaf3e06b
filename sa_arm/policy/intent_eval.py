"""``evaluate-intent``: goal prediction of the intent networks and the baselines, side by side.

Held-out participants run direct-control episodes on the shipped evaluation scenes
(:func:`sa_arm.scene.eval_scene_set`, seeds disjoint from the training data); every model then
reads the same recorded sequences. Reported per model and scene family (see
:mod:`sa_arm.policy.intent_metrics`): top-1 accuracy of ``g*`` at 10/25/50/75/90 % of the reach
observed, the calibration error of the normalised scores, and the fraction of the reach at which
the prediction last changes.

The Bayesian baseline's rationality ``beta`` is fitted on *training* participants' episodes on
training scenes of the same family (``fit_episodes`` of them, run here), never on the
held-out ones; on the same episodes each baseline's window ``k`` is chosen from
:data:`sa_arm.policy.intent_train.WINDOW_CHOICES`, as the network's is on its validation split.
As in the paper, the model trained on ``open`` is also evaluated on
``obstacles``, beside the model trained on obstacle data.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from sa_arm import __version__
from sa_arm.policy.defaults import checkpoint_dir
from sa_arm.policy.intent_baselines import bayes_scores, fit_beta, nearest_scores
from sa_arm.policy.intent_data import IntentSequences, from_episodes
from sa_arm.policy.intent_metrics import (
    FRACTIONS,
    correct_at_fractions,
    intent_metrics,
    mcnemar_exact,
)
from sa_arm.policy.intent_predictor import IntentPredictor
from sa_arm.policy.intent_train import WINDOW_CHOICES

SHIPPED = ("intent.pt", "intent_obstacles.pt", "intent_objectwise.pt")
"""Checkpoints under ``assets/checkpoints`` evaluated by default."""
EVAL_SEED = 1
"""Run seed of the evaluation episodes (the training data was collected with seed 0)."""
FIT_SCENE_SEED = 101
"""Scene seed of the episodes ``beta`` is fitted on (training scenes use seed 1)."""


@dataclass(frozen=True)
class IntentEvalConfig:
    """``sa-arm evaluate-intent``: intent networks against the baselines.

    Attributes:
        json: Output path (None: do not write).
        scenes: Scene family, or several comma-separated (``open,obstacles``).
        participants: Participant split of the evaluation episodes, or one participant's name.
        episodes: Evaluation episodes per family.
        seed: Run seed of the evaluation episodes.
        checkpoints: Intent checkpoints, comma-separated (default: the three shipped ones,
            ``intent.pt``, ``intent_obstacles.pt`` and ``intent_objectwise.pt``).
        window: ``k`` of ``g*`` for every model [steps] (default: each checkpoint's stored one;
            each baseline's chosen on the training-participant episodes).
        fit_episodes: Training-participant episodes ``beta`` is fitted on.
        backend: ``process``, ``ray`` or ``serial``.
        workers: Worker processes.
        progress: Show progress.
    """

    json: str | None = "results/intent.json"
    scenes: str = "open"
    participants: str = "heldout"
    episodes: int = 200
    seed: int = EVAL_SEED
    checkpoints: str | None = None
    window: int | None = None
    fit_episodes: int = 200
    backend: str = "process"
    workers: int | None = None
    progress: bool = True


def shipped_checkpoints() -> list[str]:
    """Paths of the shipped intent checkpoints that exist."""
    root = checkpoint_dir()
    return [str(root / n) for n in SHIPPED if (root / n).is_file()]


def direct_sequences(
    family: str,
    episodes: int,
    seed: int,
    split: str,
    scenes: list[Any] | None = None,
    backend: str = "process",
    workers: int | None = None,
    progress: bool = True,
) -> IntentSequences:
    """Run and record direct-control episodes; returns their sequences."""
    from sa_arm.rollout import iter_rollouts, make_jobs
    from sa_arm.scene import eval_scene_set
    from sa_arm.study import episode_specs

    scenes = scenes if scenes is not None else eval_scene_set(family)
    specs = episode_specs(scenes, episodes, seed, split)
    jobs = make_jobs("planar", "direct", specs, record=True)
    results = list(iter_rollouts(jobs, backend, workers, f"direct {family}", progress))
    return from_episodes(
        [r.steps for r in results],
        [json.loads(r.attrs["scene"]) for r in results],
        [r.attrs["participant"] for r in results],
    )


def predictor_scores(predictor: IntentPredictor, s: IntentSequences) -> np.ndarray:
    """Run a stateful predictor over every step of the sequences: scores (B, T, 4)."""
    b, t = s.position.shape[:2]
    predictor.reset(b)
    out = np.zeros((b, t, 4))
    for k in range(t):
        out[:, k] = predictor.step(
            s.position[:, k],
            s.velocity[:, k],
            s.a_u[:, k],
            s.objects[:, k],
            s.place,
            s.obstacles,
            s.held[:, k],
            s.sides,
        ).scores
    return out


def _row(model: str, family: str, metrics: dict[str, Any], **extra: Any) -> dict[str, Any]:
    return {"model": model, "scenes": family, **metrics, **extra}


def load_predictors(
    cfg: IntentEvalConfig, families: list[str]
) -> list[tuple[str, IntentPredictor]]:
    """``(path, predictor)`` of each of ``cfg.checkpoints`` (or of the shipped ones), each loaded
    once and checked against a scene of every family of ``families`` (grid, workspace), so a
    bad checkpoint is refused before any rollout."""
    from sa_arm.scene import eval_scene_set

    paths = cfg.checkpoints.split(",") if cfg.checkpoints else shipped_checkpoints()
    loaded = [(p.strip(), IntentPredictor.from_checkpoint(p.strip(), cfg.window)) for p in paths]
    for family in families:
        scene = eval_scene_set(family)[0]
        for _, pred in loaded:
            pred.check_scene(scene)
    return loaded


def evaluate_family(
    cfg: IntentEvalConfig,
    family: str,
    predictors: list[tuple[str, IntentPredictor]] | None = None,
) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """The result rows of one scene family, and the paired comparisons (every network against
    every baseline, McNemar's exact test per fraction; :func:`mcnemar_exact`).

    ``predictors`` are ``(path, predictor)`` pairs (default: :func:`load_predictors` of
    ``cfg``)."""
    from sa_arm.scene import check_family, sample_scenes

    check_family(family)
    if predictors is None:
        predictors = load_predictors(cfg, [family])
    s = direct_sequences(
        family,
        cfg.episodes,
        cfg.seed,
        cfg.participants,
        backend=cfg.backend,
        workers=cfg.workers,
        progress=cfg.progress,
    )
    fit = direct_sequences(
        family,
        cfg.fit_episodes,
        cfg.seed,
        "train",
        scenes=sample_scenes(family, cfg.fit_episodes, FIT_SCENE_SEED),
        backend=cfg.backend,
        workers=cfg.workers,
        progress=cfg.progress,
    )
    beta = fit_beta(fit.position, fit.objects, fit.target, fit.reach_lengths)["beta"]
    rows = []
    correct: dict[str, dict[str, np.ndarray]] = {}
    n = len(s)
    for path, pred in predictors:
        t0 = time.perf_counter()
        scores = predictor_scores(pred, s)
        m = intent_metrics(scores, s.target, s.reach_lengths, pred.window)
        correct[pred.name] = correct_at_fractions(scores, s.target, s.reach_lengths, pred.window)
        rows.append(
            _row(
                pred.name,
                family,
                m,
                episodes=n,
                window=pred.window,
                checkpoint=str(path),
                seconds=round(time.perf_counter() - t0, 2),
            )
        )
    networks = list(correct)
    baselines = {
        "bayes": lambda q: bayes_scores(q.position, q.objects, beta),
        "nearest": lambda q: nearest_scores(q.position, q.velocity, q.objects),
    }
    for name, scores_of in baselines.items():
        k = cfg.window or best_window(scores_of(fit), fit)
        base = scores_of(s)
        m = intent_metrics(base, s.target, s.reach_lengths, k)
        correct[name] = correct_at_fractions(base, s.target, s.reach_lengths, k)
        extra = {"beta": beta} if name == "bayes" else {}
        rows.append(_row(name, family, m, episodes=n, window=k, **extra))
    paired = [
        {
            "model": net,
            "baseline": name,
            "scenes": family,
            "episodes": n,
            "fractions": {
                f: mcnemar_exact(correct[net][f], correct[name][f]) for f in correct[net]
            },
        }
        for net in networks
        for name in baselines
    ]
    return rows, paired


def best_window(scores: np.ndarray, s: IntentSequences) -> int:
    """The ``k`` of :data:`WINDOW_CHOICES` of best mean accuracy over the reach fractions."""

    def mean_acc(k: int) -> float:
        return float(
            np.mean(list(intent_metrics(scores, s.target, s.reach_lengths, k)["accuracy"].values()))
        )

    return max(WINDOW_CHOICES, key=mean_acc)


def evaluate_intent(cfg: IntentEvalConfig) -> dict[str, Any]:
    """Evaluate every model on every family of ``cfg.scenes``; writes ``cfg.json`` if given.

    Returns:
        ``{"results": [{"model", "scenes", "accuracy": {"0.1", ...}, "ece",
        "last_change_fraction", ...}, ...], "paired": [{"model", "baseline", "scenes",
        "episodes", "fractions": {"0.1": {"difference", "first_only", "second_only",
        "p_value"}, ...}}, ...], "config": {...}}`` (``first`` is the network).
    """
    from sa_arm.evaluation import write_json
    from sa_arm.operators.population import participants_of

    participants_of(cfg.participants)  # validates the split or participant name
    if cfg.window is not None and cfg.window < 1:
        raise ValueError(
            f"--window: expected at least 1 step (or none: each model's own), got {cfg.window}"
        )
    from sa_arm.scene import check_family

    families = [check_family(f.strip()) for f in cfg.scenes.split(",") if f.strip()]
    if not families:
        raise ValueError(f"--scenes: expected one or more scene families, got {cfg.scenes!r}")
    predictors = load_predictors(cfg, families)  # a bad checkpoint is refused before any rollout
    rows: list[dict[str, Any]] = []
    paired: list[dict[str, Any]] = []
    for fam in families:
        fam_rows, fam_paired = evaluate_family(cfg, fam, predictors)
        rows += fam_rows
        paired += fam_paired
    payload = {
        "results": rows,
        "paired": paired,
        "config": {**cfg.__dict__, "fractions": list(FRACTIONS), "sa_arm_version": __version__},
    }
    if cfg.json:
        write_json(cfg.json, payload)
    return payload


def format_table(rows: list[dict[str, Any]]) -> str:
    """A markdown table of ``evaluate-intent`` rows."""
    head = "| model | scenes | " + " | ".join(f"acc@{f}" for f in FRACTIONS)
    lines = [head + " | ECE | last change |", "|" + "---|" * (len(FRACTIONS) + 4)]
    for r in rows:
        acc = " | ".join(f"{100 * r['accuracy'][str(f)]:.1f} %" for f in FRACTIONS)
        lines.append(
            f"| {r['model']} | {r['scenes']} | {acc} | {r['ece']:.3f} | "
            f"{r['last_change_fraction']:.2f} |"
        )
    return "\n".join(lines) + "\n"


def format_paired(paired: list[dict[str, Any]]) -> str:
    """A markdown table of the paired comparisons: accuracy difference [points] (p-value)."""
    head = "| network - baseline | scenes | " + " | ".join(f"@{f}" for f in FRACTIONS) + " |"
    lines = [head, "|" + "---|" * (len(FRACTIONS) + 2)]
    for p in paired:
        cells = " | ".join(
            f"{100 * p['fractions'][str(f)]['difference']:+.1f} "
            f"(p {p['fractions'][str(f)]['p_value']:.2g})"
            for f in FRACTIONS
        )
        lines.append(f"| {p['model']} - {p['baseline']} | {p['scenes']} | {cells} |")
    return "\n".join(lines) + "\n"
