"""Baseline goal predictors the intent network is compared with (same scores -> g* read-out).

Both map a sequence of observed states to per-object scores (B, T, 4) that sum to 1 per step,
so that every model is judged by the same rule ``g* = argmax`` of the scores summed over the
last ``k`` steps (:func:`sa_arm.policy.intent.predict_goal`) and the same calibration measure.

- :func:`bayes_scores`, **MaxEnt / Boltzmann-rational goal inference** (Dragan & Srinivasa
  2013, "A policy-blending formalism for shared control", Eq. 6; Javdani et al. 2015/2018;
  Ziebart et al. 2008): the person is noisily optimal for a cost, here path length, so
  ``P(xi_{S->Q} | g) ~ exp(-beta C(xi_{S->Q}) - beta V_g(Q)) / exp(-beta V_g(S))`` with the
  cost-to-go ``V_g(x) = |g - x|`` [m]. The path cost so far is the same for every goal and
  cancels: ``P(g | xi_{S->Q}) ~ P(g) exp(beta (|g - S| - |g - Q|))``, the likelihood of the
  progress made toward each goal. ``beta`` [1/m] is the rationality; :func:`fit_beta` picks it
  on training data. ``S`` is the start of the episode, ``P(g)`` uniform.
- :func:`nearest_scores`, **the nearest object along the direction of motion**: the object
  whose centre passes closest to the ray from the gripper along its velocity (perpendicular
  distance ``d_i = |r_i x u|`` for ``r_i = o_i - p``, ``u`` the unit velocity), among the objects
  ahead (``r_i . u > 0``). Soft scores ``~ exp(-d_i^2 / (2 sigma^2))`` (behind: ``d_i = |r_i|``
  plus a penalty) give it a calibration to report; their argmax is the nearest object.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from sa_arm.constants import N_OBJECTS

BETAS: tuple[float, ...] = (5.0, 10.0, 20.0, 40.0, 80.0, 160.0, 320.0)
"""Rationality values [1/m] :func:`fit_beta` chooses from."""
MIN_SPEED = 0.01
"""Below this speed [m/s] the direction of motion is unknown (nearest: uniform scores)."""
NEAREST_SIGMA = 0.03
"""Scale of the soft nearest-object scores [m]."""
BEHIND_PENALTY = 0.2
"""Distance added to objects behind the gripper [m] (they are never the nearest ahead)."""


def _normalise_log(logits: np.ndarray) -> np.ndarray:
    e = np.exp(logits - logits.max(-1, keepdims=True))
    return e / e.sum(-1, keepdims=True)


def bayes_scores(
    position: np.ndarray, objects: np.ndarray, beta: float, start: np.ndarray | None = None
) -> np.ndarray:
    """Posterior ``P(g | xi_{S->Q_t})`` over the four objects at every step (B, T, 4).

    Args:
        position: Gripper positions (B, T, 2) [m]; step 0 is the start ``S`` unless given.
        objects: Object centres (B, T, 4, 2) or (B, 4, 2) [m].
        beta: Rationality [1/m].
        start: Start positions (B, 2) [m].
    """
    p = np.asarray(position, dtype=float)
    o = np.asarray(objects, dtype=float)
    if o.ndim == 3:
        o = o[:, None]
    s = p[:, :1] if start is None else np.asarray(start, dtype=float)[:, None]
    to_start = np.linalg.norm(o - s[:, :, None], axis=-1)
    progress = to_start - np.linalg.norm(o - p[:, :, None], axis=-1)
    return _normalise_log(beta * progress)


def nearest_scores(
    position: np.ndarray, velocity: np.ndarray, objects: np.ndarray, sigma: float = NEAREST_SIGMA
) -> np.ndarray:
    """Soft "nearest object along the direction of motion" scores (B, T, 4).

    Args:
        position: Gripper positions (B, T, 2) [m].
        velocity: Gripper velocities (B, T, 2) [m/s].
        objects: Object centres (B, T, 4, 2) or (B, 4, 2) [m].
        sigma: Scale of the soft scores [m].
    """
    p = np.asarray(position, dtype=float)
    v = np.asarray(velocity, dtype=float)
    o = np.asarray(objects, dtype=float)
    if o.ndim == 3:
        o = o[:, None]
    speed = np.linalg.norm(v, axis=-1, keepdims=True)
    u = v / np.maximum(speed, 1e-12)
    r = o - p[:, :, None]
    along = np.einsum("btkd,btd->btk", r, u)
    perp = np.abs(r[..., 0] * u[:, :, None, 1] - r[..., 1] * u[:, :, None, 0])
    dist = np.where(along > 0, perp, np.linalg.norm(r, axis=-1) + BEHIND_PENALTY)
    scores = _normalise_log(-0.5 * (dist / sigma) ** 2)
    moving = speed[..., 0] > MIN_SPEED
    return np.where(moving[..., None], scores, 1.0 / N_OBJECTS)


def fit_beta(
    position: np.ndarray,
    objects: np.ndarray,
    target: np.ndarray,
    reach_lengths: np.ndarray,
    betas: Sequence[float] = BETAS,
) -> dict[str, Any]:
    """The rationality ``beta`` of largest mean log-posterior of the true target over reaches.

    Args:
        position: Training gripper positions (B, T, 2) [m].
        objects: Object centres (B, 4, 2) or (B, T, 4, 2) [m].
        target: True target objects (B,).
        reach_lengths: Reach-phase steps per episode (B,).
        betas: Candidates [1/m].

    Returns:
        ``{"beta": best, "log_likelihood": {beta: mean log-posterior}}``.
    """
    t = np.arange(position.shape[1])[None] < np.asarray(reach_lengths)[:, None]
    ll = {}
    for beta in betas:
        post = bayes_scores(position, objects, beta)
        pt = np.take_along_axis(post, np.asarray(target)[:, None, None], -1)[..., 0]
        ll[float(beta)] = float(np.log(np.maximum(pt, 1e-12))[t].mean())
    return {"beta": max(ll, key=ll.__getitem__), "log_likelihood": ll}
