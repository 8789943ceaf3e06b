"""Labelling recorded episodes for the arbiter: hindsight actions and hindsight alpha.

For every step of a recorded episode (direct or shared control):

1. the intent model is run over the observed history (it does not depend on the arbiter), giving
   scores and ``g*``;
2. ``a_r = pi_r(state, goal(g*))`` (the place location while carrying), and the **hindsight
   action** ``a_h = pi_r(state, true goal)`` with the true goal known in hindsight. In an
   episode in which the motion policy's deadlock rescue drove a_r
   (:mod:`sa_arm.policy.motion_rescue`, attribute ``rescue_time`` > 0), ``a_r`` is the
   recorded one instead: the rescue is stateful, and the recorded command is the one the
   arbiter read and the blend used live. ``a_h`` stays the network's own, as in the oracle
   modes;
3. the **hindsight alpha** (Eq. 3) from ``a_u``, ``a_r`` and ``a_h``, and its validity mask;
4. the arbitration features.

Steps are also masked where the gripper is not steerable (grasp and place phases). Under the
geometric blend a step where the person gives no command is masked too (a zero ``a_u`` has no
direction to rotate); under the linear blend it keeps its label, since ``alpha a_r`` still moves
the gripper there (:func:`~sa_arm.policy.hindsight.hindsight_alpha_linear`).

On direct-control data the assistance was off, so ``a_u`` is what the person did without help; there
``g*`` is usually right once the reach is under way, ``a_r`` and ``a_h`` coincide and the label is
mostly 1 (the paper: "alpha becomes close to 1 when the user intent inference is correct"). Only
shared-control rounds show the arbiter the states its own assistance creates, and the person
fighting a wrong prediction.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from sa_arm.constants import N_OBJECTS
from sa_arm.policy.arbitration import arbitration_features
from sa_arm.policy.hindsight import hindsight_alpha, hindsight_alpha_linear
from sa_arm.policy.intent import IntentNet, intent_features, predict_goal, read_scores
from sa_arm.policy.motion import MotionPolicy

REACH, CARRY = 0, 2


@dataclass
class LabelledEpisode:
    """Arbiter training arrays of one episode (T steps).

    Attributes:
        features: Arbitration features (T, F).
        a_u: User commands (T, 2) [m/s].
        a_r: Robot commands toward g* (T, 2) [m/s].
        a_h: Hindsight commands toward the true goal (T, 2) [m/s].
        alpha: Hindsight alpha (T,).
        valid: Steps that carry a label (T,).
    """

    features: np.ndarray
    a_u: np.ndarray
    a_r: np.ndarray
    a_h: np.ndarray
    alpha: np.ndarray
    valid: np.ndarray

    def __len__(self) -> int:
        return len(self.alpha)


def object_tracks(scene: dict[str, Any], position: np.ndarray, held: np.ndarray) -> np.ndarray:
    """Object centres over time (T, 4, 2) [m]: a held object moves with the gripper."""
    objects = np.repeat(np.asarray(scene["objects"], dtype=float)[None], len(position), axis=0)
    rows = np.flatnonzero(held >= 0)
    objects[rows, held[rows]] = position[rows]
    return objects


def run_intent(
    intent: IntentNet, steps: dict[str, np.ndarray], scene: dict[str, Any], window: int
) -> tuple[np.ndarray, np.ndarray]:
    """Scores (T, 4) and ``g*`` (T,) of the intent model over a recorded episode."""
    pos, held = steps["position"], steps["held"].astype(np.int64)
    objects = object_tracks(scene, pos, held)
    place = np.repeat(np.asarray(scene["place"], dtype=float)[None], len(pos), axis=0)
    obstacles = np.repeat(_obstacles(scene)[None], len(pos), axis=0)
    sides = np.repeat(np.asarray(scene["object_sides"], dtype=float)[None], len(pos), axis=0)
    start = np.repeat(pos[:1], len(pos), axis=0)
    feats = intent_features(
        pos, steps["velocity"], steps["a_u"], objects, place, held, obstacles, start
    )
    goals = np.concatenate([objects, place[:, None]], axis=1)
    with torch.inference_mode():
        heat = (
            intent.heatmap(
                torch.from_numpy(feats[None]).float(), torch.from_numpy(goals[None]).float()
            )[0]
            .double()
            .numpy()
        )
    scores = read_scores(heat, objects, sides)
    g_star, _ = predict_goal(scores, window)
    return scores, g_star


def _obstacles(scene: dict[str, Any]) -> np.ndarray:
    from sa_arm.scene import Scene

    return Scene.from_dict(scene).obstacle_array()


def label_episode(
    steps: dict[str, np.ndarray],
    scene: dict[str, Any],
    intent: IntentNet,
    motion: MotionPolicy,
    window: int,
    blend: str = "geometric",
    recorded_a_r: np.ndarray | None = None,
) -> LabelledEpisode:
    """Label one recorded episode (see the module docstring).

    ``blend`` selects the label: Eq. 3 for the geometric blend, its least-squares analogue
    (:func:`hindsight_alpha_linear`) for the linear one. ``recorded_a_r`` (T, 2) [m/s]: the
    robot command the episode ran with, used instead of recomputing it (pass it for episodes
    the deadlock rescue took part in; see :func:`live_a_r`).
    """
    pos, vel, a_u = steps["position"], steps["velocity"], steps["a_u"]
    phase = steps["phase"]
    held = steps["held"].astype(np.int64)
    scores, g_star = run_intent(intent, steps, scene, window)
    objects = object_tracks(scene, pos, held)
    carry = phase >= CARRY
    place = np.asarray(scene["place"], dtype=float)
    rows = np.arange(len(pos))
    goal = np.where(carry[:, None], place, objects[rows, np.clip(g_star, 0, N_OBJECTS - 1)])
    obstacles = np.repeat(_obstacles(scene)[None], len(pos), axis=0)
    if recorded_a_r is None:
        a_r = motion.act(pos, vel, goal, obstacles)
    else:
        a_r = np.asarray(recorded_a_r, dtype=float)
        if a_r.shape != pos.shape or not np.isfinite(a_r).all():
            raise ValueError(
                f"recorded a_r: expected finite values of shape {pos.shape}, got {a_r.shape}"
            )
    a_h = motion.act(pos, vel, steps["goal_position"], obstacles)
    label = hindsight_alpha if blend == "geometric" else hindsight_alpha_linear
    alpha, valid = label(a_u, a_r, a_h)
    steerable = (phase == REACH) | (phase == CARRY)
    feats = arbitration_features(pos, vel, a_u, a_r, scores, carry, goal)
    return LabelledEpisode(feats, a_u, a_r, a_h, alpha, valid & steerable)


def live_a_r(steps: dict[str, np.ndarray], attrs: dict[str, Any]) -> np.ndarray | None:
    """The recorded a_r of an episode in which the deadlock rescue drove it, else None.

    Elsewhere the recorded a_r is the network's command toward ``g*``, which
    :func:`label_episode` recomputes (so labels of those episodes do not depend on how the
    episode was batched).
    """
    return steps["a_r"] if float(attrs.get("rescue_time", 0.0)) > 0.0 else None


def pad(episodes: list[LabelledEpisode]) -> dict[str, torch.Tensor]:
    """Padded training tensors: features (B, T, F), a_u/a_r/a_h (B, T, 2), alpha, mask (B, T)."""
    t_max = max(len(e) for e in episodes)
    b = len(episodes)
    f = episodes[0].features.shape[1]
    out: dict[str, np.ndarray] = {
        "features": np.zeros((b, t_max, f), np.float32),
        "a_u": np.zeros((b, t_max, 2)),
        "a_r": np.zeros((b, t_max, 2)),
        "a_h": np.zeros((b, t_max, 2)),
        "alpha": np.zeros((b, t_max)),
        "mask": np.zeros((b, t_max), bool),
    }
    for i, e in enumerate(episodes):
        n = len(e)
        out["features"][i, :n] = e.features
        out["a_u"][i, :n] = e.a_u
        out["a_r"][i, :n] = e.a_r
        out["a_h"][i, :n] = e.a_h
        out["alpha"][i, :n] = e.alpha
        out["mask"][i, :n] = e.valid
    return {k: torch.from_numpy(v) for k, v in out.items()}
