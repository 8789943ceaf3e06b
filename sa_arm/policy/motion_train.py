"""Training of the motion network on an expert dataset (supervised imitation of the optimizer).

The samples are every state ``(x_t, v_t)`` of every converged optimized trajectory, labelled
with the optimizer's command ``u_t``. Because the expert problems start at positions and
velocities drawn over the whole workspace (:mod:`sa_arm.expert.sampling`), the states cover
the state space rather than one tube around a nominal path (the paper's "regressed to the whole
state space"); each start is itself a perturbed state whose recovery the optimizer solved. The
tail of each trajectory resting at its goal is thinned out. Obstacle slots are randomly permuted
per sample (the encoding's order carries no meaning).

Validation holds out whole scenes (10 % by default), so its error measures generalisation to
obstacle layouts not seen in training. Training is deterministic for a seed.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from sa_arm.data import content_hash
from sa_arm.errors import DataFileError
from sa_arm.expert.dataset import load_expert_dataset
from sa_arm.policy.checkpoint import check_trained
from sa_arm.policy.motion import MotionNet, MotionNetConfig, motion_features


@dataclass(frozen=True)
class MotionTrainConfig:
    """``sa-arm train motion``: fit the motion network pi_r to expert trajectories.

    In Python: train_motion(config).

    Attributes:
        data: Expert dataset (HDF5, :mod:`sa_arm.expert.dataset`).
        extra_data: Further datasets in the same layout aggregated with it (e.g. relabelled
            on-policy states, :mod:`sa_arm.policy.motion_dagger`).
        out: Output checkpoint path.
        net: Architecture.
        epochs: Passes over the training samples [-].
        batch_size: Samples per step [-].
        lr: Peak learning rate of Adam (cosine decay to 1 % of it) [-].
        weight_decay: AdamW weight decay [-].
        val_fraction: Fraction of scenes held out for validation [-].
        seed: Seed of the split, initialisation and batches.
        threads: Torch intra-op threads (0: leave torch's default).
        progress: Show a progress bar.
    """

    data: str = "data/expert_open.h5"
    extra_data: tuple[str, ...] = ()
    out: str = "assets/checkpoints/motion_open.pt"
    net: MotionNetConfig = dataclasses.field(default_factory=MotionNetConfig)
    epochs: int = 40
    batch_size: int = 1024
    lr: float = 2e-3
    weight_decay: float = 1e-5
    val_fraction: float = 0.1
    seed: int = 0
    threads: int = 1
    progress: bool = True

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["net"] = self.net.to_dict()
        d["extra_data"] = list(self.extra_data)
        return d


REST_TOL = 1e-3
"""States closer than this to the goal [m] and slower than this [m/s] count as resting."""


def motion_samples(path: str) -> dict[str, np.ndarray]:
    """Flatten converged trajectories into (state, goal, obstacles) -> command samples.

    Returns:
        Arrays ``position, velocity, goal, command`` (M, 2), ``obstacles`` (M, 3, 6),
        ``scene`` (M,) and ``trajectory`` (M,).
    """
    ds = load_expert_dataset(path)
    a = ds.arrays
    keep = np.where(a["converged"])[0]
    pos = a["positions"][keep, :-1].astype(np.float64)
    vel = a["velocities"][keep, :-1].astype(np.float64)
    cmd = a["commands"][keep, :-1].astype(np.float64)
    goal = np.broadcast_to(a["goals"][keep, None, :], pos.shape)
    dist = np.linalg.norm(pos - goal, axis=-1)
    speed = np.linalg.norm(vel, axis=-1)
    resting = (dist < REST_TOL) & (speed < REST_TOL)
    # Keep the first resting state of each trajectory, drop the rest of its tail.
    first_rest = resting & (np.cumsum(resting, axis=1) == 1)
    mask = ~resting | first_rest
    n, t = pos.shape[:2]
    traj = np.broadcast_to(keep[:, None], (n, t))
    return {
        "position": pos[mask],
        "velocity": vel[mask],
        "goal": goal[mask],
        "command": cmd[mask],
        "obstacles": np.broadcast_to(a["obstacles"][keep, None], (n, t, 3, 6))[mask],
        "scene": np.broadcast_to(a["scene_index"][keep, None], (n, t))[mask],
        "trajectory": traj[mask],
    }


def _tensors(s: dict[str, np.ndarray], idx: np.ndarray) -> dict[str, torch.Tensor]:
    return {
        k: torch.as_tensor(np.ascontiguousarray(s[k][idx]), dtype=torch.float32)
        for k in ("position", "velocity", "goal", "command", "obstacles")
    }


def _angle_error_deg(
    pred: torch.Tensor, target: torch.Tensor, min_speed: float = 0.02
) -> np.ndarray:
    """Angle between predicted and expert commands [deg], where the expert moves."""
    keep = target.norm(dim=-1) > min_speed
    p, t = pred[keep], target[keep]
    cos = (p * t).sum(-1) / (p.norm(dim=-1) * t.norm(dim=-1)).clamp_min(1e-9)
    return torch.rad2deg(torch.acos(cos.clamp(-1.0, 1.0))).numpy()


def train_motion(cfg: MotionTrainConfig) -> dict[str, Any]:
    """Train a :class:`MotionNet` on ``cfg.data`` and write the checkpoint to ``cfg.out``.

    Returns:
        Summary: samples, epochs, seconds, final train / validation loss, validation median
        and 95th-percentile angle error [deg], and the checkpoint path.
    """
    from tqdm.auto import tqdm

    if cfg.threads:
        torch.set_num_threads(cfg.threads)
    torch.manual_seed(cfg.seed)
    rng = np.random.default_rng(cfg.seed)
    parts = [motion_samples(path) for path in (cfg.data, *cfg.extra_data)]
    for i, part in enumerate(parts):
        part["scene"] = part["scene"] + i * 10_000_000  # scenes of different files differ
    s = {k: np.concatenate([part[k] for part in parts]) for k in parts[0]}
    scenes = np.unique(s["scene"])
    if len(scenes) < 2:
        files = ", ".join(str(p) for p in (cfg.data, *cfg.extra_data))
        converged = sum(len(np.unique(part["trajectory"])) for part in parts)
        raise DataFileError(
            f"{files}: {len(scenes)} scene(s) with a converged trajectory ({converged} "
            "converged trajectories; only they are training samples); need at least 2, since "
            f"whole scenes are held out for validation (val_fraction {cfg.val_fraction})"
        )
    n_val = min(len(scenes) - 1, max(1, round(cfg.val_fraction * len(scenes))))
    val_scenes = rng.choice(scenes, size=n_val, replace=False)
    is_val = np.isin(s["scene"], val_scenes)
    train = _tensors(s, np.where(~is_val)[0])
    val = _tensors(s, np.where(is_val)[0])
    net = MotionNet(cfg.net)
    with torch.no_grad():
        feats = motion_features(
            train["position"], train["velocity"], train["goal"], train["obstacles"]
        )
        net.set_normalisation(feats, train["command"])
    n = len(train["command"])
    steps_per_epoch = math.ceil(n / cfg.batch_size)
    total = cfg.epochs * steps_per_epoch
    opt = torch.optim.AdamW(net.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    sched = torch.optim.lr_scheduler.LambdaLR(
        opt, lambda k: 0.01 + 0.99 * 0.5 * (1.0 + math.cos(math.pi * min(k / total, 1.0)))
    )
    gen = torch.Generator().manual_seed(cfg.seed)
    t0 = time.perf_counter()
    bar = tqdm(total=total, desc="train motion", disable=not cfg.progress, leave=False)
    train_loss = float("nan")
    for _ in range(cfg.epochs):
        perm = torch.randperm(n, generator=gen)
        running = 0.0
        for b in range(steps_per_epoch):
            idx = perm[b * cfg.batch_size : (b + 1) * cfg.batch_size]
            slots = torch.argsort(torch.rand(len(idx), 3, generator=gen), dim=1)
            obs = torch.gather(train["obstacles"][idx], 1, slots[..., None].expand(-1, -1, 6))
            pred = net(train["position"][idx], train["velocity"][idx], train["goal"][idx], obs)
            loss = (((pred - train["command"][idx]) / net.out_std) ** 2).mean()
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            sched.step()
            running += loss.item()
            bar.update(1)
        train_loss = running / steps_per_epoch
        bar.set_postfix(loss=f"{train_loss:.2e}")
    bar.close()
    net.eval()
    with torch.no_grad():
        pred = net(val["position"], val["velocity"], val["goal"], val["obstacles"])
        val_loss = float((((pred - val["command"]) / net.out_std) ** 2).mean())
        ang = _angle_error_deg(pred, val["command"])
    check_trained(cfg.out, train_loss)
    Path(cfg.out).parent.mkdir(parents=True, exist_ok=True)
    data_hash = content_hash(cfg.data)
    if cfg.extra_data:
        data_hash = "+".join([data_hash, *(content_hash(p) for p in cfg.extra_data)])
    net.save(cfg.out, cfg.to_dict(), data_hash)
    return {
        "checkpoint": str(cfg.out),
        "samples_train": n,
        "samples_val": len(val["command"]),
        "epochs": cfg.epochs,
        "seconds": round(time.perf_counter() - t0, 1),
        "train_loss": train_loss,
        "val_loss": val_loss,
        "val_angle_deg_median": float(np.median(ang)),
        "val_angle_deg_p95": float(np.percentile(ang, 95)),
    }
