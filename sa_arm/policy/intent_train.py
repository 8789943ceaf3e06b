"""Training of the intent network on direct-control episodes (the paper: 19 people, ~1400 runs).

**Target.** The true current goal as a heatmap: a normalised Gaussian blob of SD
``target_sigma`` (1 cell, 14.3 mm) centred on ``goal_position`` (the target object during reach
and grasp, the place location from the carry on),
``q(i, j) ~ exp(-|x_ij - g|^2 / (2 sigma^2))``. The loss is the cross-entropy
``-sum_ij q(i, j) log softmax(logits)_ij`` averaged over valid steps. A blob rather than the one
cell under the goal: a prediction one cell off is then penalised less than one on another
object, and most of its mass still lies under the object, where :func:`read_scores` reads it.
A second term (weight ``score_weight``) trains the read-out itself: in reach steps,
``-log(c_target / sum_i c_i)`` of the object scores.

**Augmentation.** Object slots (and obstacle slots) are permuted per sequence each epoch: the
slot order means nothing, and the spatial target does not depend on it.

**Mirror augmentation** (``mirror``). The scene distribution and the person model are symmetric
under the reflection ``x -> W - x`` of the workspace (start, objects and place are sampled
over x ranges centred on ``W / 2``, obstacles likewise, and the participant has no handedness),
so each sequence is reflected with probability 1/2 per epoch: positions, objects, place and
obstacle centres map to ``W - x``, velocities and commands to ``-x``; the target blob follows.

**Assisted episodes** (``assisted``). Under assistance the gripper moves partly on the robot's
command, toward the predicted goal ``g*``; a model trained only on direct control reads that
motion as the person's and grows confident in its own guess (the feedback loop behind
``goal_error_reach`` in :mod:`sa_arm.evaluation`). Shared-control episodes of the training
participants (``sa-arm collect --mode linear-aggressive --intent ...``), with the same true-goal
target, can be added to the direct-control data; with ``init`` (warm start from a checkpoint,
keeping its input normalisation) this is one DAgger round for the intent model: the states come
from the model's own assistance, the labels from hindsight (the true goal).

**Validation.** Whole participants are held out (``val_participants`` of the 19), so the
validation accuracy measures generalisation to new people, as the evaluation on the held-out
split does. Training is deterministic for a seed (fixed threads, seeded generators).
"""

from __future__ import annotations

import dataclasses
import hashlib
import logging
import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from sa_arm.constants import INTENT_GRID, WORKSPACE_SIZE
from sa_arm.data import content_hash
from sa_arm.errors import CheckpointError, DataFileError
from sa_arm.policy.checkpoint import check_trained
from sa_arm.policy.intent import (
    N_OBJECTS,
    IntentNet,
    IntentNetConfig,
    intent_features,
    read_scores,
)
from sa_arm.policy.intent_data import (
    IntentSequences,
    concat_sequences,
    episode_modes,
    load_sequences,
)
from sa_arm.policy.intent_metrics import intent_metrics
from sa_arm.worlds.base import Phase


@dataclass(frozen=True)
class IntentTrainConfig:
    """``sa-arm train intent``: fit the intent network to direct-control episodes.

    The defaults reproduce the shipped intent.pt. In Python: train_intent(config).

    Attributes:
        data: Direct-control episode file (``sa-arm collect --mode direct``).
        assisted: Comma-separated shared-control episode files of the same participants, added
            to the training episodes (module docstring); the validation participants' episodes
            in them are left out, so validation stays on direct control ("": none).
        init: Warm-start checkpoint of the same architecture; its input normalisation is kept
            ("": a fresh initialisation).
        out: Output checkpoint.
        name: Model name stored in the checkpoint (reported by ``evaluate-intent``).
        net: Architecture; its grid and workspace must be the scenes' (28 cells over
            0.4 m x 0.4 m): every consumer refuses an intent checkpoint of another one.
        epochs: Passes over the training episodes [-].
        batch_size: Episodes per step [-].
        lr: Peak Adam learning rate (cosine decay to 2 % of it) [-].
        weight_decay: AdamW weight decay [-].
        target_sigma: SD of the Gaussian target blob [cells].
        decode_fraction: Fraction of each batch's valid steps decoded into heatmaps and scored
            (a random subset; the LSTM runs over every step). Neighbouring steps are nearly
            the same sample, so this saves decoder time at little cost [-].
        score_weight: Weight of the read-out term of the loss (:func:`heatmap_loss`) [-].
        window: ``k`` of the goal prediction, stored for the predictor [steps]; 0 chooses it
            from :data:`WINDOW_CHOICES` by the mean validation accuracy over the reach fractions.
        val_participants: Training participants held out for validation [-] (episodes of one
            unnamed operator: a tenth of the episodes, :func:`split_participants`).
        mirror: Reflect each sequence about the workspace's vertical midline with
            probability 1/2 per epoch (module docstring).
        shift: Translate each sequence (gripper, objects, place, obstacles and goal) by an
            offset drawn uniformly from ``[-shift, shift]^2`` per epoch [m] (0: off).
        seed: Seed of the split, initialisation, batches and augmentation.
        threads: Torch intra-op threads (1: the 2 cores are shared; 2 oversubscribe under load;
            0: leave torch's default) [-].
        max_episodes: Use only the first episodes (0: all) (small test runs).
        progress: Show a progress bar.
    """

    data: str = "data/direct_open.h5"
    assisted: str = ""
    init: str = ""
    out: str = "assets/checkpoints/intent.pt"
    name: str = "intent"
    net: IntentNetConfig = dataclasses.field(default_factory=IntentNetConfig)
    epochs: int = 40
    batch_size: int = 16
    lr: float = 2e-3
    weight_decay: float = 1e-5
    target_sigma: float = 1.0
    decode_fraction: float = 0.25
    score_weight: float = 1.0
    window: int = 0
    val_participants: int = 2
    mirror: bool = False
    shift: float = 0.0
    seed: int = 0
    threads: int = 1
    max_episodes: int = 0
    progress: bool = True

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["net"] = self.net.to_dict()
        return d


WINDOW_CHOICES: tuple[int, ...] = (1, 3, 5, 10)
"""Candidate ``k`` [steps] when the window is chosen on validation."""


class _Batch:
    """Torch tensors of a batch of sequences, cropped to its longest episode."""

    def __init__(
        self,
        s: IntentSequences,
        rows: np.ndarray,
        gen: np.random.Generator | None,
        mirror: bool = False,
        shift: float = 0.0,
    ):
        t = int(s.lengths[rows].max())
        objects = s.objects[rows, :t]
        sides = s.sides[rows]
        obstacles = s.obstacles[rows]
        goal_index = s.goal_index[rows, :t]
        if gen is not None:  # slot permutation (augmentation)
            perm = np.argsort(gen.random((len(rows), N_OBJECTS)), axis=1)
            slot_of = np.argsort(perm, axis=1)  # new slot of each old object
            goal_index = np.where(
                goal_index < N_OBJECTS,
                np.take_along_axis(slot_of, np.minimum(goal_index, 3), 1),
                goal_index,
            )
            objects = np.take_along_axis(objects, perm[:, None, :, None], axis=2)
            sides = np.take_along_axis(sides, perm, axis=1)
            operm = np.argsort(gen.random(obstacles.shape[:2]), axis=1)
            obstacles = np.take_along_axis(obstacles, operm[..., None], axis=1)
        pos = s.position[rows, :t]
        vel = s.velocity[rows, :t]
        a_u = s.a_u[rows, :t]
        place = s.place[rows]
        goal_position = s.goal_position[rows, :t]
        if gen is not None and mirror:
            flip = gen.random(len(rows)) < 0.5
            width = WORKSPACE_SIZE[0]
            pos, vel, a_u = _reflect(pos, flip, width), _reflect(vel, flip), _reflect(a_u, flip)
            objects = _reflect(objects, flip, width)
            place = _reflect(place, flip, width)
            goal_position = _reflect(goal_position, flip, width)
            obstacles = obstacles.copy()
            centre_x = obstacles[..., 2]
            obstacles[..., 2] = np.where(
                flip[:, None] & (obstacles[..., 0] > 0.5), width - centre_x, centre_x
            )
        if gen is not None and shift > 0:
            d = gen.uniform(-shift, shift, (len(rows), 2))
            pos, place = pos + d[:, None], place + d
            objects = objects + d[:, None, None]
            goal_position = goal_position + d[:, None]
            obstacles = obstacles.copy()
            obstacles[..., 2:4] += d[:, None] * (obstacles[..., 0:1] > 0.5)
        place = np.broadcast_to(place[:, None], pos.shape)
        obs_t = np.broadcast_to(obstacles[:, None], (len(rows), t, *obstacles.shape[1:]))
        start = np.broadcast_to(pos[:, :1], pos.shape)
        feats = intent_features(
            pos,
            vel,
            a_u,
            objects,
            place,
            s.held[rows, :t],
            obs_t,
            start,
        )
        goals = np.concatenate([objects, place[:, :, None]], axis=2)
        f32 = torch.float32
        self.features = torch.as_tensor(feats, dtype=f32)
        self.goals = torch.as_tensor(goals, dtype=f32)
        self.objects = torch.as_tensor(objects, dtype=f32)
        self.sides = torch.as_tensor(np.repeat(sides[:, None], t, axis=1), dtype=f32)
        self.mask = torch.as_tensor(s.mask[rows, :t])
        self.reach = torch.as_tensor(s.phase[rows, :t] == int(Phase.REACH)) & self.mask
        self.goal_position = torch.as_tensor(goal_position, dtype=f32)
        self.goal_index = torch.as_tensor(goal_index)


def _reflect(a: np.ndarray, flip: np.ndarray, width: float | None = None) -> np.ndarray:
    """``a[..., 0]`` of the rows ``flip`` (B,) reflected: ``width - x`` for points [m] (with
    ``width``), ``-x`` for vectors (without)."""
    out = np.array(a, dtype=float, copy=True)
    x = out[flip, ..., 0]
    out[flip, ..., 0] = (width - x) if width is not None else -x
    return out


def target_axes(goal: torch.Tensor, sigma_cells: float, net: IntentNet) -> tuple[Any, Any]:
    """Normalised separable Gaussian target along x and y (..., G) for goals (..., 2) [m]."""
    sigma = sigma_cells * net.cfg.workspace[0] / net.cfg.grid
    c = net.centres.to(goal.dtype)
    tx = torch.softmax(-0.5 * ((c[0] - goal[..., 0:1]) / sigma) ** 2, -1)
    ty = torch.softmax(-0.5 * ((c[1] - goal[..., 1:2]) / sigma) ** 2, -1)
    return tx, ty


def heatmap_loss(
    net: IntentNet,
    batch: _Batch,
    sigma_cells: float,
    keep: torch.Tensor | None = None,
    score_weight: float = 0.0,
) -> torch.Tensor:
    """Cross-entropy of the heatmap to the Gaussian goal blob over the valid steps.

    Args:
        keep: Optional (B, T) subset of the steps to score (``decode_fraction``).
        score_weight: Weight of the read-out term: in reach steps, the negative log of the
            target's normalised score ``-log(c_target / sum_i c_i)``.
    """
    hidden, _ = net.encode(batch.features)
    m = batch.mask if keep is None else batch.mask & keep
    logits = net.decode(hidden[m], batch.goals[m])
    logp = torch.log_softmax(logits.flatten(-2), -1).view_as(logits)
    tx, ty = target_axes(batch.goal_position[m], sigma_cells, net)
    loss = -torch.einsum("nij,ni,nj->n", logp, tx, ty).mean()
    if score_weight > 0:
        reach = batch.reach[m]
        if reach.any():
            c = read_scores(logp[reach].exp(), batch.objects[m][reach], batch.sides[m][reach])
            ct = c.gather(-1, batch.goal_index[m][reach, None])[:, 0]
            nll = torch.log(c.sum(-1) + 4e-6) - torch.log(ct + 1e-6)
            loss = loss + score_weight * nll.mean()
    return loss


@torch.no_grad()
def sequence_scores(net: IntentNet, s: IntentSequences, batch_size: int = 64) -> np.ndarray:
    """Object scores (B, T, 4) of the network over whole sequences (batched torch forward)."""
    net.eval()
    out = np.zeros((len(s), s.position.shape[1], N_OBJECTS))
    g = net.cfg.grid
    for b in range(0, len(s), batch_size):
        rows = np.arange(b, min(b + batch_size, len(s)))
        batch = _Batch(s, rows, None)
        logits, _ = net(batch.features, batch.goals)
        p = torch.softmax(logits.flatten(-2), -1).unflatten(-1, (g, g))
        out[rows, : p.shape[1]] = read_scores(p, batch.objects, batch.sides).numpy()
    return out


def evaluate_sequences(
    net: IntentNet, s: IntentSequences, windows: tuple[int, ...] = WINDOW_CHOICES
) -> dict[str, Any]:
    """Validation figures per window ``k``: accuracy at the reach fractions, ECE, last change."""
    scores = sequence_scores(net, s)
    net.train()
    return {str(k): intent_metrics(scores, s.target, s.reach_lengths, k) for k in windows}


VAL_EPISODE_FRACTION = 0.1
"""Share of the episodes held out for validation when the data names fewer than two
participants (:func:`split_participants`)."""

log = logging.getLogger(__name__)


def split_participants(s: IntentSequences, n_val: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Row indices (train, validation), holding out ``n_val`` whole participants.

    Episodes of a plug-in operator (``collect --operator``) record no participant, so all of
    them carry one name: then ``n_val > 0`` holds out :data:`VAL_EPISODE_FRACTION` of the
    episodes instead (at least one, never all), with a warning; before, nothing was held out
    and the window ``k`` was not chosen on validation figures.
    """
    people = np.unique(s.participant)
    rng = np.random.default_rng([seed, 0x1A7E])
    if len(people) < 2 and n_val > 0 and len(s) > 1:
        k = min(max(1, round(VAL_EPISODE_FRACTION * len(s))), len(s) - 1)
        is_val = np.zeros(len(s), dtype=bool)
        is_val[rng.choice(len(s), size=k, replace=False)] = True
        log.warning(
            "the episodes name %s participant(s) (%s); validation holds out %d of %d episodes "
            "instead of whole participants",
            len(people),
            ", ".join(repr(str(p)) for p in people),
            k,
            len(s),
        )
        return np.flatnonzero(~is_val), np.flatnonzero(is_val)
    val_people = rng.choice(people, size=min(n_val, len(people) - 1), replace=False)
    is_val = np.isin(s.participant, val_people)
    return np.flatnonzero(~is_val), np.flatnonzero(is_val)


def check_net_grid(net: IntentNetConfig) -> None:
    """Refuse a heatmap grid or workspace other than the scenes', before any training.

    Loading refuses such an intent checkpoint (:func:`sa_arm.policy.intent.check_grid`), so
    training one would spend the whole run on a file nothing can use.

    Raises:
        ValueError: naming the flag, its value and the scenes' grid [cells] or workspace [m].
    """
    if net.grid != INTENT_GRID:
        raise ValueError(
            f"--net.grid {net.grid}: the scenes' intent heatmap is {INTENT_GRID} x "
            f"{INTENT_GRID} cells, and an intent checkpoint of another grid is refused by every "
            "command that loads one; nothing trained"
        )
    if not np.allclose(np.asarray(net.workspace, dtype=float), WORKSPACE_SIZE):
        raise ValueError(
            f"--net.workspace {' '.join(map(str, net.workspace))}: the scenes' workspace is "
            f"{WORKSPACE_SIZE[0]} x {WORKSPACE_SIZE[1]} m, and an intent checkpoint covering "
            "another one is refused by every command that loads one; nothing trained"
        )


def train_intent(cfg: IntentTrainConfig) -> dict[str, Any]:
    """Train an :class:`IntentNet` on ``cfg.data`` and write the checkpoint ``cfg.out``.

    Returns:
        Summary: episodes, epochs, seconds, final train loss, validation figures, checkpoint.
    """
    from tqdm.auto import tqdm

    check_net_grid(cfg.net)
    if cfg.threads:
        torch.set_num_threads(cfg.threads)
    torch.manual_seed(cfg.seed)
    gen = np.random.default_rng(cfg.seed)
    tgen = torch.Generator().manual_seed(cfg.seed)
    t0 = time.perf_counter()
    modes = episode_modes(cfg.data)
    if not modes:
        raise DataFileError(
            f"--data {cfg.data}: holds no episodes (record some with `sa-arm collect --mode "
            "direct`)"
        )
    if set(modes) != {"direct"}:
        raise DataFileError(
            f"--data {cfg.data}: holds {', '.join(f'{n} {m}' for m, n in sorted(modes.items()))} "
            "episodes; the intent network trains on direct control (give shared-control "
            "episode files as --assisted)"
        )
    seqs = load_sequences(cfg.data)
    if cfg.max_episodes:
        seqs = seqs.subset(np.arange(min(cfg.max_episodes, len(seqs))))
    train_rows, val_rows = split_participants(seqs, cfg.val_participants, cfg.seed)
    train, val = seqs.subset(train_rows), seqs.subset(val_rows)
    assisted = [p.strip() for p in cfg.assisted.split(",") if p.strip()]
    for path in assisted:
        extra = load_sequences(path)
        if cfg.max_episodes:
            extra = extra.subset(np.arange(min(cfg.max_episodes, len(extra))))
        # the validation participants' assisted episodes stay out (none when validation holds
        # out episodes, not people: split_participants)
        by_people = len(np.unique(seqs.participant)) > 1
        held = np.unique(val.participant) if by_people else np.array([], dtype=str)
        not_val = ~np.isin(extra.participant, held)
        train = concat_sequences(train, extra.subset(np.flatnonzero(not_val)))
    if cfg.init:
        net = IntentNet.load(cfg.init)
        if net.cfg != cfg.net:
            raise CheckpointError(
                f"init {cfg.init}: architecture {net.cfg.to_dict()} differs from the "
                f"configured {cfg.net.to_dict()}"
            )
        net.train()
    else:
        net = IntentNet(cfg.net)
        norm = _Batch(train, np.arange(len(train)), np.random.default_rng([cfg.seed, 1]))
        net.set_normalisation(norm.features[norm.mask])
    steps_per_epoch = math.ceil(len(train) / cfg.batch_size)
    total = cfg.epochs * steps_per_epoch
    opt = torch.optim.AdamW(net.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    sched = torch.optim.lr_scheduler.LambdaLR(
        opt, lambda k: 0.02 + 0.98 * 0.5 * (1.0 + math.cos(math.pi * min(k / total, 1.0)))
    )
    bar = tqdm(total=total, desc=f"train {cfg.name}", disable=not cfg.progress, leave=False)
    train_loss = float("nan")
    for _ in range(cfg.epochs):
        order = gen.permutation(len(train))
        running = 0.0
        for b in range(steps_per_epoch):
            rows = order[b * cfg.batch_size : (b + 1) * cfg.batch_size]
            batch = _Batch(train, rows, gen, cfg.mirror, cfg.shift)
            keep = torch.rand(batch.mask.shape, generator=tgen) < cfg.decode_fraction
            loss = heatmap_loss(net, batch, cfg.target_sigma, keep, cfg.score_weight)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            torch.nn.utils.clip_grad_norm_(net.parameters(), 1.0)
            opt.step()
            sched.step()
            running += float(loss.detach())
            bar.update(1)
        train_loss = running / steps_per_epoch
        bar.set_postfix(loss=f"{train_loss:.3f}")
    bar.close()
    windows = (cfg.window,) if cfg.window else WINDOW_CHOICES
    val_figs = evaluate_sequences(net, val, windows) if len(val) else {}
    window = cfg.window or (
        max(windows, key=lambda k: np.mean(list(val_figs[str(k)]["accuracy"].values())))
        if val_figs
        else 5
    )
    check_trained(cfg.out, train_loss)
    net.eval()
    hashes = [content_hash(p) for p in (cfg.data, *assisted)]
    data_hash = (
        hashes[0] if len(hashes) == 1 else hashlib.sha256(",".join(hashes).encode()).hexdigest()
    )
    net.save(cfg.out, {**cfg.to_dict(), "window": int(window)}, data_hash, name=cfg.name)
    return {
        "checkpoint": str(cfg.out),
        "name": cfg.name,
        "episodes_train": len(train),
        "episodes_val": len(val),
        "epochs": cfg.epochs,
        "seconds": round(time.perf_counter() - t0, 1),
        "train_loss": train_loss,
        "window": int(window),
        "val": val_figs,
    }


__all__ = [
    "IntentNetConfig",
    "IntentTrainConfig",
    "check_net_grid",
    "evaluate_sequences",
    "train_intent",
]
