"""``sa-arm aggregate``: learning arbitration by hindsight data aggregation (paper, Sec. III-C).

Round 0 pretrains the arbiter on direct-control episodes (the paper: 100 of them). Round ``r``
(1 ... R) runs ``episodes_per_round`` (the paper: 30) shared-control episodes with the arbiter of
round ``r - 1`` and the training participants, labels every step of every episode collected so
far with the hindsight alpha (:mod:`sa_arm.policy.arbitration_data`), and retrains, warm-started
from round ``r - 1`` (DAgger: the training states are those the learned arbiter itself
produces). After four rounds the models have seen 30, 60, 90 and 120 shared-control episodes.
The direct-control episodes of round 0 stay in every round's training set: "every episode
collected so far" includes them. The paper counts only the shared-control episodes and does not
say whether it kept its 100 direct ones; we keep them, as DAgger keeps its initial data.

Everything lives in ``out/``: ``episodes.h5`` (append-safe; every episode has a key
``direct/<i>`` or ``round<r>/<i>``), ``round_<r>.pt`` for every round, and ``aggregate.json``. A
killed run resumes: finished rounds are skipped, a round's missing episodes are run again
(episodes are seeded, so a rerun gives the same ones) and nothing is duplicated.
"""

from __future__ import annotations

import json
import re
import shutil
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from sa_arm import __version__
from sa_arm.constants import DT, INTENT_GRID, MAX_STEPS
from sa_arm.data import EpisodeFile, EpisodeWriter, content_hash
from sa_arm.data.atomic import replacing
from sa_arm.errors import CheckpointError, DataFileError, UnknownNameError
from sa_arm.evaluation import summarize, write_json
from sa_arm.modes import ModeConfig
from sa_arm.operators.population import participants_of
from sa_arm.policy.arbiter_files import arbitration_stem
from sa_arm.policy.arbitration import ArbitrationNet
from sa_arm.policy.arbitration_data import LabelledEpisode, label_episode, live_a_r
from sa_arm.policy.arbitration_train import LOSSES, ArbiterTraining, train_arbiter
from sa_arm.policy.blend import BLENDS
from sa_arm.policy.checkpoint import same_network, weights_hash
from sa_arm.policy.defaults import checkpoint_dir, default_checkpoint
from sa_arm.policy.intent import IntentNet
from sa_arm.policy.motion import MotionPolicy
from sa_arm.policy.shared_modes import check_recorded_encodings, motion_encoding
from sa_arm.rollout import EpisodeSpec, OperatorSpec, episode_seed, iter_rollouts, make_jobs
from sa_arm.scene import check_family, sample_scenes
from sa_arm.study import to_episode

AGGREGATE_SCENE_SEED = 300
"""Scenes of aggregation rounds are sampled from this seed + round (never the eval sets)."""
VALIDATION_SEED = 301
"""Seed of each round's draw of its validation episodes (:func:`validation_indices`)."""


@dataclass(frozen=True)
class AggregateConfig:
    """``sa-arm aggregate``: hindsight data aggregation of the learned arbiter.

    Attributes:
        out: Run folder (episodes, round checkpoints, summary).
        scenes: Scene family.
        rounds: Shared-control rounds after pretraining.
        episodes_per_round: Shared-control episodes per round (the paper: 30).
        pretrain_episodes: Direct-control episodes of round 0 (the paper: 100).
        participants: ``train``, or one participant's name for per-user adaptation.
        seed: Run seed.
        loss: ``alpha`` (the paper's MSE) or ``action`` (through the blend).
        blend: ``geometric`` (the paper) or ``linear``.
        pretrain_epochs: Epochs of round 0.
        round_epochs: Epochs of each retraining.
        start: Warm-start checkpoint for round 1 instead of pretraining (per-user adaptation).
        intent: Intent checkpoint override.
        motion: Motion checkpoint override.
        install: Copy the round checkpoints to the shipped defaults (assets/checkpoints).
        backend: ``process``, ``ray`` or ``serial``.
        workers: Worker processes.
    """

    out: str = "runs/aggregate_open"
    scenes: str = "open"
    rounds: int = 4
    episodes_per_round: int = 30
    pretrain_episodes: int = 100
    participants: str = "train"
    seed: int = 0
    loss: str = "alpha"
    blend: str = "geometric"
    pretrain_epochs: int = 60
    round_epochs: int = 30
    start: str | None = None
    intent: str | None = None
    motion: str | None = None
    install: bool = False
    backend: str = "serial"
    workers: int | None = None


def _people(name: str) -> list[str]:
    return [p.name for p in participants_of(name)]


def round_specs(cfg: AggregateConfig, r: int, n: int) -> list[EpisodeSpec]:
    """The episodes of round ``r`` (0: the direct-control pretraining episodes).

    The people take turns in one cycle that runs on across the rounds (round ``r`` starts where
    round ``r - 1`` stopped), so every person has the same number of episodes, give or take
    one, in the whole run and not only within a round.
    """
    people = _people(cfg.participants)
    scenes = sample_scenes(cfg.scenes, n, AGGREGATE_SCENE_SEED + 1000 * cfg.seed + r)
    first = 0 if r == 0 else cfg.pretrain_episodes + (r - 1) * cfg.episodes_per_round
    return [
        EpisodeSpec(
            i,
            scenes[i].to_json(),
            people[(first + i) % len(people)],
            episode_seed(cfg.seed * 100 + r, i),
        )
        for i in range(n)
    ]


def validation_indices(cfg: AggregateConfig, r: int, n: int) -> set[int]:
    """The episodes of round ``r`` (of ``n``) that are validation episodes in every training
    of the run: ``round(valid_fraction n)`` of them (none when ``n`` <= 4), drawn once per round.
    Fixed for good, so the warm-started arbiter of a later round is never selected on episodes
    it trained on before (a split drawn afresh each round put 26 of 33 such episodes into round
    4's validation set)."""
    if n <= 4:
        return set()
    rng = np.random.default_rng([VALIDATION_SEED, cfg.seed, r])
    k = max(1, round(ArbiterTraining.valid_fraction * n))
    return {int(i) for i in rng.permutation(n)[:k]}


def _copy_atomic(src: Path, target: Path) -> None:
    """Copy ``src`` onto ``target`` crash-safely (:func:`sa_arm.data.atomic.replacing`)."""
    with replacing(target, copy=False) as tmp:
        shutil.copyfile(src, tmp)


def _key(r: int, i: int) -> str:
    return f"direct/{i}" if r == 0 else f"round{r}/{i}"


RUN_IDENTITY = (
    "scenes",
    "participants",
    "seed",
    "loss",
    "blend",
    "episodes_per_round",
    "pretrain_episodes",
    "pretrain_epochs",
    "round_epochs",
    "start",
    "intent",
    "motion",
)
"""Config fields that make a run folder's episodes and checkpoints what they are: resuming a
folder with any of them changed is refused (``rounds`` may grow; where to install, the backend
and the workers may change)."""


def check_config(cfg: AggregateConfig) -> None:
    """Refuse a config that would fail later or train on the wrong people, before any work.

    Raises:
        UnknownNameError: an unknown scene family, blend, loss or participant.
        ValueError: the held-out (or the whole) split as the people to train on, or
            ``install`` of a run on other people than the training participants.
        CheckpointError: ``start`` unreadable, or trained for another blend, intent grid or
            motion obstacle encoding.
    """
    check_family(cfg.scenes)
    if cfg.blend not in BLENDS:
        raise UnknownNameError("blend", cfg.blend, BLENDS)
    if cfg.loss not in LOSSES:
        raise UnknownNameError("loss", cfg.loss, LOSSES)
    if cfg.participants in ("heldout", "all"):
        raise ValueError(
            f"--participants {cfg.participants}: aggregation trains on the people it runs "
            f"with; give 'train', or one participant's name for per-user adaptation (e.g. "
            f"H01), so that the held-out split stays unseen"
        )
    participants_of(cfg.participants)  # an unknown name is refused here
    if cfg.install and cfg.participants != "train":
        raise ValueError(
            f"--install with --participants {cfg.participants}: the shipped arbiters are the "
            f"shared model of the training participants; a per-user run keeps its checkpoints "
            f"in --out (pass them with --arbitration)"
        )
    if cfg.start is not None:
        _, trained_with = ArbitrationNet.load(cfg.start)  # names cfg.start if unreadable
        blend = trained_with.get("blend", "geometric")
        if blend != cfg.blend:
            raise CheckpointError(
                f"--start {cfg.start}: arbiter trained for the {blend} blend, this run uses "
                f"--blend {cfg.blend} (start from an arbiter of the same blend, e.g. "
                f"assets/checkpoints/{arbitration_stem(cfg.scenes, cfg.blend)}.pt)"
            )
        check_recorded_encodings(f"--start {cfg.start}", trained_with, INTENT_GRID)


def check_resume(cfg: AggregateConfig, out: Path) -> None:
    """Refuse to resume the run in ``out`` under a config that differs in :data:`RUN_IDENTITY`.

    Raises:
        ValueError: naming every field that differs, with both values.
    """
    summary = out / "aggregate.json"
    if not summary.exists():
        return
    try:
        before = json.loads(summary.read_text())["config"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise DataFileError(f"{summary}: not a readable aggregation summary ({exc})") from None
    now = cfg.__dict__
    differ = [k for k in RUN_IDENTITY if k in before and before[k] != now[k]]
    if differ:
        changes = ", ".join(f"{k} {before[k]!r} -> {now[k]!r}" for k in differ)
        raise ValueError(
            f"{out}: holds a run with another configuration ({changes}); resume it with the "
            f"same settings, or give another --out"
        )


class Aggregation:
    """One aggregation run (see the module docstring)."""

    def __init__(self, cfg: AggregateConfig, progress: bool = True) -> None:
        check_config(cfg)
        check_resume(cfg, Path(cfg.out))
        torch.set_num_threads(1)  # small recurrent nets: threads only contend
        self.cfg = cfg
        self.progress = progress
        self.out = Path(cfg.out)
        self.out.mkdir(parents=True, exist_ok=True)
        overrides = {k: v for k, v in (("intent", cfg.intent), ("motion", cfg.motion)) if v}
        self.intent_path = default_checkpoint("intent", cfg.scenes, overrides)
        self.motion_path = default_checkpoint("motion", cfg.scenes, overrides)
        self.intent = IntentNet.load(self.intent_path)
        self.motion = MotionPolicy.from_checkpoint(self.motion_path)
        self._check_resumed_networks()
        self.episodes_path = self.out / "episodes.h5"
        self.env_args = {
            "world": "planar",
            "scenes": cfg.scenes,
            "dt": DT,
            "max_steps": MAX_STEPS,
            "purpose": "hindsight data aggregation",
        }
        self._check_episode_file()
        self._labels: dict[str, LabelledEpisode] = {}
        self._previous: dict[int, dict[str, Any]] = {}
        self.summary: dict[str, Any] = {
            "config": cfg.__dict__,
            "rounds": [],
            "sa_arm_version": __version__,
        }

    @property
    def shared_mode(self) -> str:
        """The mode of the shared-control rounds: ``learned``, or ``learned-linear``."""
        return "learned-linear" if self.cfg.blend == "linear" else "learned"

    def checkpoint(self, r: int) -> Path:
        return self.out / f"round_{r}.pt"

    def _check_resumed_networks(self) -> None:
        """Refuse to resume a run whose rounds were collected and labelled with other intent or
        motion weights than the files this run would use (the same path, other contents).

        Raises:
            CheckpointError: naming the round checkpoint, the network and both hashes.
        """
        first = 0 if self.cfg.start is None else 1  # a --start copy records its own run's
        for path in sorted(self.out.glob("round_*.pt")):
            m = re.fullmatch(r"round_(\d+)\.pt", path.name)
            if m is None or int(m.group(1)) < first:
                continue
            _, trained_with = ArbitrationNet.load(path)
            for net, path_now in (("intent", self.intent_path), ("motion", self.motion_path)):
                recorded = trained_with.get(f"{net}_hash")
                if recorded is not None and not same_network(path_now, recorded):
                    raise CheckpointError(
                        f"{path}: its round was run with another {net} network "
                        f"(hash {recorded[:12]}) than {path_now} (hash "
                        f"{weights_hash(path_now)[:12]}); resume with the {net} checkpoint "
                        "that run used, or give another --out"
                    )

    def _check_episode_file(self) -> None:
        """Refuse an ``episodes.h5`` in ``out`` that is not an aggregation's of these scenes
        (e.g. a ``collect`` file), before anything is written to ``out``.

        Raises:
            DataFileError: naming the file and its recorded ``env_args``.
        """
        if not self.episodes_path.exists():
            return
        with EpisodeFile(self.episodes_path) as f:
            stored = f.env_args
        if stored != json.loads(json.dumps(self.env_args)):
            raise DataFileError(
                f"{self.episodes_path}: not the episodes of an aggregation of --scenes "
                f"{self.cfg.scenes} (recorded with {json.dumps(stored, sort_keys=True)}); give "
                "another --out"
            )

    def trained_with(self, r: int, n_shared: int) -> dict[str, Any]:
        return {
            "round": r,
            "shared_episodes": n_shared,
            "scenes": self.cfg.scenes,
            "blend": self.cfg.blend,
            "loss": self.cfg.loss,
            "intent_grid": INTENT_GRID,
            "motion_encoding": motion_encoding(),
            "intent_hash": weights_hash(self.intent_path),
            "motion_hash": weights_hash(self.motion_path),
            "participants": self.cfg.participants,
        }

    # --- episodes --------------------------------------------------------------------------
    def collect(self, r: int, n: int) -> dict[str, Any]:
        """Run the missing episodes of round ``r``; returns their summary (all n episodes)."""
        specs = round_specs(self.cfg, r, n)
        mode = "direct" if r == 0 else self.shared_mode
        checkpoints = {"intent": str(self.intent_path), "motion": str(self.motion_path)}
        if r > 0:
            checkpoints["arbitration"] = str(self.checkpoint(r - 1))
        # Jobs are cut from the whole round, so a resumed round runs the same batches as an
        # uninterrupted one (network arithmetic depends on the batch); only missing episodes
        # are written.
        jobs = make_jobs(
            "planar", mode, specs, OperatorSpec(), ModeConfig(self.cfg.scenes, checkpoints)
        )
        with EpisodeWriter(self.episodes_path, self.env_args, commit_every=n) as writer:
            jobs = [j for j in jobs if any(not writer.has(_key(r, s.index)) for s in j.episodes)]
            for res in iter_rollouts(
                jobs, self.cfg.backend, self.cfg.workers, f"round {r}", self.progress
            ):
                key = _key(r, res.attrs["index"])
                if writer.has(key):
                    continue
                ep = to_episode(res)
                ep.attrs["key"] = key
                ep.attrs["round"] = r
                writer.append(ep)
        return self._round_stats(r, n)

    def _round_stats(self, r: int, n: int) -> dict[str, Any]:
        keys = {_key(r, i) for i in range(n)}
        with EpisodeFile(self.episodes_path) as f:
            attrs = [a for a in (f.episode_attrs(k) for k in f.names) if a.get("key") in keys]
        return summarize(
            attrs, "planar", self.cfg.scenes, "direct" if r == 0 else f"{self.shared_mode}@{r - 1}"
        )

    def labelled(self, upto: int) -> list[LabelledEpisode]:
        """Labels of every stored episode of rounds 0 ... ``upto`` (cached)."""
        return [label for _, label in self._labelled_items(upto)]

    def is_validation(self, key: str) -> bool:
        """Whether the episode of ``key`` (``direct/<i>``, ``round<r>/<i>``) is a validation
        episode (:func:`validation_indices`)."""
        head, i = key.split("/")
        r = 0 if head == "direct" else int(head.removeprefix("round"))
        n = self.cfg.pretrain_episodes if r == 0 else self.cfg.episodes_per_round
        return int(i) in validation_indices(self.cfg, r, n)

    def _labelled_items(self, upto: int) -> list[tuple[str, LabelledEpisode]]:
        """``(key, labels)`` of every stored episode of rounds 0 ... ``upto`` (cached)."""
        out = []
        with EpisodeFile(self.episodes_path) as f:
            for name in f.names:
                attrs = f.episode_attrs(name)
                if int(attrs.get("round", 0)) > upto:
                    continue
                key = attrs["key"]
                if key not in self._labels:
                    ep = f.load(name)
                    self._labels[key] = label_episode(
                        ep.steps,
                        ep.attrs["scene"],
                        self.intent,
                        self.motion,
                        self.intent.window,
                        self.cfg.blend,
                        recorded_a_r=live_a_r(ep.steps, ep.attrs),
                    )
                out.append((key, self._labels[key]))
        return out

    # --- rounds ----------------------------------------------------------------------------
    def train(self, r: int, warm: ArbitrationNet | None, epochs: int) -> dict[str, Any]:
        items = self._labelled_items(r)
        settings = ArbiterTraining(
            epochs=epochs, loss=self.cfg.loss, blend=self.cfg.blend, seed=self.cfg.seed + r
        )
        validation = [self.is_validation(key) for key, _ in items]
        net, report = train_arbiter([e for _, e in items], settings, warm, validation=validation)
        n_shared = sum(1 for k in self._labels if k.startswith("round"))
        net.save(
            self.checkpoint(r),
            data_hash=content_hash(self.episodes_path),
            extras=self.trained_with(r, n_shared),
        )
        report.pop("history", None)
        return report

    def _resumed(self, r: int, n: int) -> dict[str, Any]:
        """The summary entry of finished round ``r`` (``n`` episodes) on resume: its episode
        figures recomputed from ``episodes.h5``, its training report and time from the
        previous summary when it has them."""
        entry: dict[str, Any] = dict(self._previous.get(r, {}))
        entry.update(round=r, resumed=True)
        if n > 0:
            entry["collected"] = self._round_stats(r, n)
        return entry

    def run(self) -> dict[str, Any]:
        cfg = self.cfg
        t_all = time.perf_counter()
        summary = self.out / "aggregate.json"
        self._previous = _previous_rounds(summary)
        if not summary.exists():  # the run's config on disk before its first episode, so a
            self.out.mkdir(parents=True, exist_ok=True)  # rerun under other settings is
            write_json(summary, self.summary)  # refused from here on (check_resume)
        if cfg.start is None:
            entry: dict[str, Any] = {"round": 0}
            if not self.checkpoint(0).exists():
                t0 = time.perf_counter()
                entry["collected"] = self.collect(0, cfg.pretrain_episodes)
                entry["training"] = self.train(0, None, cfg.pretrain_epochs)
                entry["seconds"] = time.perf_counter() - t0
            else:
                entry = self._resumed(0, cfg.pretrain_episodes)
            self.summary["rounds"].append(entry)
            write_json(summary, self.summary)  # round 0's report survives a kill in round 1
        elif not self.checkpoint(0).exists():
            _copy_atomic(Path(cfg.start), self.checkpoint(0))
        for r in range(1, cfg.rounds + 1):
            if self.checkpoint(r).exists():
                self.summary["rounds"].append(self._resumed(r, cfg.episodes_per_round))
                continue
            entry = {"round": r}
            t0 = time.perf_counter()
            entry["collected"] = self.collect(r, cfg.episodes_per_round)
            warm, _ = ArbitrationNet.load(self.checkpoint(r - 1))
            entry["training"] = self.train(r, warm, cfg.round_epochs)
            entry["seconds"] = time.perf_counter() - t0
            self.summary["rounds"].append(entry)
            write_json(summary, self.summary)
        self.summary["seconds"] = time.perf_counter() - t_all
        if cfg.install:
            self.install()
        write_json(summary, self.summary)
        return self.summary

    def install(self) -> list[str]:
        """Copy round checkpoints to ``assets/checkpoints`` as the shipped defaults.

        The installed set is this run's, and only this run's: ``<stem>.pt`` (the last round)
        and ``<stem>_r<R>.pt`` for its rounds 0 ... R. Installed rounds beyond R (from a longer
        earlier run) are removed, so ``learned@R`` never mixes two runs. Every file replaced or
        removed is first copied to ``assets/checkpoints/replaced/<stem>-<UTC time>/``. Each copy
        goes to a temporary file next to its target and is renamed onto it, so a run killed
        while installing leaves every checkpoint whole (old or new) and the old ones saved.
        """
        dest = checkpoint_dir()
        stem = arbitration_stem(self.cfg.scenes, self.cfg.blend)
        old = sorted(p for p in dest.glob(f"{stem}*.pt") if _is_installed_name(p.name, stem))
        if old:
            backup = dest / "replaced" / f"{stem}-{time.strftime('%Y%m%dT%H%M%SZ', time.gmtime())}"
            backup.mkdir(parents=True, exist_ok=True)
            for p in old:
                _copy_atomic(p, backup / p.name)
            self.summary["replaced_backup"] = str(backup)
        written = []
        for r in range(self.cfg.rounds + 1):
            src = self.checkpoint(r)
            if src.exists():
                target = dest / f"{stem}_r{r}.pt"
                _copy_atomic(src, target)
                written.append(str(target))
        final = self.checkpoint(self.cfg.rounds)
        _copy_atomic(final, dest / f"{stem}.pt")
        written.append(str(dest / f"{stem}.pt"))
        removed = [p for p in old if str(p) not in written]
        for p in removed:
            p.unlink()
        self.summary["installed"] = written
        self.summary["removed"] = [str(p) for p in removed]
        return written


def _is_installed_name(name: str, stem: str) -> bool:
    """``<stem>.pt`` or ``<stem>_r<int>.pt`` (not another stem that starts with this one)."""
    return re.fullmatch(rf"{re.escape(stem)}(_r\d+)?\.pt", name) is not None


def _previous_rounds(path: Path) -> dict[int, dict[str, Any]]:
    """Round entries of an earlier summary by round number ({} without a readable one)."""
    try:
        rounds = json.loads(path.read_text())["rounds"]
        return {int(e["round"]): e for e in rounds if isinstance(e, dict)}
    except (OSError, ValueError, KeyError, TypeError):
        return {}


def aggregate(cfg: AggregateConfig, progress: bool = True) -> dict[str, Any]:
    """Run (or resume) an aggregation; returns the summary written to ``out/aggregate.json``."""
    return Aggregation(cfg, progress).run()


__all__ = ["AggregateConfig", "Aggregation", "aggregate", "round_specs"]
