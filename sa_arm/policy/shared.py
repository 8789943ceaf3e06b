"""The shared policy: intent + motion + arbitration + blend (the paper's Fig. 1).

One step, for N episodes::

    intent:      history -> 28 x 28 heatmap -> scores c (N, 4) -> g*, confidence, margin
    goal:        g*'s position while reaching; the place location while carrying
    motion:      a_r = pi_r(position, velocity, goal, obstacles) (rescued from deadlocks)
    arbitration: alpha = learned LSTM(features) or a hand-crafted rule(confidence, margin)
    blend:       a_s = geometric (Eq. 2) or linear (Eq. 1) blend of a_u and a_r

While carrying there is one place location, so the goal is certain: hand-crafted rules get
confidence and margin 1 there (full assistance); the learned arbiter sees the carry flag.

:class:`SharedAssistance` is the live, stateful numpy form used by rollouts (an
:class:`~sa_arm.policy.base.Assistance`). If a network outputs NaN or inf in a row, that row
falls back to direct control (alpha = 0, the person keeps authority); it is recorded in
``AssistOutput.fallback`` on every such step and logged once per episode, at its first such
step. :class:`SharedPolicy` is the same graph as one differentiable ``torch.nn.Module`` over
batched sequences (B, T), used to train the arbiter through the blend (the action-space loss).
"""

from __future__ import annotations

import logging
import math

import numpy as np
import torch
from torch import nn

from sa_arm.constants import N_OBJECTS
from sa_arm.policy.arbiters import HandcraftedArbiter
from sa_arm.policy.arbitration import (
    ArbitrationNet,
    StatefulArbiter,
    arbitration_features,
    arbitration_features_torch,
)
from sa_arm.policy.base import AssistOutput, PlanarObservation
from sa_arm.policy.blend import BLENDS, TORCH_BLENDS
from sa_arm.policy.intent import IntentNet, intent_features, read_scores, window_sums
from sa_arm.policy.intent_predictor import IntentPredictor
from sa_arm.policy.motion import MotionNet, MotionPolicy
from sa_arm.policy.motion_rescue import MotionRescue

log = logging.getLogger(__name__)
CARRY = 2


def window_confidence(window: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Confidence ``p1`` and margin ``p1 - p2`` of window score sums (N, 4) (normalised)."""
    total = window.sum(-1, keepdims=True)
    p = np.where(total > 0, window / np.where(total > 0, total, 1.0), 1.0 / N_OBJECTS)
    top = np.sort(p, axis=-1)
    return top[:, -1], top[:, -1] - top[:, -2]


class SharedAssistance:
    """Live shared control over N episodes (see the module docstring).

    Args:
        intent: Stateful intent predictor.
        motion: Motion policy pi_r.
        arbiter: A :class:`HandcraftedArbiter`, or an :class:`ArbitrationNet` (learned).
        blend: ``geometric`` or ``linear`` (a hand-crafted arbiter brings its own).
        rescue: Get pi_r out of obstacle deadlocks (:mod:`sa_arm.policy.motion_rescue`).
    """

    def __init__(
        self,
        intent: IntentPredictor,
        motion: MotionPolicy,
        arbiter: HandcraftedArbiter | ArbitrationNet,
        blend: str = "geometric",
        rescue: bool = True,
    ) -> None:
        self.intent = intent
        self.motion = motion
        self.rescue = MotionRescue(motion) if rescue else None
        self.handcrafted = arbiter if isinstance(arbiter, HandcraftedArbiter) else None
        self.learned = StatefulArbiter(arbiter) if isinstance(arbiter, ArbitrationNet) else None
        self.blend_name = self.handcrafted.blend if self.handcrafted else blend
        self.blend = BLENDS[self.blend_name]
        self.return_heatmap = False
        """Also return the intent heatmap in each step's output (a viewer sets it; it costs
        the decoder's map on every step)."""
        self._fell_back = np.zeros(0, dtype=bool)
        """Rows (episodes) that have fallen back since :meth:`reset` (logged once each)."""
        self._t = 0
        """Steps taken since :meth:`reset` [steps]."""

    def reset(self, obs: PlanarObservation, targets: np.ndarray | None = None) -> None:
        n = len(obs.position)
        self.intent.reset(n)
        if self.rescue is not None:
            self.rescue.reset(n)
        if self.learned is not None:
            self.learned.reset()
        self._fell_back = np.zeros(n, dtype=bool)
        self._t = 0

    def step(self, obs: PlanarObservation, a_u: np.ndarray) -> AssistOutput:
        # the heatmap only when asked: an intent predictor of the two-argument protocol
        # (``step_view(obs, a_u)``, e.g. a user's) serves every other caller
        if self.return_heatmap:
            it = self.intent.step_view(obs, a_u, True)
        else:
            it = self.intent.step_view(obs, a_u)
        rows = np.arange(len(a_u))
        carry = obs.phase >= CARRY
        goal = np.where(carry[:, None], obs.place, obs.objects[rows, it.g_star])
        a_r = self.motion.act(obs.position, obs.velocity, goal, obs.obstacles, check=False)
        if self.rescue is not None:
            a_r = self.rescue(obs, goal, a_r)
        if math.isfinite(a_r.sum() + it.scores.sum()):  # every entry finite (one check)
            bad = np.zeros(len(a_u), dtype=bool)
        else:
            bad = ~(np.isfinite(a_r).all(-1) & np.isfinite(it.scores).all(-1))
        scores = it.scores
        if bad.any():  # (the masks are skipped when every row is finite: 4 numpy calls less)
            a_r = np.where(bad[:, None], 0.0, a_r)
            scores = np.where(bad[:, None], 0.25, scores)
        if self.learned is not None:
            feats = arbitration_features(obs.position, obs.velocity, a_u, a_r, scores, carry, goal)
            alpha = self.learned.step(feats)
        else:
            assert self.handcrafted is not None
            conf, margin = window_confidence(self.intent.window_sums)
            conf = np.where(carry, 1.0, conf)
            margin = np.where(carry, 1.0, margin)
            alpha = self.handcrafted.alpha(conf, margin)
        bad |= ~np.isfinite(alpha)
        alpha = np.minimum(np.maximum(alpha, 0.0), 1.0)  # np.clip, at a third of its cost
        if bad.any():
            self._log_fallback(bad, self._t)
            alpha = np.where(bad, 0.0, alpha)
            a_s = np.where(bad[:, None], a_u, self.blend(a_u, a_r, alpha))
        else:
            a_s = self.blend(a_u, a_r, alpha)
        self._t += 1
        return AssistOutput(
            a_s=a_s,
            alpha=alpha,
            a_r=a_r,
            scores=scores,
            fallback=bad,
            g_star=it.g_star,
            rescue=None if self.rescue is None else self.rescue.active.copy(),
            heatmap=getattr(it, "heatmap", None) if self.return_heatmap else None,
        )

    def _log_fallback(self, bad: np.ndarray, step: int) -> None:
        """Warn once per episode: for the rows of ``bad`` (N,) [bool] not fallen back before,
        at ``step`` (0-based since :meth:`reset`: the row of the episode file) [steps]."""
        if len(self._fell_back) != len(bad):  # stepped without reset(): rows of this batch
            self._fell_back = np.zeros(len(bad), dtype=bool)
        new = bad & ~self._fell_back
        self._fell_back |= bad
        if new.any():
            rows = np.flatnonzero(new)
            log.warning(
                "shared policy: a network gave NaN or inf at step %d in %d episode(s) (rows "
                "%s); direct control (alpha = 0) on every such step, recorded as fallback",
                step,
                len(rows),
                rows[:10].tolist(),
            )


class SharedPolicy(nn.Module):
    """Intent + motion + arbitration + blend as one differentiable module over sequences.

    ``forward`` runs whole padded episodes (B, T); the goal selection ``g*`` (an argmax over the
    window sums) is the one non-differentiable step, everything else passes gradients, so an
    action-space loss on ``a_s`` trains the arbiter *through the blend* (and could fine-tune the
    intent and motion networks end-to-end).

    Args:
        intent: Intent network.
        motion: Motion network.
        arbiter: Arbitration network.
        blend: ``geometric`` or ``linear``.
        window: ``k`` of ``g*`` [steps] (default: the one stored with the intent network at
            training, else 5).
    """

    def __init__(
        self,
        intent: IntentNet,
        motion: MotionNet,
        arbiter: ArbitrationNet,
        blend: str = "geometric",
        window: int | None = None,
    ) -> None:
        super().__init__()
        self.intent = intent
        self.motion = motion
        self.arbiter = arbiter
        self.blend_name = blend
        self._blend = TORCH_BLENDS[blend]
        self.window = int(window if window is not None else getattr(intent, "window", None) or 5)
        if self.window < 1:
            raise ValueError(f"window: expected at least 1 step, got {self.window}")

    def forward(
        self,
        position: torch.Tensor,
        velocity: torch.Tensor,
        a_u: torch.Tensor,
        objects: torch.Tensor,
        object_sides: torch.Tensor,
        place: torch.Tensor,
        held: torch.Tensor,
        phase: torch.Tensor,
        obstacles: torch.Tensor,
    ) -> dict[str, torch.Tensor]:
        """Everything of the step graph for sequences (B, T, ...); see the module docstring.

        Returns:
            ``scores`` (B, T, 4), ``g_star`` (B, T), ``a_r`` and ``a_s`` (B, T, 2), ``alpha``
            (B, T), and the arbitration ``features`` (B, T, F).
        """
        start = position[..., :1, :].expand_as(position)
        feats = intent_features(position, velocity, a_u, objects, place, held, obstacles, start)
        goals = torch.cat([objects, place[..., None, :]], dim=-2)
        heat = self.intent.heatmap(feats.float(), goals.float())
        scores = read_scores(heat.to(position.dtype), objects, object_sides)
        g_star = torch.argmax(window_sums(scores.detach(), self.window), dim=-1)
        carry = phase >= CARRY
        chosen = torch.gather(objects, -2, g_star[..., None, None].expand(*g_star.shape, 1, 2))
        goal = torch.where(carry[..., None], place, chosen[..., 0, :])
        a_r = self.motion(position.float(), velocity.float(), goal.float(), obstacles.float())
        a_r = a_r.to(position.dtype)
        features = arbitration_features_torch(position, velocity, a_u, a_r, scores, carry, goal)
        alpha, _ = self.arbiter(features)
        alpha = alpha.to(position.dtype)
        return {
            "scores": scores,
            "g_star": g_star,
            "a_r": a_r,
            "alpha": alpha,
            "a_s": self._blend(a_u, a_r, alpha),
            "features": features,
        }
