"""Studies: which episodes a run is made of, collecting them to disk, and evaluating modes.

Episode ``i`` of a run with seed ``S`` uses scene ``i mod len(scene_set)``, participant
``i mod len(split)`` and seed :func:`sa_arm.rollout.episode_seed` ``(S, i)``. Every mode of an
evaluation runs on exactly the same episodes, so they can be compared pair by pair.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from sa_arm import __version__
from sa_arm.constants import DT, MAX_STEPS
from sa_arm.data import Episode, EpisodeWriter
from sa_arm.evaluation import paired_comparisons, summarize
from sa_arm.modes import ModeConfig, check_mode, parse_modes, preflight_modes
from sa_arm.operators.population import participants_of
from sa_arm.parallel import imap_jobs
from sa_arm.rollout import (
    EpisodeResult,
    EpisodeSpec,
    OperatorSpec,
    episode_seed,
    iter_rollouts,
    make_jobs,
    run_job,
    run_rollouts,
)
from sa_arm.scene import Scene, check_family, evaluation_scenes, sample_scenes
from sa_arm.scene_preflight import preflight_scenes

COLLECT_SCENE_SEED = 1
"""Seed of the scenes of collected (training) data; disjoint from the evaluation sets."""
RESUME_CHECK_EPISODES = 8
"""Stored episodes a resumed ``collect`` runs again and compares (:func:`check_reproduces`).
A change of behaviour that alters 4 in 10 episodes (the participants' speed-accuracy change
of 2026-12 altered 539 of 1,400) goes unnoticed with probability 0.6^8 < 2 %."""
RESUME_CHECK_TOLERANCE = 1e-6
"""Largest gripper-position difference [m] between a stored and a rerun episode that counts as
the same episode (the networks' float32 results depend on the batch by ~1e-7)."""


def episode_specs(
    scenes: Sequence[Scene], n: int, seed: int, split: str = "heldout"
) -> list[EpisodeSpec]:
    """The ``n`` episodes of a run (see the module docstring).

    Raises:
        ValueError: ``n`` below 1 (a run of no episodes has no figures).
    """
    if n < 1:
        raise ValueError(f"episodes: expected at least 1, got {n}")
    people = participants_of(split)
    return [
        EpisodeSpec(
            index=i,
            scene_json=scenes[i % len(scenes)].to_json(),
            participant=people[i % len(people)].name,
            seed=episode_seed(seed, i),
        )
        for i in range(n)
    ]


def episode_key(mode: str, index: int, seed: int) -> str:
    """The resume key of an episode in a file: ``<mode>/<index>/<seed>``."""
    return f"{mode}/{index}/{seed}"


def to_episode(result: EpisodeResult) -> Episode:
    """An :class:`sa_arm.data.Episode` of a rollout result, ready to write."""
    attrs = dict(result.attrs)
    attrs["scene"] = json.loads(attrs["scene"])
    attrs.pop("num_samples", None)
    attrs["key"] = episode_key(attrs["mode"], attrs["index"], attrs["seed"])
    steps = dict(result.steps)
    steps["a_r"] = np.nan_to_num(steps["a_r"], nan=0.0)
    return Episode.from_arrays(steps, **attrs)


@dataclass(frozen=True)
class CollectConfig:
    """``sa-arm collect``: record episodes of one mode to an HDF5 file.

    Attributes:
        out: Episode file to write (appended to if it exists: a killed run resumes).
        world: ``planar`` or ``arm``.
        mode: Shared-control mode.
        scenes: Scene family (``open`` or ``obstacles``); scenes are freshly sampled with
            :data:`COLLECT_SCENE_SEED`, never the evaluation sets.
        participants: Participant split.
        episodes: Number of episodes.
        seed: Run seed.
        backend: ``process``, ``ray`` or ``serial``.
        workers: Worker processes (default: all CPUs).
        operator: ``module:factory`` of your own operator model, instead of the participants.
        corruption: ``laggy:P`` or ``noisy:EPS`` applied to every operator.
        intent: Intent checkpoint override (e.g. the model an assisted-data round trains).
        arbitration: Arbitration checkpoint override.
    """

    out: str = "data/direct_open.h5"
    world: str = "planar"
    mode: str = "direct"
    scenes: str = "open"
    participants: str = "train"
    episodes: int = 1400
    seed: int = 0
    backend: str = "process"
    workers: int | None = None
    operator: str | None = None
    corruption: str | None = None
    intent: str | None = None
    arbitration: str | None = None


def participant_masks(writer: EpisodeWriter) -> dict[str, list[str]]:
    """One split per simulated participant of the file and the writer's buffer: its episode
    names. Episodes of a plugged-in operator (no participant name) get none."""
    by_person: dict[str, list[str]] = {}
    for name, who in writer.values_by_name("participant").items():
        if who:
            by_person.setdefault(str(who), []).append(name)
    return dict(sorted(by_person.items()))


def set_participant_masks(writer: EpisodeWriter) -> dict[str, list[str]]:
    """One ``/mask/<participant>`` per simulated participant in the file: its episode names.

    Splits by person are the ones the training recipes make (whole participants held out for
    validation), so a reader can take them with ``EpisodeFile.episodes(split="T03")``.
    Episodes of a plugged-in operator (no participant name) get no mask. Returns the masks.
    ``collect`` also writes them with every commit (:func:`participant_masks`), so a file
    left by a killed run has masks covering each episode it holds.
    """
    by_person = participant_masks(writer)
    for who, names in by_person.items():
        writer.set_mask(who, names)
    return by_person


def check_same_run(cfg: CollectConfig, specs: Sequence[EpisodeSpec], done: set[str]) -> None:
    """Refuse to append to a file that holds another run: another mode, or the same episode
    indices collected with another ``--seed`` (a file is one run, which a rerun resumes).

    Raises:
        ValueError: naming the file, what it holds and the flag.
    """
    modes = sorted({k.split("/")[0] for k in done} - {cfg.mode})
    if modes:
        raise ValueError(
            f"{cfg.out}: holds {', '.join(modes)} episodes; --mode {cfg.mode} would mix modes in "
            "one file (give another --out)"
        )
    seeds = {int(k.split("/")[1]): int(k.split("/")[2]) for k in done if k.count("/") == 2}
    other = [s.index for s in specs if s.index in seeds and seeds[s.index] != s.seed]
    if other:
        raise ValueError(
            f"{cfg.out}: episode {other[0]} (and {len(other) - 1} more) was collected with "
            f"another --seed than {cfg.seed}; resume with that seed, or give another --out"
        )


ENV_ARGS_FLAGS = {
    "world": "--world",
    "scenes": "--scenes",
    "participants": "--participants",
    "operator": "--operator",
    "corruption": "--corruption",
}
"""The ``env_args`` of a collected file that a ``collect`` flag sets."""


def check_same_settings(cfg: CollectConfig, env_args: dict[str, Any]) -> None:
    """Refuse to append to ``cfg.out`` if it was recorded under other settings (another
    ``--world``, ``--scenes``, ``--participants``, ``--operator`` or ``--corruption``, or
    another ``dt`` or step limit), before any stored episode is run again
    (:func:`check_reproduces` would otherwise blame the code for the difference).

    Raises:
        EnvArgsMismatchError: naming the file and each setting, stored and given.
    """
    if not os.path.exists(cfg.out):
        return
    from sa_arm.data import EnvArgsMismatchError, EpisodeFile

    with EpisodeFile(cfg.out) as f:
        stored = f.env_args
    given = json.loads(json.dumps(env_args))
    missing = object()
    differ = [k for k in sorted(set(stored) | set(given)) if stored.get(k, missing) != given.get(k)]
    if not differ:
        return

    def setting(key: str, value: Any) -> str:
        shown = "(none)" if value is missing or value is None else value
        return f"{ENV_ARGS_FLAGS.get(key, key)} {shown}"

    stored_text = ", ".join(setting(k, stored.get(k, missing)) for k in differ)
    given_text = ", ".join(setting(k, given.get(k, missing)) for k in differ)
    raise EnvArgsMismatchError(
        f"{cfg.out}: holds episodes recorded with {stored_text}; this run has {given_text} "
        "(resume with the file's settings, or give another --out)"
    )


def check_reproduces(cfg: CollectConfig, specs: Sequence[EpisodeSpec]) -> None:
    """Refuse to resume ``cfg.out`` if the code no longer records its episodes: the first
    :data:`RESUME_CHECK_EPISODES` stored episodes of this run are run again and must have the
    same length and gripper path (within :data:`RESUME_CHECK_TOLERANCE`). A file written
    before a change of the operators, worlds or networks would otherwise be "resumed" with
    nothing to do, and its old episodes taken for the new code's.

    Raises:
        DataFileError: naming the file and the first episode that differs, and how.
    """
    if not os.path.exists(cfg.out):
        return
    from sa_arm.data import EpisodeFile
    from sa_arm.errors import DataFileError

    with EpisodeFile(cfg.out) as f:
        stored = dict(zip(f.attr_values("key"), f.names, strict=True))
        wanted = [s for s in specs if episode_key(cfg.mode, s.index, s.seed) in stored]
        wanted = wanted[:RESUME_CHECK_EPISODES]
        if not wanted:
            return
        paths = {
            s.index: f.load(stored[episode_key(cfg.mode, s.index, s.seed)]).steps["position"]
            for s in wanted
        }
    jobs = make_jobs(
        cfg.world,
        cfg.mode,
        wanted,
        OperatorSpec(cfg.operator, cfg.corruption),
        ModeConfig(scenes=cfg.scenes, checkpoints=_overrides(cfg.intent, None, cfg.arbitration)),
    )
    for result in run_rollouts(jobs, backend="serial", progress=False):
        i = int(result.attrs["index"])
        old, new = paths[i], result.steps["position"]
        if len(old) != len(new):
            why = f"{len(old)} steps stored, {len(new)} now"
        elif len(old) and float(np.abs(old - new).max()) > RESUME_CHECK_TOLERANCE:
            why = f"its gripper path differs by up to {float(np.abs(old - new).max()):.3g} m"
        else:
            continue
        raise DataFileError(
            f"{cfg.out}: episode {i} as stored is not what this code records for it ({why}): "
            "the file was recorded by code that behaves differently; collect into a new --out"
        )


def collect(cfg: CollectConfig, progress: bool = True) -> dict[str, Any]:
    """Run and record ``cfg.episodes`` episodes; returns a summary.

    Appends to ``cfg.out`` (a resumed run writes only the missing episodes), with a mask per
    participant (:func:`set_participant_masks`).
    """
    check_family(cfg.scenes)
    check_mode(cfg.mode)
    modes = ModeConfig(scenes=cfg.scenes, checkpoints=_overrides(cfg.intent, None, cfg.arbitration))
    preflight_modes([cfg.mode], modes)  # a missing or mismatched checkpoint, before any work
    scenes = sample_scenes(cfg.scenes, min(cfg.episodes, 5000), COLLECT_SCENE_SEED + cfg.seed)
    specs = episode_specs(scenes, cfg.episodes, cfg.seed, cfg.participants)
    env_args = {
        "world": cfg.world,
        "scenes": cfg.scenes,
        "dt": DT,
        "max_steps": MAX_STEPS,
        # A plugged-in operator replaces the participants: the file names no split.
        "participants": None if cfg.operator else cfg.participants,
        "operator": cfg.operator,
        "corruption": cfg.corruption,
    }
    os.makedirs(os.path.dirname(os.path.abspath(cfg.out)), exist_ok=True)
    t0 = time.perf_counter()
    check_same_settings(cfg, env_args)
    check_reproduces(cfg, specs)
    with EpisodeWriter(cfg.out, env_args, masks=participant_masks) as writer:
        done = writer.existing_keys("key")
        check_same_run(cfg, specs, done)
        # Jobs are cut from the whole run, so a resumed run computes the same batches as an
        # uninterrupted one; only the missing episodes are written.
        jobs = make_jobs(
            cfg.world,
            cfg.mode,
            specs,
            OperatorSpec(cfg.operator, cfg.corruption),
            modes,
        )
        jobs = [
            j
            for j in jobs
            if any(episode_key(cfg.mode, s.index, s.seed) not in done for s in j.episodes)
        ]
        attrs = []
        for result in iter_rollouts(jobs, cfg.backend, cfg.workers, "collect", progress):
            ep = to_episode(result)
            if ep.attrs["key"] in done:
                continue
            writer.append(ep)
            attrs.append(result.attrs)
        set_participant_masks(writer)
        total = len(writer)
    elapsed = time.perf_counter() - t0
    summary = summarize(attrs, cfg.world, cfg.scenes, cfg.mode) if attrs else {}
    return {
        "out": cfg.out,
        "episodes_written": len(attrs),
        "episodes_in_file": total,
        "skipped_existing": len(specs) - len(attrs),
        "seconds": elapsed,
        "summary": summary,
    }


@dataclass(frozen=True)
class EvaluateConfig:
    """``sa-arm evaluate``: compare shared-control modes on the same episodes.

    Attributes:
        json: Where ``sa-arm evaluate`` writes the results (the JSON contract in the README,
            "Command line"). The library function :func:`evaluate` returns the payload and
            writes nothing; save it with :func:`sa_arm.evaluation.write_json`.
        world: ``planar`` or ``arm``.
        scenes: Scene family; the shipped evaluation set of that family is used.
        modes: Comma-separated mode names.
        episodes: Episodes per mode.
        seed: Run seed.
        participants: Participant split (``heldout`` for every reported figure), or one
            participant's name (e.g. ``H03``).
        operator: ``module:factory`` of your own operator model (``factory(seed)``).
        corruption: ``laggy:P`` or ``noisy:EPS``.
        backend: ``process``, ``ray`` or ``serial``.
        workers: Worker processes.
        markdown: Where ``sa-arm evaluate`` also writes the markdown table (optional;
            :func:`sa_arm.evaluation.markdown_table` of the payload's ``results``).
        intent: Intent checkpoint override.
        motion: Motion checkpoint override.
        arbitration: Arbitration checkpoint override.
        rescue: The motion policy's deadlock rescue (:mod:`sa_arm.policy.motion_rescue`);
            ``--no-rescue`` runs the network alone.
        arm_jerk: Jerk limit of the arm's smoothed end-effector target [m/s^3] (``--world
            arm`` only; default: the arm's ``EE_MAX_JERK``).
        arm_grown_obstacles: The arm's assistance networks see the obstacles grown by the
            gripper's footprint (``--world arm``; ``--no-arm-grown-obstacles`` shows them the
            real ones, the ablation of ``sa_arm/worlds/arm/README.md``).
        scene_set: A JSON scene set of the ``--scenes`` family to run on instead of the shipped
            evaluation set (``sa_arm.scene.save_scene_set(path, sample_scenes(family, n,
            seed))``), e.g. fresh scenes no choice of the code was made on.
    """

    json: str = "results/evaluate.json"
    world: str = "planar"
    scenes: str = "open"
    modes: str = "direct"
    episodes: int = 200
    seed: int = 0
    participants: str = "heldout"
    operator: str | None = None
    corruption: str | None = None
    backend: str = "process"
    workers: int | None = None
    markdown: str | None = None
    intent: str | None = None
    motion: str | None = None
    arbitration: str | None = None
    rescue: bool = True
    arm_jerk: float | None = None
    arm_grown_obstacles: bool = True
    scene_set: str | None = None


def arm_options(
    arm_jerk: float | None, grown_obstacles: bool = True, world: str = "arm"
) -> dict[str, Any]:
    """The arm world's options of a command line (only those that differ from its defaults):
    ``ee_max_jerk`` and ``configuration_space_view``.

    Raises:
        ValueError: a bad jerk, or options given for another ``world`` (naming the flags).
    """
    flags = []
    options: dict[str, Any] = {}
    if arm_jerk is not None:
        from sa_arm.worlds.arm.controller import check_jerk

        flags.append("--arm-jerk")
        options["ee_max_jerk"] = check_jerk(arm_jerk, "--arm-jerk")
    if not grown_obstacles:
        flags.append("--no-arm-grown-obstacles")
        options["configuration_space_view"] = False
    if options and world != "arm":
        raise ValueError(f"{', '.join(flags)}: applies to --world arm, not {world!r}")
    return options


def _overrides(intent: str | None, motion: str | None, arbitration: str | None) -> dict[str, str]:
    """The checkpoint overrides of :class:`ModeConfig` that are given."""
    given = (("intent", intent), ("motion", motion), ("arbitration", arbitration))
    return {k: v for k, v in given if v}


def mode_config(cfg: Any) -> ModeConfig:
    """The :class:`ModeConfig` of a run config with ``scenes``, ``intent``, ``motion``,
    ``arbitration`` and ``rescue`` (:class:`EvaluateConfig`, ``TransferConfig``)."""
    return ModeConfig(
        scenes=cfg.scenes,
        checkpoints=_overrides(cfg.intent, cfg.motion, cfg.arbitration),
        rescue=cfg.rescue,
    )


def evaluate(cfg: EvaluateConfig, progress: bool = True) -> dict[str, Any]:
    """Run every mode on the same episodes; returns the results payload (writes no file).

    The payload is the one ``sa-arm evaluate`` writes as JSON (``results``, ``paired``,
    ``episodes``, ``config``), with NaN where the file has ``null``; ``cfg.json`` and
    ``cfg.markdown`` are used by the command only.
    """
    check_family(cfg.scenes)
    modes = parse_modes(cfg.modes)
    participants_of(cfg.participants)  # validates the split or participant name
    options = arm_options(cfg.arm_jerk, cfg.arm_grown_obstacles, cfg.world)
    scenes = evaluation_scenes(cfg.scenes, cfg.scene_set)
    if cfg.scene_set is not None:  # the shipped sets pass (tests/test_scene_preflight.py)
        preflight_scenes(scenes, (cfg.world,), cfg.scene_set)
    preflight_modes(modes, mode_config(cfg), cfg.participants)
    specs = episode_specs(scenes, cfg.episodes, cfg.seed, cfg.participants)
    # Every mode's jobs in one pool, as transfer does: one worker start-up, and no worker idle
    # at the end of each mode (jobs are pure, so the results do not depend on the grouping).
    jobs = [
        job
        for mode in modes
        for job in make_jobs(
            cfg.world,
            mode,
            specs,
            OperatorSpec(cfg.operator, cfg.corruption),
            mode_config(cfg),
            record=False,
            world_options=options,
        )
    ]
    per_mode: dict[str, list[dict[str, Any]]] = {mode: [] for mode in modes}
    done = imap_jobs(run_job, jobs, cfg.backend, cfg.workers, "evaluate (jobs)", progress)
    for job, episodes in zip(jobs, done, strict=True):
        per_mode[job.mode] += [r.attrs for r in episodes]
    rows = [summarize(per_mode[mode], cfg.world, cfg.scenes, mode) for mode in modes]
    paired = paired_comparisons(per_mode)
    config = {
        **cfg.__dict__,
        "modes": modes,
        "sa_arm_version": __version__,
    }
    return {"results": rows, "paired": paired, "episodes": per_episode(per_mode), "config": config}


EPISODE_FIELDS = (
    "index",
    "participant",
    "success",
    "outcome",
    "completion_time",
    "path_length",
    "alpha_mean",
    "disagreement_deg_mean",
    "goal_error_reach",
    "final_phase",
    "still_time_at_end",
    "rescue_time",
)
"""Per-episode attributes kept in evaluation JSON (for box plots and paired tests, and to tell
failures apart: the task phase of the last step, ``reach`` / ``grasp`` / ``carry`` / ``place``,
and the time [s] the gripper had stayed within ``constants.STILL_RADIUS`` of where it stopped;
a timeout with a long still time is a stall, for a success it includes the place primitive)."""
OPTIONAL_EPISODE_FIELDS = frozenset({"goal_error_reach", "rescue_time"})
"""Of those, the ones a mode may not have (None in the JSON): no intent model, no ``g*``; no
motion policy, so no deadlock rescue (``rescue_time`` [s]: time a_r came from the rescue)."""


def per_episode(per_mode: dict[str, list[dict[str, Any]]]) -> dict[str, dict[str, list[Any]]]:
    """Column-wise per-episode attributes of every mode."""
    return {
        mode: {
            k: [a.get(k) if k in OPTIONAL_EPISODE_FIELDS else a[k] for a in attrs]
            for k in EPISODE_FIELDS
        }
        for mode, attrs in per_mode.items()
    }
