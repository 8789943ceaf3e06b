"""Metrics of goal prediction over the reach phase (the figures of ``evaluate-intent``).

For an episode with a reach phase of ``R`` steps (steps ``0 .. R-1``, until the grasp starts),
"a fraction ``f`` of the reach observed" is the prediction made after step
``t_f = ceil(f R) - 1`` (at least 0), having seen steps ``0 .. t_f``.

- **top-1 accuracy at f**: mean over episodes of ``[g*_{t_f} = target]``.
- **ties**: ``g*`` here is the argmax of the window sums with exact ties (within a relative
  :data:`TIE_TOLERANCE`, the rounding of the running sums) broken by a random order of the
  four objects drawn once per episode (:data:`TIE_SEED`, the same order for every predictor
  and step of that episode). A predictor with uniform scores, as the baselines are before the
  gripper moves, is then right one time in four in expectation; ``argmax`` alone always chose
  object 0, so its accuracy was the share of episodes whose target is object 0. Scores that
  do not tie give the live ``g*`` (:func:`~sa_arm.policy.intent.predict_goal`).
- **ECE** (expected calibration error, top label; Guo et al. 2017): over every reach step of
  every episode, the confidence ``max_i S_i / sum_i S_i`` of the normalised window scores and
  whether ``g*`` is right; with ``M = 10`` equal-width bins ``B_m`` of confidence, closed on
  the left (``B_m = [m/M, (m+1)/M)``, ``m = 0 .. M-1``, the last also holding 1; a confidence of
  exactly 0.5, two objects tied, falls in ``[0.5, 0.6)``, where Guo et al.'s right-closed bins
  put it in ``(0.4, 0.5]``), ``ECE = sum_m |B_m| / n |acc(B_m) - conf(B_m)|``.
- **last change fraction**: ``(t_c + 1) / R`` where ``t_c`` is the last reach step at which
  ``g*`` differs from the step before, and 0 for an episode in which ``g*`` never changes (it
  was settled before any step was seen), averaged over episodes: how much of the reach must be
  seen before the prediction settles.
- **paired comparison** of two predictors on the same episodes at each fraction (McNemar's
  exact test): with ``b`` the episodes only the first gets right and ``c`` those only the
  second gets right, the accuracy difference is ``(b - c) / n`` and the two-sided p-value is
  ``min(1, 2 P[X <= min(b, c)])`` for ``X ~ Binomial(b + c, 1/2)`` (1 when ``b + c = 0``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from sa_arm.constants import N_OBJECTS
from sa_arm.policy.intent import goal_and_confidence, window_sums

FRACTIONS: tuple[float, ...] = (0.1, 0.25, 0.5, 0.75, 0.9)
"""Observed fractions of the reach at which accuracy is reported."""
ECE_BINS = 10
TIE_TOLERANCE = 1e-9
"""Window sums within this fraction of the largest one tie with it (the running sums of
:func:`~sa_arm.policy.intent.window_sums` leave ~1e-16 of rounding between equal scores)."""
TIE_SEED = 0
"""Seed of the per-episode object orders that break ties (:func:`evaluated_goals`)."""


def evaluated_goals(scores: np.ndarray, window: int) -> tuple[np.ndarray, np.ndarray]:
    """``g*`` (B, T) with ties broken at random, and the confidence (B, T), of scores (B, T, 4).

    As :func:`~sa_arm.policy.intent.predict_goal`, except that the objects whose window sum is
    within :data:`TIE_TOLERANCE` (relative) of the largest tie, and episode ``b`` picks among
    them the first in its own random order of the objects (row ``b`` of
    ``default_rng(TIE_SEED)``'s permutations).
    """
    scores = np.asarray(scores, dtype=float)
    sums = window_sums(scores, window)
    g, conf = goal_and_confidence(sums)
    top = sums.max(-1, keepdims=True)
    tied = sums >= top - TIE_TOLERANCE * np.abs(top)
    several = tied.sum(-1) > 1
    if several.any():
        rng = np.random.default_rng(TIE_SEED)
        order = np.stack([rng.permutation(N_OBJECTS) for _ in range(scores.shape[0])])
        rank = np.argsort(order, axis=-1)  # rank[b, i]: place of object i in episode b's order
        ranked = np.where(tied, rank[:, None, :], N_OBJECTS)
        g = np.where(several, np.argmin(ranked, axis=-1), g)
    return g, conf


def fraction_step(fraction: float, reach_length: int) -> int:
    """``t_f = max(ceil(f R) - 1, 0)``: the last step seen at fraction ``f`` of ``R`` steps."""
    return max(math.ceil(fraction * reach_length - 1e-9) - 1, 0)


def expected_calibration_error(
    confidence: np.ndarray, correct: np.ndarray, bins: int = ECE_BINS
) -> float:
    """Top-label ECE of confidences in [0, 1] against correctness: ``bins`` equal-width bins
    closed on the left, ``[m/bins, (m+1)/bins)``, the last also holding 1 (NaN for no data)."""
    conf = np.asarray(confidence, dtype=float).ravel()
    ok = np.asarray(correct, dtype=float).ravel()
    if conf.size == 0:
        return float("nan")
    which = np.minimum((conf * bins).astype(int), bins - 1)
    ece = 0.0
    for m in range(bins):
        sel = which == m
        if sel.any():
            ece += sel.mean() * abs(ok[sel].mean() - conf[sel].mean())
    return float(ece)


def correct_at_fractions(
    scores: np.ndarray,
    target: np.ndarray,
    reach_lengths: np.ndarray,
    window: int,
    fractions: Sequence[float] = FRACTIONS,
) -> dict[str, np.ndarray]:
    """Per episode, whether ``g*`` at each fraction of the reach is the target: {f: (B,) bool}
    (ties broken as in :func:`evaluated_goals`)."""
    g, _ = evaluated_goals(scores, window)
    return _correct(g, np.asarray(target), reach_lengths, fractions)


def _correct(
    g: np.ndarray, target: np.ndarray, reach_lengths: np.ndarray, fractions: Sequence[float]
) -> dict[str, np.ndarray]:
    """Whether goals ``g`` (B, T) at each fraction of the reach are ``target``: {f: (B,)}."""
    out = {}
    for f in fractions:
        steps = np.array([fraction_step(f, int(r)) for r in reach_lengths], dtype=int)
        out[str(f)] = g[np.arange(len(g)), steps] == target
    return out


def mcnemar_exact(first: np.ndarray, second: np.ndarray) -> dict[str, float | int]:
    """McNemar's exact test of two predictors' per-episode correctness (same episodes).

    Returns:
        ``difference`` (accuracy of ``first`` minus ``second``), ``first_only`` (b),
        ``second_only`` (c) and the two-sided ``p_value``.
    """
    a = np.asarray(first, dtype=bool)
    b = np.asarray(second, dtype=bool)
    if a.shape != b.shape:
        raise ValueError(f"paired correctness: shapes differ, {a.shape} and {b.shape}")
    n10 = int(np.sum(a & ~b))
    n01 = int(np.sum(~a & b))
    m = n10 + n01
    tail = sum(math.comb(m, k) for k in range(min(n10, n01) + 1)) / 2.0**m if m else 0.5
    return {
        "difference": (n10 - n01) / a.size if a.size else 0.0,
        "first_only": n10,
        "second_only": n01,
        "p_value": min(1.0, 2.0 * tail) if m else 1.0,
    }


def intent_metrics(
    scores: np.ndarray,
    target: np.ndarray,
    reach_lengths: np.ndarray,
    window: int,
    fractions: Sequence[float] = FRACTIONS,
) -> dict[str, Any]:
    """Accuracy at each fraction, ECE and last change fraction of per-step scores (B, T, 4)."""
    g, conf = evaluated_goals(scores, window)
    target = np.asarray(target)
    acc = {f: float(np.mean(ok)) for f, ok in _correct(g, target, reach_lengths, fractions).items()}
    confs, oks, last = [], [], []
    for i, r in enumerate(np.asarray(reach_lengths, dtype=int)):
        gi = g[i, :r]
        confs.append(conf[i, :r])
        oks.append(gi == target[i])
        changes = np.flatnonzero(gi[1:] != gi[:-1])
        last.append((changes[-1] + 2) / r if changes.size else 0.0)
    ece = expected_calibration_error(np.concatenate(confs), np.concatenate(oks))
    return {"accuracy": acc, "ece": ece, "last_change_fraction": float(np.mean(last))}
