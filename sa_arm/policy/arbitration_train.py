"""Training the arbiter on labelled episodes: the paper's alpha MSE, or an action-space loss.

- ``alpha`` loss (the paper): mean squared error between the predicted alpha and the hindsight
  alpha (Eq. 3) over the valid steps.
- ``action`` loss (beyond the paper; possible because the graph is differentiable): the shared
  command is computed *through the blend* and compared with the hindsight action. With the
  geometric blend the speed is the person's, so the loss compares directions,
  ``|| a_s / |a_u| - a_h / |a_h| ||^2`` (= 2 (1 - cos) of the angle between them); with the
  linear blend it is ``|| a_s - a_h ||^2 / MAX_SPEED^2``. Steps where Eq. 3 is undefined are
  masked here too, so both losses see the same steps.

Training is full-episode BPTT with Adam, deterministic for a seed (one torch thread, seeded
shuffles), with a validation split by episode; the best validation epoch is kept.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import torch

from sa_arm.constants import MAX_SPEED
from sa_arm.policy.arbitration import ArbitrationNet
from sa_arm.policy.arbitration_data import LabelledEpisode, pad
from sa_arm.policy.blend import TORCH_BLENDS

LOSSES = ("alpha", "action")


@dataclass(frozen=True)
class ArbiterTraining:
    """Optimisation settings of one (re)training.

    Attributes:
        epochs: Passes over the data.
        batch: Episodes per batch.
        lr: Adam learning rate.
        weight_decay: Adam weight decay.
        loss: ``alpha`` (the paper's MSE on hindsight alpha) or ``action`` (through the blend).
        blend: ``geometric`` or ``linear``.
        valid_fraction: Episodes held out for validation.
        seed: Seed of initialisation and shuffles.
    """

    epochs: int = 60
    batch: int = 32
    lr: float = 3e-3
    weight_decay: float = 1e-5
    loss: str = "alpha"
    blend: str = "geometric"
    valid_fraction: float = 0.15
    seed: int = 0

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def loss_fn(
    net: ArbitrationNet, batch: dict[str, torch.Tensor], loss: str, blend: str
) -> torch.Tensor:
    """The masked training loss of one padded batch."""
    alpha, _ = net(batch["features"])
    mask = batch["mask"].to(alpha.dtype)
    count = mask.sum().clamp_min(1.0)
    if loss == "alpha":
        err = (alpha - batch["alpha"].to(alpha.dtype)) ** 2
        return (err * mask).sum() / count
    a_u = batch["a_u"].to(alpha.dtype)
    a_r = batch["a_r"].to(alpha.dtype)
    a_h = batch["a_h"].to(alpha.dtype)
    a_s = TORCH_BLENDS[blend](a_u, a_r, alpha)
    if blend == "geometric":
        nu = torch.linalg.norm(a_u, dim=-1, keepdim=True).clamp_min(1e-6)
        nh = torch.linalg.norm(a_h, dim=-1, keepdim=True).clamp_min(1e-6)
        err = ((a_s / nu - a_h / nh) ** 2).sum(-1)
    else:
        err = ((a_s - a_h) ** 2).sum(-1) / MAX_SPEED**2
    return (err * mask).sum() / count


def train_arbiter(
    episodes: list[LabelledEpisode],
    settings: ArbiterTraining,
    net: ArbitrationNet | None = None,
    progress: Any = None,
    validation: Sequence[bool] | None = None,
) -> tuple[ArbitrationNet, dict[str, Any]]:
    """Train (or warm-start ``net``) on labelled episodes; returns the net of the epoch with
    the lowest validation loss and a report.

    Args:
        validation: Which episodes are the validation set (one flag per episode). Give it when
            training is repeated on a growing dataset (aggregation rounds), so an episode stays
            on its side for good: a warm-started net is then never selected on episodes it
            trained on in an earlier round. ``None``: a random ``valid_fraction`` of the
            episodes (none when there are 4 or fewer), drawn with ``seed``.
    """
    if settings.loss not in LOSSES:
        raise ValueError(f"loss: expected one of {LOSSES}, got {settings.loss!r}")
    if not episodes:
        raise ValueError("train_arbiter: no episodes")
    if validation is not None and len(validation) != len(episodes):
        raise ValueError(
            f"validation: {len(validation)} flags for {len(episodes)} episodes (one each)"
        )
    torch.manual_seed(settings.seed)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    t0 = time.perf_counter()
    try:
        net = net or ArbitrationNet()
        rng = np.random.default_rng(settings.seed)
        if validation is None:
            order = rng.permutation(len(episodes))
            n_valid = (
                max(1, round(settings.valid_fraction * len(episodes))) if len(episodes) > 4 else 0
            )
            valid_idx, train_idx = order[:n_valid], order[n_valid:]
        else:
            flags = np.asarray(validation, dtype=bool)
            valid_idx, train_idx = np.flatnonzero(flags), np.flatnonzero(~flags)
            n_valid = len(valid_idx)
        valid = pad([episodes[i] for i in valid_idx]) if n_valid else None
        opt = torch.optim.Adam(net.parameters(), lr=settings.lr, weight_decay=settings.weight_decay)
        best = (math.inf, {k: v.clone() for k, v in net.state_dict().items()})
        history = []
        for epoch in range(settings.epochs):
            net.train()
            perm = rng.permutation(train_idx)
            total = 0.0
            for s in range(0, len(perm), settings.batch):
                batch = pad([episodes[i] for i in perm[s : s + settings.batch]])
                loss = loss_fn(net, batch, settings.loss, settings.blend)
                opt.zero_grad()
                loss.backward()
                torch.nn.utils.clip_grad_norm_(net.parameters(), 1.0)
                opt.step()
                total += float(loss.detach()) * len(batch["alpha"])
            net.eval()
            with torch.no_grad():
                v = float(loss_fn(net, valid, settings.loss, settings.blend)) if valid else total
            history.append({"epoch": epoch, "train": total / max(len(train_idx), 1), "valid": v})
            if v < best[0]:
                best = (v, {k: t.clone() for k, t in net.state_dict().items()})
            if progress is not None:
                progress(epoch, v)
        net.load_state_dict(best[1])
        net.eval()
    finally:
        torch.set_num_threads(threads)
    report = {
        "episodes": len(episodes),
        "train_episodes": len(train_idx),
        "valid_episodes": n_valid,
        "labelled_steps": int(sum(int(e.valid.sum()) for e in episodes)),
        "best_valid_loss": best[0],
        "seconds": time.perf_counter() - t0,
        "history": history,
        "settings": settings.to_dict(),
    }
    return net, report
