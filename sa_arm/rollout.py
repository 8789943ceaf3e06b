"""Run episodes of a shared-control mode with a population of operators in a world.

One shared-control step: the operator sees the world and returns ``a_u`` and a
grasp press; the mode's assistance turns ``a_u`` into ``a_s``; the world steps with ``a_s``.
Every field of every step is recorded.

Episodes are described by :class:`EpisodeSpec` (scene, participant, seed) and grouped into
fixed-size chunks (:data:`CHUNK_SIZE`, independent of the worker count). A chunk is one job for
:mod:`sa_arm.parallel`; in the planar world it runs as one batch. Each episode draws all its
randomness from its own seed, so results are bit-identical on every backend.
"""

from __future__ import annotations

import importlib
import inspect
import logging
import math
import os
import sys
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sa_arm import __version__
from sa_arm.constants import DT, MAX_STEPS, N_OBJECTS
from sa_arm.errors import InvalidCommandError, OperatorError, UnknownNameError
from sa_arm.geometry import signed_angle
from sa_arm.modes import ModeConfig, build_mode
from sa_arm.operators.base import (
    BatchOfOperators,
    Operator,
    OperatorBatch,
    accepts,
    describe,
    device_speed,
    real_array,
)
from sa_arm.operators.corruptions import corrupt, parse_corruption
from sa_arm.operators.participant import SimulatedParticipants
from sa_arm.operators.population import participant
from sa_arm.parallel import imap_jobs
from sa_arm.scene import Scene
from sa_arm.stillness import Stillness
from sa_arm.worlds.base import Outcome, Phase

log = logging.getLogger(__name__)

CHUNK_SIZE = 64
"""Episodes per job (planar: one batch)."""
ARM_CHUNK_SIZE = 2
"""Episodes per job on the arm (run one after another in a worker)."""
WORLDS = ("planar", "arm")


@dataclass(frozen=True)
class OperatorSpec:
    """How to build the operator of each episode.

    Attributes:
        factory: ``"module:factory"`` of a user's model (``factory(seed) -> Operator``), or
            None for the simulated participants.
        corruption: ``None``, ``"laggy:P"`` or ``"noisy:EPS"`` (see
            :mod:`sa_arm.operators.corruptions`).
    """

    factory: str | None = None
    corruption: str | None = None

    def check(self) -> None:
        """Load the factory and parse the corruption once, so that a bad spec fails before
        any episode runs (:func:`load_factory`, :func:`parse_corruption` name the problem)."""
        if self.factory is not None:
            load_factory(self.factory)
        if self.corruption:
            parse_corruption(self.corruption)


@dataclass(frozen=True)
class EpisodeSpec:
    """One episode: its scene (JSON), participant name (simulated operators) and seed."""

    index: int
    scene_json: str
    participant: str
    seed: int


@dataclass(frozen=True)
class RolloutJob:
    """A chunk of episodes of one mode in one world."""

    world: str
    mode: str
    episodes: tuple[EpisodeSpec, ...]
    operator: OperatorSpec = OperatorSpec()
    mode_config: ModeConfig = ModeConfig()
    max_steps: int = MAX_STEPS
    record: bool = True
    world_options: dict[str, Any] = field(default_factory=dict)


@dataclass
class EpisodeResult:
    """A finished episode: per-step arrays (if recorded) and per-episode attributes."""

    steps: dict[str, np.ndarray]
    attrs: dict[str, Any]


def episode_seed(seed: int, index: int) -> int:
    """The seed of episode ``index`` of a run seeded with ``seed`` (a 31-bit int)."""
    return int(np.random.SeedSequence([int(seed), int(index)]).generate_state(1)[0] >> 1)


def load_factory(spec: str) -> Callable[[int], Operator]:
    """Import ``module:factory`` (a user's operator model).

    Like ``python -m``, the current directory is put on ``sys.path`` (first, if it is not
    there yet) so that a module next to the user's script is found; it stays there, since
    the module may import its neighbours later. Raises ``ValueError`` naming the spec if the
    module or the name cannot be loaded (a syntax error: with its file and line), or the name
    is not callable.
    """
    module, sep, attr = spec.partition(":")
    if not sep or not module or not attr:
        raise ValueError(f"--operator: expected 'module:factory', got {spec!r}")
    if module.startswith("."):  # importlib would raise a bare TypeError (needs a package)
        raise ValueError(
            f"--operator {spec!r}: cannot load a relative module name{_path_hint(module, attr)}"
        )
    if os.getcwd() not in sys.path:  # like `python -m`: the user's module in the current folder
        sys.path.insert(0, os.getcwd())
    try:
        obj = getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError) as exc:
        hint = _path_hint(module, attr) or _shadow_hint(module)
        raise ValueError(f"--operator {spec!r}: cannot load ({exc}){hint}") from None
    except SyntaxError as exc:  # the module's own source; no frame of it is on the stack
        raise ValueError(
            f"--operator {spec!r}: cannot load: {type(exc).__name__} in {exc.filename}, line "
            f"{exc.lineno}: {exc.msg}"
        ) from None
    if not callable(obj):
        raise ValueError(f"--operator {spec!r}: {attr} is not callable")
    return obj


def _path_hint(module: str, attr: str) -> str:
    """A hint for a ``--operator`` module given as a file path (``my_operator.py``,
    ``./models/my_operator.py``), else ""."""
    if not (module.endswith(".py") or "/" in module or "\\" in module):
        return ""
    name = os.path.basename(module.replace("\\", "/")).removesuffix(".py")
    return (
        f"; {module!r} looks like a file path: give the module name, as for `python -m`, "
        f"e.g. '{name}:{attr}' from the folder that holds {name}.py"
    )


def _shadow_hint(module: str) -> str:
    """A hint for a ``--operator`` module whose name another, already imported module holds
    (a user's ``operator.py`` or ``random.py`` beside the standard library's), else ""."""
    mine = os.path.join(os.getcwd(), *module.split(".")) + ".py"
    if module not in sys.modules or not os.path.isfile(mine):  # not imported: its own error
        return ""
    loaded = getattr(sys.modules[module], "__file__", None)
    if loaded and os.path.samefile(loaded, mine):
        return ""
    where = f" ({loaded})" if loaded else " (built in)"
    return (
        f"; {module!r} is another module{where}, which hides ./{module.replace('.', '/')}.py: "
        "rename your file"
    )


def operator_from_factory(factory: Callable[[int], Any], seed: int, spec: str) -> Operator:
    """``factory(seed)``, checked (:func:`checked_operator`).

    Raises:
        OperatorError: the call failed (names the factory, the seed and the reason), or it
            returned no Operator.
    """
    try:
        obj = factory(seed)
    except Exception as exc:
        raise OperatorError(
            f"--operator {spec}: factory({seed}) failed: {type(exc).__name__}: {exc}"
        ) from exc
    return checked_operator(obj, spec)


def checked_operator(obj: object, spec: str) -> Operator:
    """``obj`` if it implements :class:`Operator` (``reset`` and ``act``), else a clear error.

    Raises:
        OperatorError: names the factory and what the object it returned lacks.
    """
    if isinstance(obj, type):
        raise OperatorError(
            f"--operator {spec}: the factory returned the class {obj.__name__}, not an "
            f"instance; return {obj.__name__}(...)"
        )
    missing = [f"{m}()" for m in ("reset", "act") if not callable(getattr(obj, m, None))]
    if missing:
        raise OperatorError(
            f"--operator {spec}: the factory returned {type(obj).__name__}, which lacks "
            f"{' and '.join(missing)}; it must return an Operator "
            f"(sa_arm.operators.base: reset(scene), act(view) -> (velocity, grasp))"
        )
    calls = {"reset": ("scene",), "act": ("view",), "describe": ()}
    for method, args in calls.items():
        fn = getattr(obj, method, None)
        if callable(fn) and not accepts(fn, len(args)):
            raise OperatorError(
                f"--operator {spec}: {type(obj).__name__}.{method}{_signature(fn)} cannot be "
                f"called as {method}({', '.join(args)}); the Operator protocol "
                f"(sa_arm.operators.base) calls reset(scene), act(view) and describe()"
            )
    return obj  # type: ignore[return-value]


def _signature(fn: Callable[..., Any]) -> str:
    """``fn``'s signature as text, e.g. ``(self)`` -> ``()`` for a bound method."""
    try:
        return str(inspect.signature(fn))
    except ValueError:
        return "(...)"


def build_operators(
    specs: Sequence[EpisodeSpec], scenes: Sequence[Scene], op: OperatorSpec
) -> OperatorBatch:
    """The batched operator of a chunk, reset for its episodes."""
    seeds = [s.seed for s in specs]
    if op.factory is None:
        batch: OperatorBatch = SimulatedParticipants([participant(s.participant) for s in specs])
    else:
        factory = load_factory(op.factory)
        ops = [operator_from_factory(factory, seed, op.factory) for seed in seeds]
        _check_distinct(ops, seeds, op.factory)
        batch = BatchOfOperators(ops)
    if op.corruption:
        batch = corrupt(batch, op.corruption)
    batch.reset(scenes, seeds)
    return batch


def _check_distinct(ops: Sequence[Operator], seeds: Sequence[int], spec: str) -> None:
    """Refuse one object returned for two episodes of a chunk: they run side by side, so its
    ``reset`` for the later episode would overwrite the earlier one's target and state.

    Raises:
        OperatorError: names the factory and the two seeds.
    """
    first: dict[int, int] = {}
    for op, seed in zip(ops, seeds):
        if id(op) in first:
            raise OperatorError(
                f"--operator {spec}: factory({first[id(op)]}) and factory({seed}) returned the "
                f"same {type(op).__name__} object; return a new operator for each episode (the "
                "episodes of a chunk run side by side, each with its own state)"
            )
        first[id(op)] = seed


# --- the planar world ---------------------------------------------------------------------------
def run_planar(job: RolloutJob) -> list[EpisodeResult]:
    """Run one chunk in the planar world as one batch."""
    from sa_arm.worlds.planar import PlanarWorldBatch

    scenes = [Scene.from_json(s.scene_json) for s in job.episodes]
    world = PlanarWorldBatch(scenes, max_steps=job.max_steps)
    operators = build_operators(job.episodes, scenes, job.operator)
    assist = build_mode(job.mode, job.mode_config)
    view = world.view()
    assist.reset(view, targets=world.target.copy())
    rec = _Recorder(len(scenes), job.max_steps, job.record)
    logged = np.zeros(len(scenes), dtype=bool)
    while not world.done.all():
        a_u, press = operators.act(view)
        a_u = _checked_operator_output(a_u, press, len(scenes))
        out = _safe(assist.step(view, a_u), a_u, logged, rec.t)
        if out.grasp is not None:
            press = press | out.grasp
        a_s = np.where(world.done[:, None], 0.0, out.a_s)
        rec.record(view, world, a_u, out, press)
        view, _, _ = world.step(a_s, press)
        rec.after_step(world)
    return rec.results(job, scenes, operators, world.outcome)


def _safe(out: Any, a_u: np.ndarray, logged: np.ndarray | None = None, step: int = -1) -> Any:
    """Rows whose shared command is not finite fall back to direct control (alpha = 0).

    Args:
        out: The assistance's output of this step (changed in place and returned).
        a_u: The person's commands (N, 2) [m/s].
        logged: Rows (N,) [bool] whose fallback was logged already in this episode, updated
            in place: each episode is logged once, at its first such step (None: every step).
        step: This step of the episode (0-based) for the log [steps]; -1: not known.
    """
    bad = ~np.isfinite(out.a_s).all(axis=1) | ~np.isfinite(out.alpha)
    if bad.any():
        new = bad if logged is None else bad & ~logged
        if logged is not None:
            logged |= bad
        if new.any():
            log.warning(
                "assistance gave NaN/inf%s in %d episode(s) (rows %s); direct control "
                "(alpha = 0) on every such step, recorded as fallback",
                f" at step {step}" if step >= 0 else "",
                new.sum(),
                np.flatnonzero(new)[:10].tolist(),
            )
        out.a_s = np.where(bad[:, None], a_u, out.a_s)
        out.alpha = np.where(bad, 0.0, out.alpha)
        out.fallback = out.fallback | bad
    return out


def _checked_operator_output(a_u: np.ndarray, press: np.ndarray, n: int) -> np.ndarray:
    """The operator's commands (n, 2) [m/s], checked, at most ``MAX_SPEED`` fast
    (:func:`~sa_arm.operators.base.device_speed`)."""
    a_u = real_array(a_u, "a_u")
    if a_u.shape != (n, 2):
        raise InvalidCommandError(f"a_u: operator returned shape {a_u.shape}, expected ({n}, 2)")
    if np.asarray(press).shape != (n,):
        raise InvalidCommandError(
            f"grasp: operator returned shape {np.shape(press)}, expected ({n},)"
        )
    if not np.isfinite(a_u).all():
        rows = np.flatnonzero(~np.isfinite(a_u).all(axis=1))[:5].tolist()
        raise InvalidCommandError(f"a_u: operator returned NaN or inf in rows {rows}")
    return device_speed(a_u)


class _Recorder:
    """Collects per-step fields of N episodes into preallocated arrays."""

    FIELDS: dict[str, tuple[tuple[int, ...], type]] = {
        "time": ((), float),
        "position": ((2,), float),
        "velocity": ((2,), float),
        "a_u": ((2,), float),
        "a_r": ((2,), float),
        "a_s": ((2,), float),
        "alpha": ((), float),
        "grasp": ((), bool),
        "phase": ((), np.int8),
        "held": ((), np.int8),
        "goal_position": ((2,), float),
        "goal_index": ((), np.int8),
        "contact": ((), bool),
        "fallback": ((), bool),
        "intent_scores": ((N_OBJECTS,), float),
        "g_star": ((), np.int8),
    }

    def __init__(self, n: int, max_steps: int, enabled: bool) -> None:
        self.n = n
        self.enabled = enabled
        self.t = 0
        self.length = np.zeros(n, dtype=np.int64)
        self.path_length = np.zeros(n)
        self.disagreement_sum = np.zeros(n)
        self.disagreement_count = np.zeros(n)
        self.alpha_sum = np.zeros(n)
        self.fallback_any = np.zeros(n, dtype=bool)
        self.override_steps: np.ndarray | None = None  # modes NAME+override only
        self.rescue_steps: np.ndarray | None = None  # modes with pi_r (its deadlock rescue)
        self.primitive_steps = np.zeros(n, dtype=np.int64)
        self.reach_steps = np.zeros(n, dtype=np.int64)  # reach steps with a predicted goal
        self.goal_wrong = np.zeros(n, dtype=np.int64)  # ... where it was not the target
        self.has_scores = False
        self.has_g_star = False
        self._last_pos: np.ndarray | None = None
        self.stillness = Stillness()  # ``still_time_at_end``: a stall is a long still timeout
        self.last_phase = np.zeros(n, dtype=np.int64)  # task phase of the last live step
        if enabled:
            self.buf: dict[str, np.ndarray] = {
                k: np.zeros((max_steps + 1, n, *shape), dtype=dt)
                for k, (shape, dt) in self.FIELDS.items()
            }

    def record(self, view: Any, world: Any, a_u: np.ndarray, out: Any, press: np.ndarray) -> None:
        live = ~world.done
        self.length += live
        self._last_pos = view.position
        self.stillness.update(view.position, live)
        self.last_phase = np.where(live, view.phase, self.last_phase)
        # Disagreement between the person's and the shared command [deg], where both move.
        nu = np.linalg.norm(a_u, axis=1)
        ns = np.linalg.norm(out.a_s, axis=1)
        both = live & (nu > 1e-6) & (ns > 1e-6)
        # atan2 form: exactly 0 for parallel commands (arccos of a rounded cosine is ~1e-6 deg)
        angle = np.degrees(np.abs(signed_angle(a_u, out.a_s)))
        self.disagreement_sum += np.where(both, angle, 0.0)
        self.disagreement_count += both
        self.alpha_sum += np.where(live, out.alpha, 0.0)
        self.fallback_any |= live & out.fallback
        if out.override is not None:
            if self.override_steps is None:
                self.override_steps = np.zeros(self.n, dtype=np.int64)
            self.override_steps += live & out.override
        if out.rescue is not None:
            if self.rescue_steps is None:
                self.rescue_steps = np.zeros(self.n, dtype=np.int64)
            self.rescue_steps += live & out.rescue
        if out.g_star is not None:
            reach = live & (view.phase == int(Phase.REACH))
            self.reach_steps += reach
            self.goal_wrong += reach & (np.asarray(out.g_star) != world.target)
        if out.scores is not None:
            self.has_scores = True
        if out.g_star is not None:
            self.has_g_star = True
        if not self.enabled:
            return
        t = self.t
        b = self.buf
        carry = view.phase >= int(Phase.CARRY)
        target = world.target
        b["time"][t] = view.time
        b["position"][t] = view.position
        b["velocity"][t] = view.velocity
        b["a_u"][t] = a_u
        b["a_r"][t] = out.a_r
        b["a_s"][t] = out.a_s
        b["alpha"][t] = out.alpha
        b["grasp"][t] = press
        b["phase"][t] = view.phase
        b["held"][t] = view.held
        b["goal_position"][t] = np.where(
            carry[:, None], view.place, view.objects[np.arange(self.n), target]
        )
        b["goal_index"][t] = np.where(carry, N_OBJECTS, target)
        b["contact"][t] = world.contact
        b["fallback"][t] = out.fallback
        if out.scores is not None:
            b["intent_scores"][t] = out.scores
        if out.g_star is not None:
            b["g_star"][t] = out.g_star

    def after_step(self, world: Any) -> None:
        # the world's own count: the press step of a grasp or place holds the gripper too,
        # though its view shows the phase before the press (as the arm counts its primitives)
        self.primitive_steps += world.held_by_primitive
        if self._last_pos is not None:
            moved = np.linalg.norm(world.position - self._last_pos, axis=1)
            self.path_length += moved
        self.t += 1

    def results(
        self, job: RolloutJob, scenes: Sequence[Scene], operators: Any, outcome: np.ndarray
    ) -> list[EpisodeResult]:
        out = []
        for i, spec in enumerate(job.episodes):
            length = int(self.length[i])
            steps: dict[str, np.ndarray] = {}
            if self.enabled:
                kept = {"intent_scores": self.has_scores, "g_star": self.has_g_star}
                for k in self.FIELDS:
                    if not kept.get(k, True):
                        continue
                    steps[k] = np.ascontiguousarray(self.buf[k][:length, i])
            oc = Outcome(int(outcome[i]))
            count = self.disagreement_count[i]
            reach = self.reach_steps[i]
            attrs = {
                "index": spec.index,
                "seed": spec.seed,
                "world": job.world,
                "mode": job.mode,
                "participant": spec.participant if job.operator.factory is None else "",
                "operator": describe_operator(operators, i),
                "scene": spec.scene_json,
                "sa_arm_version": __version__,
                "outcome": oc.name.lower(),
                "success": bool(oc == Outcome.SUCCESS),
                "completion_time": length * DT,
                "path_length": float(self.path_length[i]),
                "disagreement_deg_mean": float(self.disagreement_sum[i] / count)
                if count
                else math.nan,
                "alpha_mean": float(self.alpha_sum[i] / max(length, 1)),
                "fallback": bool(self.fallback_any[i]),
                "primitive_time": float(self.primitive_steps[i] * DT),
                "completion_time_planar": float((length - self.primitive_steps[i]) * DT),
                "num_samples": length,
                "final_phase": Phase(int(self.last_phase[i])).name.lower(),
                "still_time_at_end": float(self.stillness.steps[i] * DT),
            }
            if self.override_steps is not None:  # time the person overrode a stall [s]
                attrs["override_time"] = float(self.override_steps[i] * DT)
            if self.rescue_steps is not None:  # time a_r came from the deadlock rescue [s]
                attrs["rescue_time"] = float(self.rescue_steps[i] * DT)
            if reach:  # only modes that predicted a goal (``AssistOutput.g_star``)
                attrs["goal_error_reach"] = float(self.goal_wrong[i] / reach)
            out.append(EpisodeResult(steps, attrs))
        return out


def describe_operator(operators: Any, i: int) -> dict[str, Any]:
    """Parameters of row ``i``'s operator: a batch's ``describe(i)``, else ``describe()``.

    Raises:
        OperatorError: a ``describe`` returned something other than a dict.
    """
    from sa_arm.operators.base import described

    fn = getattr(operators, "describe", None)
    if callable(fn) and _takes_row(fn):
        return described(fn(i), f"{type(operators).__name__}.describe({i})")
    return describe(operators)


def _takes_row(fn: Any) -> bool:
    """Whether ``fn`` can be called with one positional argument (a batch row)."""
    return accepts(fn, 1)


# --- running many ------------------------------------------------------------------------------
def run_job(job: RolloutJob) -> list[EpisodeResult]:
    """Run one chunk in its world."""
    if job.world == "planar":
        return run_planar(job)
    if job.world == "arm":
        from sa_arm.arm_rollout import run_arm

        return run_arm(job)
    raise UnknownNameError("world", job.world, WORLDS)


def make_jobs(
    world: str,
    mode: str,
    specs: Sequence[EpisodeSpec],
    operator: OperatorSpec = OperatorSpec(),
    mode_config: ModeConfig = ModeConfig(),
    max_steps: int = MAX_STEPS,
    record: bool = True,
    chunk_size: int | None = None,
    world_options: dict[str, Any] | None = None,
) -> list[RolloutJob]:
    """Split episodes into fixed-size jobs (:data:`CHUNK_SIZE`, or :data:`ARM_CHUNK_SIZE`).

    ``world_options``: keyword arguments of the world (the arm's, e.g. ``ee_max_jerk``)."""
    if world not in WORLDS:
        raise UnknownNameError("world", world, WORLDS)
    if world_options and world != "arm":
        raise ValueError(f"world_options {sorted(world_options)}: only the arm world takes options")
    operator.check()
    if chunk_size is None:
        chunk_size = CHUNK_SIZE if world == "planar" else ARM_CHUNK_SIZE
    return [
        RolloutJob(
            world,
            mode,
            tuple(specs[i : i + chunk_size]),
            operator,
            mode_config,
            max_steps,
            record,
            dict(world_options or {}),
        )
        for i in range(0, len(specs), chunk_size)
    ]


def iter_rollouts(
    jobs: Sequence[RolloutJob],
    backend: str = "process",
    workers: int | None = None,
    desc: str = "episodes",
    progress: bool = True,
) -> Iterator[EpisodeResult]:
    """Yield every episode of ``jobs`` in order, running the jobs on ``backend``."""
    for results in imap_jobs(
        run_job, jobs, backend=backend, workers=workers, desc=desc, progress=progress
    ):
        yield from results


def run_rollouts(jobs: Sequence[RolloutJob], **kwargs: Any) -> list[EpisodeResult]:
    """List form of :func:`iter_rollouts`."""
    return list(iter_rollouts(jobs, **kwargs))


__all__ = [
    "CHUNK_SIZE",
    "EpisodeResult",
    "EpisodeSpec",
    "OperatorSpec",
    "RolloutJob",
    "episode_seed",
    "iter_rollouts",
    "make_jobs",
    "run_job",
    "run_rollouts",
]
