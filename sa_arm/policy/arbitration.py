"""The learned arbitration network: an LSTM followed by dense layers that outputs alpha.

The paper: "an LSTM network followed by dense layers ... takes as input the state, intent
prediction scores and user command" and is trained to predict the hindsight alpha (Eq. 3).

Per-step input features (:func:`arbitration_features`, all unit-free):

| features | count | scaling |
|---|---|---|
| gripper position | 2 | ``p / workspace - 0.5`` |
| gripper velocity | 2 | ``/ MAX_SPEED`` |
| user command ``a_u`` | 2 | ``/ MAX_SPEED`` |
| robot command ``a_r`` (toward g*) | 2 | ``/ MAX_SPEED`` |
| ``cos, sin`` of ``theta_ur`` | 2 | 0, 0 where either command is zero |
| user speed | 1 | ``/ MAX_SPEED`` |
| intent scores, normalised to sum 1 | 4 | |
| confidence ``p1`` and margin ``p1 - p2`` of those | 2 | |
| carrying | 1 | 1 in the carry phase |
| distance to the predicted goal | 1 | ``/ workspace diagonal`` |

``a_r`` and the angle are functions of the state and the scores, given explicitly so the network
sees the disagreement between the person and the robot directly.

The network runs over padded batches ``(B, T, F)`` for training and statefully, one step at a
time, for live loops. ``alpha = sigmoid(logit)`` lies in [0, 1].
"""

from __future__ import annotations

import math
import os
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import torch
from torch import nn

from sa_arm.constants import MAX_SPEED, N_OBJECTS, WORKSPACE_SIZE
from sa_arm.errors import CheckpointError, InvalidCommandError
from sa_arm.policy.checkpoint import load_checkpoint, save_checkpoint

N_FEATURES = 19
_WS = np.array(WORKSPACE_SIZE)
_DIAG = float(np.hypot(*WORKSPACE_SIZE))


def arbitration_features(
    position: np.ndarray,
    velocity: np.ndarray,
    a_u: np.ndarray,
    a_r: np.ndarray,
    scores: np.ndarray,
    carrying: np.ndarray,
    goal: np.ndarray,
) -> np.ndarray:
    """Features (..., 19) of the table in the module docstring (numpy, float32).

    Computed in float64 and written column by column into one array, then cast once: at
    batch 1 the cost is the number of numpy calls, so one (1, 2) row of finite inputs takes
    :func:`_features_one` (Python floats, the same operations, the same bits: tested).
    """
    if np.ndim(a_u) == 2 and len(a_u) == 1:
        one = _features_one(position, velocity, a_u, a_r, scores, carrying, goal)
        if one is not None:
            return one
    ux, uy = a_u[..., 0], a_u[..., 1]
    rx, ry = a_r[..., 0], a_r[..., 1]
    nu = np.sqrt(ux * ux + uy * uy)
    nr = np.sqrt(rx * rx + ry * ry)
    ok = (nu > 1e-6) & (nr > 1e-6)
    denom = np.where(ok, nu * nr, 1.0)
    s = np.maximum(np.asarray(scores, dtype=float), 0.0)
    total = s.sum(axis=-1, keepdims=True)
    p = np.where(total > 0, s / np.where(total > 0, total, 1.0), 1.0 / N_OBJECTS)
    top = np.sort(p, axis=-1)
    out = np.empty((*nu.shape, N_FEATURES))
    out[..., 0:2] = position / _WS - 0.5
    out[..., 2:4] = velocity / MAX_SPEED
    out[..., 4:6] = a_u / MAX_SPEED
    out[..., 6:8] = a_r / MAX_SPEED
    out[..., 8] = np.where(ok, (ux * rx + uy * ry) / denom, 0.0)
    out[..., 9] = np.where(ok, (ux * ry - uy * rx) / denom, 0.0)
    out[..., 10] = nu / MAX_SPEED
    out[..., 11 : 11 + N_OBJECTS] = p
    out[..., 15] = top[..., -1]
    out[..., 16] = top[..., -1] - top[..., -2]
    out[..., 17] = carrying
    d = goal - position
    out[..., 18] = np.sqrt(d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1]) / _DIAG
    if not np.isfinite(out).all():
        raise InvalidCommandError("arbitration features: NaN or inf in the inputs")
    return out.astype(np.float32)


def _features_one(
    position: np.ndarray,
    velocity: np.ndarray,
    a_u: np.ndarray,
    a_r: np.ndarray,
    scores: np.ndarray,
    carrying: np.ndarray,
    goal: np.ndarray,
) -> np.ndarray | None:
    """:func:`arbitration_features` of one row in Python floats (None: not finite, or not one
    row of each; the array path then checks and names the problem)."""
    try:
        (px, py), (vx, vy), (ux, uy), (rx, ry), (gx, gy) = (
            np.asarray(x, dtype=float).reshape(2).tolist()
            for x in (position, velocity, a_u, a_r, goal)
        )
        s = np.asarray(scores, dtype=float).reshape(N_OBJECTS).tolist()
        carry = float(np.asarray(carrying).reshape(()))
    except ValueError:
        return None
    if not all(map(math.isfinite, (px, py, vx, vy, ux, uy, rx, ry, gx, gy, carry, *s))):
        return None
    nu = math.sqrt(ux * ux + uy * uy)
    nr = math.sqrt(rx * rx + ry * ry)
    ok = nu > 1e-6 and nr > 1e-6
    denom = nu * nr if ok else 1.0
    s = [x if x >= 0.0 else 0.0 for x in s]  # np.maximum(s, 0.0)
    total = ((s[0] + s[1]) + s[2]) + s[3]
    p = [x / total for x in s] if total > 0 else [1.0 / N_OBJECTS] * N_OBJECTS
    top = sorted(p)
    wx, wy = WORKSPACE_SIZE
    dx, dy = gx - px, gy - py
    row = [
        px / wx - 0.5,
        py / wy - 0.5,
        vx / MAX_SPEED,
        vy / MAX_SPEED,
        ux / MAX_SPEED,
        uy / MAX_SPEED,
        rx / MAX_SPEED,
        ry / MAX_SPEED,
        (ux * rx + uy * ry) / denom if ok else 0.0,
        (ux * ry - uy * rx) / denom if ok else 0.0,
        nu / MAX_SPEED,
        *p,
        top[-1],
        top[-1] - top[-2],
        carry,
        math.sqrt(dx * dx + dy * dy) / _DIAG,
    ]
    return np.array([row]).astype(np.float32)


def arbitration_features_torch(
    position: torch.Tensor,
    velocity: torch.Tensor,
    a_u: torch.Tensor,
    a_r: torch.Tensor,
    scores: torch.Tensor,
    carrying: torch.Tensor,
    goal: torch.Tensor,
) -> torch.Tensor:
    """The torch twin of :func:`arbitration_features` (differentiable), (..., 19) float32."""
    ws = torch.as_tensor(_WS, dtype=position.dtype)
    nu = torch.linalg.norm(a_u, dim=-1)
    nr = torch.linalg.norm(a_r, dim=-1)
    ok = (nu > 1e-6) & (nr > 1e-6)
    denom = torch.where(ok, nu * nr, torch.ones_like(nu))
    cos = torch.where(ok, (a_u * a_r).sum(-1) / denom, torch.zeros_like(nu))
    cross = a_u[..., 0] * a_r[..., 1] - a_u[..., 1] * a_r[..., 0]
    sin = torch.where(ok, cross / denom, torch.zeros_like(nu))
    s = scores.clamp_min(0.0)
    total = s.sum(-1, keepdim=True)
    p = torch.where(total > 0, s / torch.where(total > 0, total, torch.ones_like(total)), 0.25)
    top = torch.sort(p, dim=-1).values
    feats = [
        position / ws - 0.5,
        velocity / MAX_SPEED,
        a_u / MAX_SPEED,
        a_r / MAX_SPEED,
        cos[..., None],
        sin[..., None],
        (nu / MAX_SPEED)[..., None],
        p,
        top[..., -1:],
        top[..., -1:] - top[..., -2:-1],
        carrying.to(position.dtype)[..., None],
        (torch.linalg.norm(goal - position, dim=-1) / _DIAG)[..., None],
    ]
    return torch.cat(feats, dim=-1).float()


@dataclass(frozen=True)
class ArbitrationConfig:
    """Architecture of :class:`ArbitrationNet`.

    Attributes:
        hidden: LSTM hidden size.
        dense: Width of the dense layer after the LSTM.
        features: Input width (must be :data:`N_FEATURES`).
    """

    hidden: int = 64
    dense: int = 64
    features: int = N_FEATURES

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


class ArbitrationNet(nn.Module):
    """LSTM -> dense -> sigmoid: alpha in [0, 1] per step."""

    def __init__(self, cfg: ArbitrationConfig | None = None) -> None:
        super().__init__()
        self.cfg = cfg or ArbitrationConfig()
        self.lstm = nn.LSTM(self.cfg.features, self.cfg.hidden, batch_first=True)
        self.head = nn.Sequential(
            nn.Linear(self.cfg.hidden, self.cfg.dense), nn.ReLU(), nn.Linear(self.cfg.dense, 1)
        )

    def forward(
        self, x: torch.Tensor, state: tuple[torch.Tensor, torch.Tensor] | None = None
    ) -> tuple[torch.Tensor, tuple[torch.Tensor, torch.Tensor]]:
        """Alpha (B, T) for features (B, T, F), and the LSTM state after the last step."""
        if x.shape[-1] != self.cfg.features:
            raise InvalidCommandError(
                f"arbitration features: expected width {self.cfg.features}, got {x.shape[-1]}"
            )
        h, state = self.lstm(x, state)
        return torch.sigmoid(self.head(h)).squeeze(-1), state

    # --- checkpoints -------------------------------------------------------------------------
    def save(self, path: str | os.PathLike[str], data_hash: str, extras: dict[str, Any]) -> None:
        """Write a checkpoint; ``extras`` records what it was trained with (JSON-able)."""
        config = {**self.cfg.to_dict(), "trained_with": extras}
        save_checkpoint(path, "arbitration", config, self.state_dict(), {}, data_hash)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> tuple[ArbitrationNet, dict[str, Any]]:
        """Load a checkpoint; returns the net and what it was trained with."""
        ck = load_checkpoint(path, "arbitration")
        cfg_dict = dict(ck.config)
        trained_with = cfg_dict.pop("trained_with", {})
        if not isinstance(trained_with, dict):
            raise CheckpointError(
                f"{path}: malformed arbitration checkpoint ('trained_with' is a "
                f"{type(trained_with).__name__}, not a JSON object)"
            )
        try:
            cfg = ArbitrationConfig(**cfg_dict)
        except TypeError as exc:
            raise CheckpointError(f"{path}: arbitration config does not match ({exc})") from None
        if cfg.features != N_FEATURES:
            raise CheckpointError(
                f"{path}: arbitration net reads {cfg.features} features, this version {N_FEATURES}"
            )
        try:
            net = cls(cfg)
            net.load_state_dict(ck.state_dict)
        except (RuntimeError, TypeError, ValueError) as exc:
            raise CheckpointError(
                f"{path}: the arbitration net does not build from its config, or its weights "
                f"do not match ({exc})"
            ) from None
        net.eval()
        return net, trained_with


class StatefulArbiter:
    """Batch-N, one-step-at-a-time inference of an :class:`ArbitrationNet` in numpy.

    The LSTM cell and the head are evaluated from the network's weights in float64, with no
    torch call per step (a torch call per step costs far more than the arithmetic, and its
    thread pool competes with the rollout workers). It is the same function as the network
    run over the whole sequence (tested).
    """

    def __init__(self, net: ArbitrationNet) -> None:
        self.net = net
        sd = {k: v.detach().double().numpy() for k, v in net.state_dict().items()}
        self._wx = sd["lstm.weight_ih_l0"].T.copy()
        self._wh = sd["lstm.weight_hh_l0"].T.copy()
        self._b = sd["lstm.bias_ih_l0"] + sd["lstm.bias_hh_l0"]
        self._w1, self._b1 = sd["head.0.weight"].T.copy(), sd["head.0.bias"]
        self._w2, self._b2 = sd["head.2.weight"].T.copy(), sd["head.2.bias"]
        self.hidden = net.cfg.hidden
        self.h: np.ndarray | None = None
        self.c: np.ndarray | None = None

    def reset(self) -> None:
        self.h = self.c = None

    def step(self, features: np.ndarray) -> np.ndarray:
        """Alpha (N,) for one step of features (N, F)."""
        x = np.asarray(features, dtype=float)
        if x.ndim != 2 or x.shape[1] != self.net.cfg.features:
            raise InvalidCommandError(
                f"arbitration features: expected (N, {self.net.cfg.features}), got {x.shape}"
            )
        if self.h is None or self.h.shape[0] != len(x):
            self.h = np.zeros((len(x), self.hidden))
            self.c = np.zeros((len(x), self.hidden))
        hd = self.hidden
        z = x @ self._wx + self.h @ self._wh + self._b
        s = 1.0 / (1.0 + np.exp(-z))  # sigmoid of every gate sum; the g columns are not used
        self.c = s[:, hd : 2 * hd] * self.c + s[:, :hd] * np.tanh(z[:, 2 * hd : 3 * hd])
        self.h = s[:, 3 * hd :] * np.tanh(self.c)
        y = np.maximum(self.h @ self._w1 + self._b1, 0.0) @ self._w2 + self._b2
        return 1.0 / (1.0 + np.exp(-y[:, 0]))
