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
from sa_arm.policy.motion_shield import shield_near_, shield_np, shield_torch

KIND = "motion"
N_FEATURES = 6 + MAX_OBSTACLES * OBSTACLE_FEATURES
"""Input features: velocity, goal - position, position, 3 x [present, is_box, c - p, sx, sy]."""
INFER_CHUNK = 1024
"""Rows per MLP pass in :meth:`MotionNet.infer`: 1024 x 128 float32 activations (512 KiB) fit
the L2 cache; measured here, 4096 rows in one pass ran at 0.54 M states/s, in chunks of 1024 at
1.3 M states/s (MLP only, one thread)."""


@dataclass(frozen=True)
class MotionNetConfig:
    """Architecture of :class:`MotionNet`.

    Attributes:
        hidden: Widths of the hidden layers [-].
        activation: ``silu`` or ``relu``.
        shield: Apply the clearance shield (:mod:`sa_arm.policy.motion_shield`) to the output.
    """

    hidden: tuple[int, ...] = (128, 128, 128)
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


def motion_features_into(
    out: torch.Tensor,
    position: torch.Tensor,
    velocity: torch.Tensor,
    goal: torch.Tensor,
    obstacles: torch.Tensor,
) -> torch.Tensor:
    """:func:`motion_features` of states (B, 2) and obstacles (B, 3, 6) written into ``out``
    (B, N_FEATURES) (no autograd): the same float32 operations, without the concatenations.
    Returns ``out``."""
    out[:, 0:2] = velocity
    torch.sub(goal, position, out=out[:, 2:4])
    out[:, 4:6] = position
    obs = out[:, 6:].view(-1, MAX_OBSTACLES, OBSTACLE_FEATURES)
    present = obstacles[..., 0:1]
    torch.mul(obstacles, present, out=obs)  # kind, sx, sy times present; the rest overwritten
    obs[..., 0:1] = present
    rel = obs[..., 2:4]
    torch.sub(obstacles[..., 2:4], position[:, None, :], out=rel)
    rel.mul_(present)
    return out


class MotionNet(nn.Module):
    """MLP pi_r: (position, velocity, goal, obstacles) -> velocity command [m/s].

    Args:
        cfg: Architecture.
    """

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

    def _infer_layers(self) -> list[tuple[torch.Tensor, torch.Tensor]]:
        """:meth:`folded_layers` for :meth:`infer`, the last one transposed ((out, in) weight,
        (out, 1) bias); cached until a parameter or buffer is replaced or changed in place."""
        key = tuple((t.data_ptr(), t._version) for t in (*self.parameters(), *self.buffers()))
        cached = self.__dict__.get("_infer_cache")
        if cached is None or cached[0] != key:
            layers = self.folded_layers()
            w, b = layers[-1]
            layers[-1] = (w.t().contiguous(), b[:, None].contiguous())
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
    ) -> torch.Tensor:
        """Batched no-autograd :meth:`forward` for states (B, 2) and obstacles (B, 3, 6).

        The same function as :meth:`forward`, equal to float32 rounding (the normalisation is
        folded into the weights: differences ~1e-5 relative), evaluated faster:

        - features written in place into one (B, N_FEATURES) buffer
          (:func:`motion_features_into`);
        - the MLP ``chunk`` rows at a time into preallocated activation buffers (``chunk`` x
          width floats stay in the core's cache), ``addmm(out=)`` then in-place activation;
          the last layer (width -> 2) is computed transposed, (2, width) @ (width, chunk):
          ~9 us instead of ~45 us per 1024 rows with MKL on this machine;
        - the clearance shield only on the (row, obstacle) pairs near enough to act
          (:func:`~sa_arm.policy.motion_shield.shield_near_`, exactly
          :func:`~sa_arm.policy.motion_shield.shield_torch` there; the identity elsewhere).

        This is the path of ``motion.batch_states_per_s`` in ``sa-arm bench``.

        Returns:
            Velocity commands (B, 2) [m/s].

        Raises:
            InvalidCommandError: ``position`` is not (B, 2), or obstacles not (B, 3, 6).
        """
        if position.ndim != 2 or position.shape[-1] != 2:
            raise InvalidCommandError(
                f"position: expected shape (B, 2), got {tuple(position.shape)}"
            )
        check_obstacles(obstacles)
        layers = self._infer_layers()
        act = torch.nn.functional.silu if self.cfg.activation == "silu" else torch.relu_
        n = position.shape[0]
        dtype = position.dtype
        x = motion_features_into(
            torch.empty(n, N_FEATURES, dtype=dtype), position, velocity, goal, obstacles
        )
        rows = min(chunk, n)
        hidden = [torch.empty(rows, w.shape[1], dtype=dtype) for w, _ in layers[:-1]]
        w_out, b_out = layers[-1]
        u_t = torch.empty(w_out.shape[0], n, dtype=dtype)
        for i in range(0, n, chunk):
            h = x[i : i + chunk]
            m = h.shape[0]
            for (w, b), buf in zip(layers[:-1], hidden, strict=True):
                h = torch.addmm(b, h, w, out=buf[:m])
                if act is torch.relu_:
                    act(h)
                else:
                    act(h, inplace=True)
            torch.addmm(b_out, w_out, h.t(), out=u_t[:, i : i + m])
        u = u_t.t().contiguous()
        if self.cfg.shield:
            shield_near_(position, velocity, u, obstacles)
        return u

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
            sa_arm.errors.CheckpointError: not a motion checkpoint, another package version, or
                another architecture.
        """
        expected = {"net": cfg.to_dict()} if cfg is not None else None
        ckpt = load_checkpoint(path, KIND, expected)
        from sa_arm.errors import CheckpointError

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

    ``act`` accepts any leading batch dimensions; one state takes a few microseconds.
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
        self, position: Any, velocity: Any, goal: Any, obstacles: Any, check: bool = True
    ) -> np.ndarray:
        """Velocity command a_r (..., 2) [m/s] for states (..., 2) and obstacles (..., 3, 6).

        Raises:
            InvalidCommandError: NaN / inf input, or an obstacle encoding that is not (..., 3, 6).
        """
        p = np.asarray(position, dtype=float)
        v = np.asarray(velocity, dtype=float)
        g = np.asarray(goal, dtype=float)
        o = np.asarray(obstacles, dtype=float)
        check_obstacles(o)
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
        if self.shield:
            u = shield_np(p, v, u, o)
        return u

    @staticmethod
    def _features_one(p: np.ndarray, v: np.ndarray, g: np.ndarray, o: np.ndarray) -> np.ndarray:
        """:meth:`features` of one state, with fewer numpy calls (the batch-1 fast path)."""
        block = o * o[:, 0:1]
        block[:, 2:4] -= p * o[:, 0:1]
        return np.concatenate([v, g - p, p, block.ravel()])
