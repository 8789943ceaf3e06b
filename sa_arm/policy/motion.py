"""Motion generation pi_r(state, goal) -> a_r: an MLP that imitates the trajectory optimizer.

The paper (Sec. "Motion generation") regresses a multi-layer perceptron over the whole state
space to mimic a Gauss-Newton trajectory optimizer, and uses it twice: with the predicted goal
``g*`` for the robot's action ``a_r``, and with the true goal for the hindsight action ``a_h``.

Inputs are the gripper position [m] and velocity [m/s], the goal position [m], and obstacles in
the fixed (3, 6) encoding of :mod:`sa_arm.geometry`; the output is the velocity command [m/s]
that the optimizer would send to the planar world from that state. Features are expressed
relative to the gripper (goal and obstacle centres minus position) and normalised with
statistics of the training data kept in the module's buffers.

:class:`MotionNet` is a ``torch.nn.Module`` that broadcasts over any leading dimensions (time,
batch), for use inside the differentiable shared-control graph. :class:`MotionPolicy` is the
fast numpy inference wrapper (a pure-numpy forward pass from the same weights).
"""

from __future__ import annotations

import os
import threading
from collections import OrderedDict
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import torch
from scipy.special import expit
from torch import nn

from sa_arm.constants import MAX_OBSTACLES
from sa_arm.errors import InvalidCommandError
from sa_arm.geometry import OBSTACLE_FEATURES
from sa_arm.policy.checkpoint import load_checkpoint, save_checkpoint
from sa_arm.policy.motion_checkpoint import check_motion_state
from sa_arm.policy.motion_shield import shield_np, shield_planes_, shield_torch

KIND = "motion"
N_FEATURES = 6 + MAX_OBSTACLES * OBSTACLE_FEATURES
"""Input features: velocity, goal - position, position, 3 x [present, is_box, c - p, sx, sy]."""
INFER_CHUNK = 512
"""Columns per MLP pass in :meth:`MotionNet.infer`: the two (width + 1) x 512 float32 activation
buffers (2 x 258 KiB at width 128) and the weights stay in the core's 2 MiB L2. Measured here on
4096 states, whole infer, one thread, interleaved: with 3 x 128 hidden units chunks of 256 /
512 / 1024 / 2048 / 4096 ran at 0.89 / 1.01 / 0.97 / 0.89 / 0.73 M states/s; with the shipped
2 x 128, 1.53 / 1.63 / 1.55 / 1.46 / 1.36 M states/s (another core busy)."""


@dataclass(frozen=True)
class MotionNetConfig:
    """Architecture of :class:`MotionNet`.

    Attributes:
        hidden: Widths of the hidden layers [-]. The default 2 x 128 was chosen among 3 x 128,
            3 x 96, 2 x 128 and 3 x 64 on closed-loop rollouts in 2,000 scenes apart from the
            training and evaluation sets (``training/motion.md``, section 2c): the best success
            rate of the three narrower nets, at 1.5x the batched throughput of 3 x 128.
        activation: ``silu`` or ``relu``.
        shield: Apply the clearance shield (:mod:`sa_arm.policy.motion_shield`) to the output.
    """

    hidden: tuple[int, ...] = (128, 128)
    activation: str = "silu"
    shield: bool = True

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["hidden"] = list(self.hidden)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> MotionNetConfig:
        return cls(
            hidden=tuple(int(h) for h in d["hidden"]),
            activation=str(d["activation"]),
            shield=bool(d.get("shield", True)),
        )


def check_obstacles(obstacles: Any) -> None:
    """Refuse an obstacle encoding that is not (..., 3, 6): never truncate extra obstacles."""
    shape = tuple(obstacles.shape)
    if len(shape) < 2 or shape[-1] != OBSTACLE_FEATURES or shape[-2] != MAX_OBSTACLES:
        raise InvalidCommandError(
            f"obstacles: expected shape (..., {MAX_OBSTACLES}, {OBSTACLE_FEATURES}) (at most "
            f"{MAX_OBSTACLES} obstacles, empty slots zero), got {shape}"
        )


def motion_features(
    position: torch.Tensor, velocity: torch.Tensor, goal: torch.Tensor, obstacles: torch.Tensor
) -> torch.Tensor:
    """Raw input features (..., N_FEATURES) of the motion network (differentiable)."""
    check_obstacles(obstacles)
    present = obstacles[..., 0:1]
    rel = (obstacles[..., 2:4] - position[..., None, :]) * present
    kind = obstacles[..., 1:2] * present
    obs = torch.cat([present, kind, rel, obstacles[..., 4:6] * present], -1)
    return torch.cat([velocity, goal - position, position, obs.flatten(-2)], dim=-1)


def motion_features_planes(
    out: torch.Tensor,
    position: torch.Tensor,
    velocity: torch.Tensor,
    goal: torch.Tensor,
    obstacles: torch.Tensor,
) -> torch.Tensor:
    """:func:`motion_features` transposed, written into ``out`` (N_FEATURES, B) (no autograd):
    one contiguous row per feature, for states (2, B) [m], [m/s], [m] and obstacles (3, 6, B)
    in the same planar layout. The same float32 operations as :func:`motion_features` (equal
    bit for bit), on rows of B floats instead of rows of 2 or 6. Returns ``out``."""
    out[0:2] = velocity
    torch.sub(goal, position, out=out[2:4])
    out[4:6] = position
    obs = out[6:].view(MAX_OBSTACLES, OBSTACLE_FEATURES, -1)
    present = obstacles[:, 0:1]
    torch.mul(obstacles, present, out=obs)  # kind, sx, sy times present; the rest overwritten
    obs[:, 0:1] = present
    rel = obs[:, 2:4]
    torch.sub(obstacles[:, 2:4], position[None], out=rel)
    rel.mul_(present)
    return out


_WORK: OrderedDict[tuple[Any, ...], tuple[torch.Tensor, ...]] = OrderedDict()
_WORK_ENTRIES = 4
"""Work-buffer sets :meth:`MotionNet.infer` keeps (the most recently used)."""
_WORK_LOCK = threading.Lock()


def _work_buffers(
    n: int, cols: int, width: int, out: int, dtype: torch.dtype
) -> tuple[torch.Tensor, torch.Tensor, list[torch.Tensor], torch.Tensor]:
    """Work buffers of one :meth:`MotionNet.infer` pass over ``n`` rows, reused across calls
    of the same size on the same thread (a fresh ~1.3 MB per 4096-row call costs page faults
    that were ~5 % of the pass here): obstacle planes (6, 3, n), the feature / ones / p / v
    planes (N_FEATURES + 5, n), two activation buffers of ``(width + 1) * cols`` floats (layer
    k reads one and writes the other, each with a row of ones under the activations for the
    next layer's bias), and the output planes (out, n). Every element is written before it is
    read in each pass."""
    key = (threading.get_ident(), n, cols, width, out, dtype)
    with _WORK_LOCK:
        bufs = _WORK.get(key)
        if bufs is None:
            bufs = (
                torch.empty(OBSTACLE_FEATURES, MAX_OBSTACLES, n, dtype=dtype),
                torch.empty(N_FEATURES + 5, n, dtype=dtype),
                torch.empty((width + 1) * cols, dtype=dtype),
                torch.empty((width + 1) * cols, dtype=dtype),
                torch.empty(out, n, dtype=dtype),
            )
            _WORK[key] = bufs
            while len(_WORK) > _WORK_ENTRIES:
                _WORK.popitem(last=False)
        else:
            _WORK.move_to_end(key)
    return bufs[0], bufs[1], [bufs[2], bufs[3]], bufs[4]


_BACKGROUND: list[ThreadPoolExecutor] = []


def _after_fork_in_child() -> None:
    """A forked child has no threads: it starts its own background thread on use, and gets
    a fresh work-buffer lock (another thread may have held the parent's at the fork)."""
    global _WORK_LOCK
    _BACKGROUND.clear()
    _WORK.clear()
    _WORK_LOCK = threading.Lock()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_after_fork_in_child)


def _background() -> ThreadPoolExecutor:
    """The one background thread of ``MotionNet.infer(workers=2)``, started on first use."""
    if not _BACKGROUND:
        _BACKGROUND.append(ThreadPoolExecutor(1, thread_name_prefix="motion-infer"))
    return _BACKGROUND[0]


class MotionNet(nn.Module):
    """MLP pi_r: (position, velocity, goal, obstacles) -> velocity command [m/s].

    Args:
        cfg: Architecture.
    """

    in_mean: torch.Tensor
    in_std: torch.Tensor
    out_std: torch.Tensor

    def __init__(self, cfg: MotionNetConfig | None = None) -> None:
        super().__init__()
        self.cfg = cfg or MotionNetConfig()
        act = {"silu": nn.SiLU, "relu": nn.ReLU}[self.cfg.activation]
        layers: list[nn.Module] = []
        width = N_FEATURES
        for h in self.cfg.hidden:
            layers += [nn.Linear(width, h), act()]
            width = h
        layers.append(nn.Linear(width, 2))
        self.mlp = nn.Sequential(*layers)
        self.register_buffer("in_mean", torch.zeros(N_FEATURES))
        self.register_buffer("in_std", torch.ones(N_FEATURES))
        self.register_buffer("out_std", torch.ones(2))

    def set_normalisation(self, features: torch.Tensor, targets: torch.Tensor) -> None:
        """Set input mean / std and output scale from training features and targets."""
        self.in_mean.copy_(features.mean(0))
        self.in_std.copy_(features.std(0).clamp_min(1e-3))
        self.out_std.copy_(targets.std(0).clamp_min(1e-3))

    def forward_features(self, features: torch.Tensor) -> torch.Tensor:
        return self.mlp((features - self.in_mean) / self.in_std) * self.out_std

    def forward(
        self,
        position: torch.Tensor,
        velocity: torch.Tensor,
        goal: torch.Tensor,
        obstacles: torch.Tensor,
    ) -> torch.Tensor:
        """Velocity command (..., 2) [m/s]; inputs (..., 2) [m], [m/s], [m] and (..., 3, 6)."""
        u = self.forward_features(motion_features(position, velocity, goal, obstacles))
        if self.cfg.shield:
            u = shield_torch(position, velocity, u, obstacles)
        return u

    def folded_layers(self) -> list[tuple[torch.Tensor, torch.Tensor]]:
        """(W^T, b) of each linear layer, the input normalisation folded into the first and
        the output scale into the last, so ``h <- act(h @ W^T + b)`` is the whole MLP."""
        lin = [m for m in self.mlp if isinstance(m, nn.Linear)]
        layers = [(m.weight.detach().t().contiguous(), m.bias.detach().clone()) for m in lin]
        w0, b0 = layers[0]
        layers[0] = (w0 / self.in_std[:, None], b0 - (self.in_mean / self.in_std) @ w0)
        wl, bl = layers[-1]
        layers[-1] = (wl * self.out_std, bl * self.out_std)
        return layers

    def _infer_layers(self) -> list[torch.Tensor]:
        """:meth:`folded_layers` transposed for :meth:`infer`, each bias as the weight of a row
        of ones appended to the layer's input: ``[W | b]`` (out, in + 1); cached until a
        parameter or buffer is replaced or changed in place."""
        key = tuple((t.data_ptr(), t._version) for t in (*self.parameters(), *self.buffers()))
        cached = self.__dict__.get("_infer_cache")
        if cached is None or cached[0] != key:
            layers = [torch.cat([w.t(), b[:, None]], 1) for w, b in self.folded_layers()]
            cached = (key, layers)
            self.__dict__["_infer_cache"] = cached
        return cached[1]

    @torch.inference_mode()
    def infer(
        self,
        position: torch.Tensor,
        velocity: torch.Tensor,
        goal: torch.Tensor,
        obstacles: torch.Tensor,
        chunk: int = INFER_CHUNK,
        workers: int = 1,
    ) -> torch.Tensor:
        """Batched no-autograd :meth:`forward` for states (B, 2) and obstacles (B, 3, 6).

        The same function as :meth:`forward`, equal to float32 rounding (the normalisation is
        folded into the weights: differences ~1e-5 relative), evaluated faster in a planar
        layout, one contiguous row of B floats per feature / unit (torch ops on rows of 2 or
        6 floats, or broadcast over them, cost 10-90 us per 4096 rows here, on rows of B ~2):

        - obstacles transposed once to (6, 3, B), features written into one (N_FEATURES, B)
          buffer (:func:`motion_features_planes`, bit-identical to :func:`motion_features`);
        - the MLP transposed, ``h <- act(W h + b)`` with h (width, ``chunk``), ``chunk``
          columns at a time into two preallocated buffers (they stay in the core's cache),
          ``mm(out=)`` with each bias folded in as the weight of a row of ones under the
          input (no bias copy per call), then in-place activation; the last layer lands in
          (2, B);
        - the clearance shield only on the (obstacle, row) pairs near enough to act
          (:func:`~sa_arm.policy.motion_shield.shield_planes_`, the formulas of
          :func:`~sa_arm.policy.motion_shield.shield_torch`; the identity elsewhere).

        With ``workers`` = 2 the batch is cut in two halves, the second evaluated by a
        background Python thread (torch releases the GIL inside its ops) while the calling
        thread does the first, so the pass uses two cores; each worker uses the process's
        torch intra-op threads. This is the path of ``motion.batch_states_per_s`` in
        ``sa-arm bench``.

        Returns:
            Velocity commands (B, 2) [m/s].

        Raises:
            InvalidCommandError: ``position`` is not (B, 2), or obstacles not (B, 3, 6), or
                ``workers`` not 1 or 2.
        """
        if position.ndim != 2 or position.shape[-1] != 2:
            raise InvalidCommandError(
                f"position: expected shape (B, 2), got {tuple(position.shape)}"
            )
        check_obstacles(obstacles)
        if workers not in (1, 2):
            raise InvalidCommandError(f"workers: expected 1 or 2, got {workers}")
        n = position.shape[0]
        u = torch.empty(n, 2, dtype=position.dtype)
        if workers == 1 or n < 2 * chunk:
            self._infer_into(u, position, velocity, goal, obstacles, chunk)
            return u
        half = slice(n // 2, n)
        future = _background().submit(
            self._infer_into,
            u[half],
            position[half],
            velocity[half],
            goal[half],
            obstacles[half],
            chunk,
        )
        first = slice(0, n // 2)
        self._infer_into(
            u[first], position[first], velocity[first], goal[first], obstacles[first], chunk
        )
        future.result()
        return u

    @torch.inference_mode()
    def _infer_into(
        self,
        u: torch.Tensor,
        position: torch.Tensor,
        velocity: torch.Tensor,
        goal: torch.Tensor,
        obstacles: torch.Tensor,
        chunk: int,
    ) -> None:
        """The pass of :meth:`infer` on one block of rows, commands written into ``u`` (B, 2)."""
        layers = self._infer_layers()
        relu = self.cfg.activation != "silu"
        n = position.shape[0]
        dtype = position.dtype
        cols = min(chunk, n)
        width = max(w.shape[0] for w in layers[:-1])
        w_out = layers[-1]
        o_t, x, hidden, u_t = _work_buffers(n, cols, width, w_out.shape[0], dtype)
        o_t.copy_(obstacles.permute(2, 1, 0))  # (6, 3, B)
        x[N_FEATURES] = 1.0
        x[N_FEATURES + 1 : N_FEATURES + 3] = position.t()
        x[N_FEATURES + 3 :] = velocity.t()
        p_t, v_t = x[N_FEATURES + 1 : N_FEATURES + 3], x[N_FEATURES + 3 :]
        motion_features_planes(x[:N_FEATURES], p_t, v_t, goal.t(), o_t.transpose(0, 1))
        ones_set: list[tuple[int, int] | None] = [None, None]  # (rows, m) of each ones row
        for i in range(0, n, chunk):
            h = x[: N_FEATURES + 1, i : i + chunk]
            m = h.shape[1]
            for k, w in enumerate(layers[:-1]):
                buf = hidden[k % 2][: (w.shape[0] + 1) * m].view(-1, m)
                if ones_set[k % 2] != (w.shape[0], m):  # mm writes only buf[:-1]
                    buf[-1] = 1.0
                    ones_set[k % 2] = (w.shape[0], m)
                h = torch.mm(w, h, out=buf[:-1])
                if relu:
                    h.relu_()
                else:
                    nn.functional.silu(h, inplace=True)
                h = buf
            torch.mm(w_out, h, out=u_t[:, i : i + m])
        if self.cfg.shield:
            shield_planes_(p_t, v_t, u_t, o_t)
        u.copy_(u_t.t())

    # --- checkpoints --------------------------------------------------------------------
    def save(
        self, path: str | os.PathLike[str], train_config: dict[str, Any], data_hash: str
    ) -> None:
        """Write this network as a ``motion`` checkpoint."""
        config = {"net": self.cfg.to_dict(), "train": train_config}
        save_checkpoint(path, KIND, config, self.state_dict(), {}, data_hash)

    @classmethod
    def load(cls, path: str | os.PathLike[str], cfg: MotionNetConfig | None = None) -> MotionNet:
        """Load a ``motion`` checkpoint; with ``cfg``, refuse one of another architecture.

        Raises:
            sa_arm.errors.CheckpointError: not a motion checkpoint, another package version,
                another architecture, another input width (another obstacle encoding), or a
                normalisation SD <= 0 (:mod:`sa_arm.policy.motion_checkpoint`).
        """
        expected = {"net": cfg.to_dict()} if cfg is not None else None
        ckpt = load_checkpoint(path, KIND, expected)
        from sa_arm.errors import CheckpointError

        check_motion_state(path, ckpt.state_dict, N_FEATURES)
        try:
            net = cls(MotionNetConfig.from_dict(ckpt.config["net"]))
            net.load_state_dict(ckpt.state_dict)
        except (KeyError, TypeError, ValueError, RuntimeError) as exc:
            raise CheckpointError(
                f"{path}: weights do not fit the stored architecture ({exc})"
            ) from None
        net.eval()
        return net


class MotionPolicy:
    """Fast numpy inference of a :class:`MotionNet` (no autograd, no torch call per step).

    ``act`` accepts any leading batch dimensions; one state takes about 30 us (``motion.infer_us``
    of ``sa-arm bench``: 27.8 us median on 2026-12-17).
    """

    def __init__(self, net: MotionNet) -> None:
        self.net = net
        lin = [m for m in net.mlp if isinstance(m, nn.Linear)]
        self._w = [m.weight.detach().double().numpy().T.copy() for m in lin]
        self._b = [m.bias.detach().double().numpy().copy() for m in lin]
        # float32 weights (batch-1 matmuls are twice as fast; the commands need ~1e-6 m/s).
        self._mean = net.in_mean.double().numpy()
        self._inv_std = 1.0 / net.in_std.double().numpy()
        self._out = net.out_std.double().numpy()
        # Fold the input normalisation into the first layer, the output scale into the last.
        self._w[0] = self._w[0] * self._inv_std[:, None]
        self._b[0] = self._b[0] - self._mean @ self._w[0]
        self._w[-1] = self._w[-1] * self._out[None, :]
        self._b[-1] = self._b[-1] * self._out
        self._w = [np.ascontiguousarray(w, dtype=np.float32) for w in self._w]
        self._b = [np.ascontiguousarray(b, dtype=np.float32) for b in self._b]
        self._silu = net.cfg.activation == "silu"
        self.shield = net.cfg.shield

    @classmethod
    def from_checkpoint(cls, path: str | os.PathLike[str]) -> MotionPolicy:
        return cls(MotionNet.load(path))

    @staticmethod
    def features(
        position: np.ndarray, velocity: np.ndarray, goal: np.ndarray, obstacles: np.ndarray
    ) -> np.ndarray:
        """Raw features (..., N_FEATURES) in numpy; mirrors :func:`motion_features`."""
        check_obstacles(obstacles)
        present = obstacles[..., 0:1]
        rel = (obstacles[..., 2:4] - position[..., None, :]) * present
        obs = np.concatenate(
            [present, obstacles[..., 1:2] * present, rel, obstacles[..., 4:6] * present], -1
        )
        shape = (*obs.shape[:-2], MAX_OBSTACLES * OBSTACLE_FEATURES)
        return np.concatenate([velocity, goal - position, position, obs.reshape(shape)], axis=-1)

    def act(
        self,
        position: Any,
        velocity: Any,
        goal: Any,
        obstacles: Any,
        check: bool = True,
        shield: bool | None = None,
    ) -> np.ndarray:
        """Velocity command a_r (..., 2) [m/s] for states (..., 2) and obstacles (..., 3, 6).

        ``shield`` overrides the network's configured clearance shield (False: the network's
        own command, as the deadlock rescue reads it).

        Raises:
            InvalidCommandError: NaN / inf input, or an obstacle encoding that is not (..., 3, 6).
        """
        p = np.asarray(position, dtype=float)
        v = np.asarray(velocity, dtype=float)
        g = np.asarray(goal, dtype=float)
        o = np.asarray(obstacles, dtype=float)
        check_obstacles(o)
        if p.shape == v.shape == g.shape == (1, 2) and o.shape[0] == 1 and o.ndim == 3:
            # A batch of one (the live loops): the one-state path, 4-5x faster here; equal to
            # the batched path to float32 rounding (within ~3e-6 m/s: vector-matrix products).
            return self.act(p[0], v[0], g[0], o[0], check, shield)[None]
        if p.shape == (2,) and v.shape == (2,) and g.shape == (2,) and o.ndim == 2:
            x = self._features_one(p, v, g, o)
        else:
            lead = np.broadcast_shapes(p.shape[:-1], v.shape[:-1], g.shape[:-1], o.shape[:-2])
            x = self.features(
                np.broadcast_to(p, (*lead, 2)),
                np.broadcast_to(v, (*lead, 2)),
                np.broadcast_to(g, (*lead, 2)),
                np.broadcast_to(o, (*lead, MAX_OBSTACLES, OBSTACLE_FEATURES)),
            )
        if check and not np.isfinite(x).all():
            # NaN / inf in any input reaches the features (absent slots multiply by 0 -> NaN).
            bad = [
                name
                for name, a in (("position", p), ("velocity", v), ("goal", g), ("obstacles", o))
                if not np.isfinite(a).all()
            ]
            raise InvalidCommandError(f"{', '.join(bad)}: contains NaN or inf")
        x = x.astype(np.float32)
        n = len(self._w)
        for i in range(n):
            x = x @ self._w[i]
            x += self._b[i]
            if i < n - 1:
                x = x * expit(x) if self._silu else np.maximum(x, 0.0)
        u = x.astype(float)
        if self.shield if shield is None else shield:
            u = shield_np(p, v, u, o)
        return u

    @staticmethod
    def _features_one(p: np.ndarray, v: np.ndarray, g: np.ndarray, o: np.ndarray) -> np.ndarray:
        """:meth:`features` of one state, with fewer numpy calls (the batch-1 fast path)."""
        block = o * o[:, 0:1]
        block[:, 2:4] -= p * o[:, 0:1]
        return np.concatenate([v, g - p, p, block.ravel()])
