"""The stateful intent predictor of live loops: a pure-numpy forward of :class:`IntentNet`.

One call of :meth:`IntentPredictor.step` advances N episodes by one step: LSTM cell, decoder,
softmax heatmap, per-object scores, window sum and goal (formulas in :mod:`sa_arm.policy.intent`).
It is numerically the same function as ``IntentNet`` run over the whole sequence, in the
network's own precision (float32 for trained checkpoints, float64 for a ``.double()`` net, as
in the exact tests), without a torch call per step. Batch 1, the live loops, has its own
kernel on preallocated buffers (:mod:`sa_arm.policy.intent_kernels`): ``intent.step_us``
against ``intent.torch_step_us`` (the same step in eager torch) in ``sa-arm bench``.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from sa_arm.constants import MAX_OBSTACLES, N_OBJECTS
from sa_arm.errors import CheckpointError, InvalidCommandError
from sa_arm.geometry import OBSTACLE_FEATURES
from sa_arm.policy.intent import (
    N_FEATURES,
    PER_OBJECT,
    SPEED_SOFTENING,
    IntentNet,
    axis_masks,
    check_features,
    check_grid,
    goal_and_confidence,
)
from sa_arm.policy.intent_kernels import OneEpisode, TapDeconv


def _fold_lstm(
    sd: dict[str, np.ndarray], prefix: str, mean: np.ndarray, std: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """An ``nn.LSTM``'s weights with the input normalisation folded in, gates pre-halved.

    ``sigmoid(z) = (1 + tanh(z / 2)) / 2``: the i, f, o gate columns are halved so that one
    ``tanh`` per step serves all four gates (:func:`_lstm_cell`).
    """
    wx = sd[f"{prefix}.weight_ih_l0"].T / std[:, None]
    wh = sd[f"{prefix}.weight_hh_l0"].T.copy()
    b = sd[f"{prefix}.bias_ih_l0"] + sd[f"{prefix}.bias_hh_l0"] - mean @ wx
    hd = wh.shape[0]
    scale = np.full(4 * hd, 0.5)
    scale[2 * hd : 3 * hd] = 1.0
    return wx * scale, wh * scale, b * scale


def _lstm_cell(z: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One LSTM step from the pre-halved gate sums ``z`` (..., 4 H): ``(h, c)``."""
    z = np.tanh(z)
    hd = c.shape[-1]
    s = 0.5 + 0.5 * z  # sigmoid of every gate sum; the cell-input columns (g) are not used
    c = s[..., hd : 2 * hd] * c + s[..., :hd] * z[..., 2 * hd : 3 * hd]
    return s[..., 3 * hd :] * np.tanh(c), c


def _goal_one(window: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`goal_and_confidence` of one episode's score window (k, 4), in Python floats.

    The same IEEE operations in the same order as ``goal_and_confidence(window[None].sum(1))``
    (sums over the steps, then over the objects, left to right; the first of equal maxima), so
    the same bits, without a dozen numpy calls on 4-element arrays. Non-finite sums take the
    numpy path, whose argmax and confidence are defined for NaN.
    """
    rows = window.tolist()
    sums = rows[0]
    for row in rows[1:]:
        sums = [a + b for a, b in zip(sums, row, strict=True)]
    total = sums[0]
    for score in sums[1:]:
        total += score
    if not math.isfinite(total):
        return goal_and_confidence(window.sum(0, keepdims=True))
    top = max(sums)
    conf = top / max(total, 1e-300) if total > 0 else 1.0 / N_OBJECTS
    return np.array([sums.index(top)]), np.array([conf])


DEFAULT_SIDE = 0.04
"""Object side assumed when a caller gives none [m] (the middle of the sampled range)."""


@dataclass
class IntentStep:
    """The intent of N episodes after one step.

    Attributes:
        scores: Per-object scores ``c`` (N, 4) (heatmap mass under each object).
        g_star: Predicted goal object (N,) (argmax of the window sums).
        confidence: Normalised window score of ``g_star`` (N,) in [1/4, 1].
        heatmap: Probabilities (N, G, G) (``ij`` indexing), if asked for.
    """

    scores: np.ndarray
    g_star: np.ndarray
    confidence: np.ndarray
    heatmap: np.ndarray | None = None


def _rows(value: Any, field: str, shape: tuple[int, ...], dtype: type = float) -> np.ndarray:
    """``value`` as an array of ``shape`` (-1: any rows), or an error naming ``field``.

    Raises:
        InvalidCommandError: not numeric, not of that shape, or (``dtype=int``) not whole
            numbers (NaN, inf or a fraction, which the cast would turn into another index).
    """
    try:
        rows: np.ndarray = np.asarray(value, dtype=float if dtype is int else dtype).reshape(shape)
    except (TypeError, ValueError):
        got = np.shape(value) if not isinstance(value, str) else "a str"
        want = tuple("N" if k == -1 else k for k in shape)
        raise InvalidCommandError(f"{field}: expected shape {want}, got {got}") from None
    if dtype is int:
        if not (np.isfinite(rows).all() and (rows == np.round(rows)).all()):
            raise InvalidCommandError(f"{field}: expected whole numbers, got {rows.tolist()}")
        return rows.astype(int)
    return rows


class IntentPredictor:
    """Stateful, batched intent inference (numpy) from an :class:`IntentNet`.

    Args:
        net: A trained network.
        window: ``k`` of ``g*`` [steps] (default: the one stored at training, else 5).
    """

    def __init__(self, net: IntentNet, window: int | None = None) -> None:
        self.net = net
        self.name = getattr(net, "name", "intent")
        self.grid = net.cfg.grid
        self.window = int(window if window is not None else getattr(net, "window", None) or 5)
        if self.window < 1:
            raise ValueError(f"window: expected at least 1 step, got {self.window}")
        # the network's own precision (float32 when trained, float64 for exact checks)
        self.dtype = np.dtype(np.float64 if net.fc.weight.dtype == torch.float64 else np.float32)
        sd = {k: v.detach().double().numpy() for k, v in net.state_dict().items()}
        wx, wh, b = _fold_lstm(sd, "lstm", sd["in_mean"], sd["in_std"])  # folded in float64
        self._wx, self._wh, self._b = self._cast(wx), self._cast(wh), self._cast(b)
        self.object_hidden = net.cfg.object_hidden
        self.mixture = net.cfg.mixture
        if self.object_hidden:
            wxo, who, bo = _fold_lstm(sd, "object_lstm", sd["object_mean"], sd["object_std"])
            self._who, self._bo = self._cast(who), self._cast(bo)
            # rows of the object's own features, and of the two speeds shared by every slot
            self._wxo_own = self._cast(wxo[:PER_OBJECT])
            self._wxo_speed = self._cast(wxo[PER_OBJECT:])
            self._wout = self._cast(sd["object_out.weight"][0])
            self._bout = float(sd["object_out.bias"][0])
        self._wfc = self._cast(sd["fc.weight"].T)
        self._bfc = self._cast(sd["fc.bias"])
        self._c0 = net.cfg.channels[0]
        self._base = net.base
        self._d1 = TapDeconv(self._cast(sd["deconv1.weight"]), sd["deconv1.bias"], net.base)
        self._d2 = TapDeconv(self._cast(sd["deconv2.weight"]), sd["deconv2.bias"], 2 * net.base)
        self._skip = net.beta is not None
        if self._skip:
            self._wb = self._cast(sd["beta.weight"].T)
            self._bb = self._cast(sd["beta.bias"])
        self._centres = sd["centres"]
        self._sigma = net.cfg.raster_sigma * net.cfg.workspace[0] / net.cfg.grid
        self.hidden = net.cfg.hidden
        self._one = OneEpisode(self)
        self.reset(1)

    def _cast(self, a: np.ndarray) -> np.ndarray:
        """``a`` as a contiguous array of the predictor's precision."""
        return np.ascontiguousarray(a, dtype=self.dtype)

    @classmethod
    def from_checkpoint(
        cls, path: str | os.PathLike[str], window: int | None = None
    ) -> IntentPredictor:
        """Load an ``intent`` checkpoint (see :meth:`IntentNet.load` for the errors)."""
        return cls(IntentNet.load(path), window)

    def check_scene(self, scene: Any) -> None:
        """Refuse a scene whose workspace, or a model whose grid, differs from this package's.

        Raises:
            CheckpointError: naming the model's and the scene's grid or workspace [m].
        """
        cfg = self.net.cfg
        check_grid(cfg.grid, cfg.workspace, f"intent model {self.name!r}")
        if not np.allclose(np.asarray(scene.workspace, dtype=float), cfg.workspace):
            raise CheckpointError(
                f"intent model {self.name!r}: heatmap covers a workspace of {cfg.workspace} m, "
                f"the scene's is {tuple(scene.workspace)} m"
            )

    def reset(self, n: int) -> None:
        """Start ``n`` episodes (zero LSTM state, empty score window).

        Raises:
            ValueError: ``n`` below 1.
        """
        if int(n) < 1:
            raise ValueError(f"n: expected at least 1 episode, got {n}")
        self.n = int(n)
        if self.n == 1:  # the one-episode kernel's own buffers
            self.h, self.c = self._one.reset()
        else:
            self.h = np.zeros((self.n, self.hidden), dtype=self.dtype)
            self.c = np.zeros((self.n, self.hidden), dtype=self.dtype)
        if self.n == 1 and self._one.objects is not None:
            self.h_o, self.c_o = self._one.objects.h, self._one.objects.c
        else:
            self.h_o = np.zeros((self.n * N_OBJECTS, self.object_hidden), dtype=self.dtype)
            self.c_o = np.zeros((self.n * N_OBJECTS, self.object_hidden), dtype=self.dtype)
        self._buf = np.zeros((self.n, self.window, N_OBJECTS))
        self.start = np.zeros((self.n, 2))
        self.t = 0
        self._mask_key: tuple[bytes, bytes, bytes] | None = None
        self._masks: tuple[np.ndarray, np.ndarray] = (np.zeros(0), np.zeros(0))
        self._rasters: tuple[np.ndarray, np.ndarray] | None = None

    def step(
        self,
        position: Any,
        velocity: Any,
        a_u: Any,
        objects: Any,
        place: Any,
        obstacles: Any | None = None,
        held: Any | None = None,
        object_sides: Any | None = None,
        return_heatmap: bool = False,
    ) -> IntentStep:
        """Advance every episode by one step (the first step after :meth:`reset` is the start).

        Args:
            position: Gripper positions (N, 2) [m].
            velocity: Gripper velocities (N, 2) [m/s].
            a_u: Operator commands (N, 2) [m/s].
            objects: Object centres (N, 4, 2) [m].
            place: Place locations (N, 2) [m].
            obstacles: Obstacle encodings (N, 3, 6) (default: none).
            held: Held object per episode (N,), -1 if none (default: none held).
            object_sides: Object sides (N, 4) [m] for the read-out (default 0.04 m).
            return_heatmap: Also return the (N, G, G) heatmap.

        Raises:
            InvalidCommandError: a batch other than :meth:`reset`'s, wrong shapes, NaN / inf.
        """
        p = _rows(position, "position", (-1, 2))
        n = len(p)
        if n != self.n:
            raise InvalidCommandError(f"position: {n} rows, but reset() started {self.n} episodes")
        obj = _rows(objects, "objects", (n, N_OBJECTS, 2))
        if obstacles is None:
            obs = np.zeros((n, MAX_OBSTACLES, OBSTACLE_FEATURES))
        else:
            obs = _rows(obstacles, "obstacles", (n, MAX_OBSTACLES, OBSTACLE_FEATURES))
        hl = np.full(n, -1) if held is None else _rows(held, "held", (n,), int)
        if self.t == 0:
            self.start = p.copy()
        place_ = _rows(place, "place", (n, 2))
        vel = _rows(velocity, "velocity", (n, 2))
        u = _rows(a_u, "a_u", (n, 2))
        sides = (
            np.full((n, N_OBJECTS), DEFAULT_SIDE)
            if object_sides is None
            else _rows(object_sides, "object_sides", (n, N_OBJECTS))
        )
        if hl.min() < -1 or hl.max() >= N_OBJECTS:
            raise InvalidCommandError(f"held: expected -1 (none) or 0..3, got {hl.tolist()}")
        key = (obj.tobytes(), sides.tobytes(), place_.tobytes())
        if key != self._mask_key and not (np.isfinite(sides).all() and (sides > 0).all()):
            raise InvalidCommandError(f"object_sides: expected finite sides > 0 m, got {sides}")
        if n == 1:
            row = self._features_row(p, vel, u, obj, place_, hl, obs)
            if key != self._mask_key:  # objects only move when held
                self._mask_key = key
                self._one.set_scene(obj, sides, place_)
            scores, heat = self._one.step(row, return_heatmap)
        else:
            x = self._cast(self._features(p, vel, u, obj, place_, hl, obs))
            if not math.isfinite(x.sum()):  # NaN or inf somewhere (or a sum past the range)
                check_features(x)  # names the problem
            if key != self._mask_key:
                mx, my = axis_masks(obj, sides, self.grid)
                self._mask_key, self._masks = key, (self._cast(mx), self._cast(my))
                self._rasters = self._goal_rasters(obj, place_) if self._skip else None
            heat = self._advance(x)
            mx, my = self._masks
            scores = ((mx @ heat) * my).sum(-1)
        slot = self.t % self.window
        self._buf[:, slot] = scores
        self.t += 1
        g, conf = _goal_one(self._buf[0]) if n == 1 else goal_and_confidence(self._buf.sum(1))
        return IntentStep(self._buf[:, slot].copy(), g, conf, heat if return_heatmap else None)

    @property
    def window_sums(self) -> np.ndarray:
        """Per-object scores summed over the last ``window`` steps (N, 4)."""
        return self._buf.sum(1)

    def step_view(self, obs: Any, a_u: Any, return_heatmap: bool = False) -> IntentStep:
        """:meth:`step` from a batched planar observation (a :class:`PlanarObservation`)."""
        return self.step(
            obs.position,
            obs.velocity,
            a_u,
            obs.objects,
            obs.place,
            obs.obstacles,
            obs.held,
            obs.object_sides,
            return_heatmap,
        )

    def _features(
        self,
        p: np.ndarray,
        v: np.ndarray,
        u: np.ndarray,
        obj: np.ndarray,
        place: np.ndarray,
        held: np.ndarray,
        obs: np.ndarray,
    ) -> np.ndarray:
        """:func:`intent_features` for (N, ...) rows, written out component by component."""
        n = len(p)
        if n == 1:
            return np.array([self._features_row(p, v, u, obj, place, held, obs)])
        x = np.empty((n, N_FEATURES))
        x[:, 0:2], x[:, 2:4], x[:, 4:6] = p, v, u
        rx = obj[:, :, 0] - p[:, 0:1]
        ry = obj[:, :, 1] - p[:, 1:2]
        d = np.sqrt(rx * rx + ry * ry)
        inv = 1.0 / (d + 1e-3)
        sv = np.sqrt(v[:, 0:1] ** 2 + v[:, 1:2] ** 2) + SPEED_SOFTENING
        su = np.sqrt(u[:, 0:1] ** 2 + u[:, 1:2] ** 2) + SPEED_SOFTENING
        sx = obj[:, :, 0] - self.start[:, 0:1]
        sy = obj[:, :, 1] - self.start[:, 1:2]
        per = x[:, 6 : 6 + PER_OBJECT * N_OBJECTS].reshape(n, N_OBJECTS, PER_OBJECT)
        per[:, :, 0], per[:, :, 1], per[:, :, 2] = rx, ry, d
        per[:, :, 3] = (rx * v[:, 0:1] + ry * v[:, 1:2]) * inv / sv
        per[:, :, 4] = (rx * u[:, 0:1] + ry * u[:, 1:2]) * inv / su
        per[:, :, 5] = np.sqrt(sx * sx + sy * sy) - d
        per[:, :, 6] = np.abs(rx * v[:, 1:2] - ry * v[:, 0:1]) / sv
        k = 6 + PER_OBJECT * N_OBJECTS
        x[:, k : k + 2] = place - p
        x[:, k + 2] = held >= 0
        present = obs[:, :, 0:1]
        o = obs * present
        o[:, :, 2:4] -= p[:, None] * present
        x[:, k + 3 :] = o.reshape(n, -1)
        return x

    def _features_row(
        self,
        p: np.ndarray,
        v: np.ndarray,
        u: np.ndarray,
        obj: np.ndarray,
        place: np.ndarray,
        held: np.ndarray,
        obs: np.ndarray,
    ) -> list[float]:
        """:meth:`_features` of one row in Python floats: the same IEEE operations in the same
        order (so the same bits, tested), without the cost of ~50 numpy calls on 1-row arrays."""
        (px, py), (vx, vy), (ux, uy) = p[0].tolist(), v[0].tolist(), u[0].tolist()
        qx, qy = self.start[0].tolist()
        sv = math.sqrt(vx * vx + vy * vy) + SPEED_SOFTENING
        su = math.sqrt(ux * ux + uy * uy) + SPEED_SOFTENING
        row = [px, py, vx, vy, ux, uy]
        for ox, oy in obj[0].tolist():
            rx, ry = ox - px, oy - py
            d = math.sqrt(rx * rx + ry * ry)
            inv = 1.0 / (d + 1e-3)
            sx, sy = ox - qx, oy - qy
            row += (
                rx,
                ry,
                d,
                (rx * vx + ry * vy) * inv / sv,
                (rx * ux + ry * uy) * inv / su,
                math.sqrt(sx * sx + sy * sy) - d,
                abs(rx * vy - ry * vx) / sv,
            )
        (gx, gy) = place[0].tolist()
        row += (gx - px, gy - py, float(held[0] >= 0))
        for ob in obs[0].tolist():
            present = ob[0]
            o = [c * present for c in ob]
            o[2] -= px * present
            o[3] -= py * present
            row += o
        return row

    def _goal_rasters(
        self, objects: np.ndarray, place: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The separable Gaussian rasters of the candidate goals: x and y factors (N, 5, G).

        Cached by :meth:`step` while the objects and the place location stay put; each
        normalised to unit sum for the mixture decoder.
        """
        ex, ey = self._raster_factors(np.concatenate([objects, place[:, None]], axis=1))
        return self._cast(ex), self._cast(ey)

    def _raster_factors(self, goals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Gaussian factors along x and y of goals (..., K, 2) [m]: (..., K, G); each of unit
        sum for the mixture decoder (its components have unit mass)."""
        ex = np.exp(-0.5 * ((self._centres[0] - goals[..., 0:1]) / self._sigma) ** 2)
        ey = np.exp(-0.5 * ((self._centres[1] - goals[..., 1:2]) / self._sigma) ** 2)
        if self.mixture:
            ex, ey = ex / ex.sum(-1, keepdims=True), ey / ey.sum(-1, keepdims=True)
        return ex, ey

    def _object_step(self, x: np.ndarray) -> np.ndarray:
        """Advance the object-wise LSTM on raw features (N, F): raster weights (N, 4)."""
        n = len(x)
        own = x[:, 6 : 6 + PER_OBJECT * N_OBJECTS].reshape(n * N_OBJECTS, PER_OBJECT)
        speeds = np.hypot(x[:, 2:5:2], x[:, 3:6:2])  # |v|, |a_u| (N, 2) [m/s]
        z = own @ self._wxo_own + self.h_o @ self._who
        z = z.reshape(n, N_OBJECTS, -1) + (speeds @ self._wxo_speed + self._bo)[:, None]
        self.h_o, self.c_o = _lstm_cell(z.reshape(n * N_OBJECTS, -1), self.c_o)
        return (self.h_o @ self._wout + self._bout).reshape(n, N_OBJECTS)

    def _mixture(
        self, free: np.ndarray, beta: np.ndarray, kx: np.ndarray, ky: np.ndarray
    ) -> np.ndarray:
        """The mixture decoder's probabilities (N, G, G) (:mod:`sa_arm.policy.intent`).

        ``kx``, ``ky``: the unit-mass raster factors (N, 5, G) of :meth:`_goal_rasters`.
        """
        pi = np.exp(beta - beta.max(1, keepdims=True))
        pi /= pi.sum(1, keepdims=True)
        flat = free.reshape(len(free), -1)
        e = np.exp(flat - flat.max(1, keepdims=True))
        e *= pi[:, -1:] / e.sum(1, keepdims=True)
        k = pi.shape[1] - 1
        return e.reshape(free.shape) + (pi[:, :k, None] * kx).transpose(0, 2, 1) @ ky

    def _advance(self, x: np.ndarray) -> np.ndarray:
        """LSTM cell + decoder + softmax: (N, F) features -> (N, G, G) probabilities (N > 1;
        one episode runs :class:`~sa_arm.policy.intent_kernels.OneEpisode`)."""
        h, self.c = _lstm_cell(x @ self._wx + self.h @ self._wh + self._b, self.c)
        self.h = h
        y = np.maximum(h @ self._wfc + self._bfc, 0.0)
        y = self._d1(y.reshape(len(h), self._c0, self._base, self._base))
        logits = self._d2(np.maximum(y, 0.0))[:, 0]
        if self._rasters is not None:
            ex, ey = self._rasters
            beta = h @ self._wb + self._bb
            if self.object_hidden:
                beta[:, :N_OBJECTS] += self._object_step(x)
            if self.mixture:
                return self._mixture(logits, beta, ex, ey)
            logits = logits + (beta[:, :, None] * ex).transpose(0, 2, 1) @ ey
        flat = logits.reshape(len(h), -1)
        e = np.exp(flat - flat.max(1, keepdims=True))
        return (e / e.sum(1, keepdims=True)).reshape(logits.shape)
