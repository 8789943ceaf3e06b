"""Expert datasets: many optimized trajectories over sampled scenes, written to one HDF5 file.

The paper trains the motion network on 3,000 optimized trajectories without obstacles and 24,000
with obstacles. :func:`generate_expert_dataset` reproduces that: scenes are sampled with seeds
disjoint from the shipped evaluation sets (:data:`sa_arm.scene.EVAL_SET_SEED`), start states over
the whole workspace (:mod:`sa_arm.expert.sampling`), one problem per (scene, start, goal); jobs
of :data:`CHUNK` trajectories run through :mod:`sa_arm.parallel`, so the result does not depend
on the backend or the worker count.

HDF5 layout (``format = "sa_arm.expert"``, ``format_version = 1``); N trajectories, horizon T,
S scenes, K = 3 obstacle slots:

===================  ==================  =====================================================
name                 shape / dtype       meaning
===================  ==================  =====================================================
``positions``        (N, T+1, 2) f4      ``x_t`` [m], ``t = 0..T``; ``x_T`` the goal
``velocities``       (N, T+1, 2) f4      ``v_t`` [m/s]
``commands``         (N, T+1, 2) f4      ``u_t`` [m/s], the world command from ``(x_t, v_t)``
``starts``           (N, 4) f8           start ``[x, y, vx, vy]`` [m], [m/s]
``goals``            (N, 2) f8           goal position [m]
``goal_index``       (N,) i1             0-3 an object (reach), 4 the place location (carry)
``scene_index``      (N,) i4             row of ``scenes`` the trajectory belongs to
``obstacles``        (N, K, 6) f8        obstacle encoding of the trajectory's scene
``converged``        (N,) bool           solver converged to a feasible trajectory
``cost``             (N,) f8             final cost [-]
``violation``        (N, 4) f8           excess over speed, accel, clearance, workspace
``iterations``       (N,) i4             solver iterations [-]
``scenes``           (S,) str            scene JSON (:meth:`sa_arm.scene.Scene.to_json`)
===================  ==================  =====================================================

File attributes: ``format``, ``format_version``, ``package_version``, ``family``, ``seed``,
``dt`` [s], ``horizon``, ``solver_config`` (JSON), ``n_trajectories``, ``n_converged``.
"""

from __future__ import annotations

import dataclasses
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sa_arm import __version__
from sa_arm.atomic import replacing
from sa_arm.constants import DT
from sa_arm.errors import DataFileError, SceneError
from sa_arm.expert.dataset_header import header_problem
from sa_arm.expert.optimizer import SolverConfig, TrajectoryResult, optimize_trajectory
from sa_arm.expert.problem import ProblemConfig
from sa_arm.expert.sampling import sample_goal, sample_start
from sa_arm.parallel import imap_jobs
from sa_arm.scene import EVAL_SET_SEED, Scene, check_family, sample_scene

FORMAT = "sa_arm.expert"
FORMAT_VERSION = 1
CHUNK = 40
"""Trajectories per parallel job [-]."""
SEED_STRIDE = 1_000_003
"""Scene ``i`` of a dataset with seed ``s`` is ``sample_scene(family, s * SEED_STRIDE + i)``."""


@dataclass(frozen=True)
class ExpertDatasetConfig:
    """``sa-arm expert``: optimize the Gauss-Newton expert trajectories pi_r imitates.

    In Python: generate_expert_dataset(config).

    Attributes:
        scenes: Scene family, ``open`` or ``obstacles``.
        trajectories: Number of optimized trajectories (the paper: 3000 open, 24000 obstacles).
        out: Output HDF5 path.
        seed: Dataset seed; must differ from the evaluation-set seed.
        per_scene: Trajectories per sampled scene [-].
        backend: ``process``, ``ray`` or ``serial`` (:mod:`sa_arm.parallel`).
        workers: Worker processes (default: the CPUs available).
        progress: Show a progress bar.
        solver: Optimizer settings.
    """

    scenes: str = "open"
    trajectories: int = 3000
    out: str = "data/expert_open.h5"
    seed: int = 1
    per_scene: int = 4
    backend: str = "process"
    workers: int | None = None
    progress: bool = True
    solver: SolverConfig = dataclasses.field(default_factory=SolverConfig)


@dataclass(frozen=True)
class _Job:
    family: str
    seed: int
    first: int
    count: int
    per_scene: int
    solver: SolverConfig


def _run_job(job: _Job) -> dict[str, Any]:
    """Optimize trajectories ``first .. first+count`` of a dataset (a pure function of ``job``)."""
    rows: dict[str, list[Any]] = {k: [] for k in PER_TRAJECTORY}
    scenes: dict[int, str] = {}
    cache: dict[int, Scene] = {}
    for n in range(job.first, job.first + job.count):
        scene_i = n // job.per_scene
        if scene_i not in cache:
            cache[scene_i] = sample_scene(job.family, job.seed * SEED_STRIDE + scene_i)
            scenes[scene_i] = cache[scene_i].to_json()
        scene = cache[scene_i]
        rng = np.random.default_rng([job.seed, n, 0xE4BE])
        p0, v0 = sample_start(rng, scene, job.solver.problem)
        goal, k = sample_goal(rng, scene)
        obstacles = scene.obstacle_array()
        r = optimize_trajectory(p0, v0, goal, obstacles, job.solver)
        append_row(rows, r, p0, v0, goal, k, scene_i, obstacles)
    return {"rows": rows, "scenes": scenes}


def append_row(
    rows: dict[str, list[Any]],
    r: TrajectoryResult,
    p0: np.ndarray,
    v0: np.ndarray,
    goal: np.ndarray,
    goal_index: int,
    scene_index: int,
    obstacles: np.ndarray,
) -> None:
    """Append one optimized trajectory to per-trajectory column lists (the file layout)."""
    viol = r.violation
    for key, value in (
        ("positions", r.positions),
        ("velocities", r.velocities),
        ("commands", r.commands),
        ("starts", np.concatenate([p0, v0])),
        ("goals", goal),
        ("goal_index", goal_index),
        ("scene_index", scene_index),
        ("obstacles", obstacles),
        ("converged", r.converged),
        ("cost", r.cost),
        ("violation", [viol.speed, viol.accel, viol.clearance, viol.workspace]),
        ("iterations", r.iterations),
    ):
        rows[key].append(value)


PER_TRAJECTORY: dict[str, str] = {
    "positions": "f4",
    "velocities": "f4",
    "commands": "f4",
    "starts": "f8",
    "goals": "f8",
    "goal_index": "i1",
    "scene_index": "i4",
    "obstacles": "f8",
    "converged": "bool",
    "cost": "f8",
    "violation": "f8",
    "iterations": "i4",
}


def _check_seed(cfg: ExpertDatasetConfig) -> None:
    if cfg.seed == EVAL_SET_SEED:
        raise SceneError(
            f"seed {cfg.seed} is the evaluation-set seed; expert data must use other seeds"
        )
    for name in ("trajectories", "per_scene"):
        v = getattr(cfg, name)
        if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < 1:
            raise ValueError(f"{name}: expected a whole number >= 1, got {v!r}")


def generate_expert_dataset(cfg: ExpertDatasetConfig) -> dict[str, Any]:
    """Optimize ``cfg.trajectories`` trajectories and write them to ``cfg.out`` atomically.

    Returns:
        Summary: ``path``, ``trajectories``, ``converged_fraction``.
    """
    check_family(cfg.scenes)
    _check_seed(cfg)
    cfg.solver.check()
    jobs = [
        _Job(
            cfg.scenes,
            cfg.seed,
            first,
            min(CHUNK, cfg.trajectories - first),
            cfg.per_scene,
            cfg.solver,
        )
        for first in range(0, cfg.trajectories, CHUNK)
    ]
    cols: dict[str, list[Any]] = {k: [] for k in PER_TRAJECTORY}
    scenes: dict[int, str] = {}
    for out in imap_jobs(_run_job, jobs, cfg.backend, cfg.workers, "expert", cfg.progress):
        for k in PER_TRAJECTORY:
            cols[k].extend(out["rows"][k])
        scenes.update(out["scenes"])
    arrays = {k: np.asarray(cols[k], dtype=dt) for k, dt in PER_TRAJECTORY.items()}
    order = sorted(scenes)
    remap = {s: i for i, s in enumerate(order)}
    arrays["scene_index"] = np.array([remap[int(s)] for s in arrays["scene_index"]], dtype="i4")
    attrs = dataset_attrs(cfg.scenes, cfg.seed, cfg.solver, arrays, cfg.trajectories)
    write_expert_file(Path(cfg.out), arrays, [scenes[s] for s in order], attrs)
    return {
        "path": str(cfg.out),
        "trajectories": cfg.trajectories,
        "converged_fraction": float(arrays["converged"].mean()),
    }


def dataset_attrs(
    family: str,
    seed: int,
    solver: SolverConfig,
    arrays: dict[str, np.ndarray],
    n_trajectories: int,
    **extra: Any,
) -> dict[str, Any]:
    """File attributes of an expert dataset (the layout above), plus ``extra``."""
    return {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "package_version": __version__,
        "family": family,
        "seed": seed,
        "dt": DT,
        "horizon": solver.problem.horizon,
        "solver_config": json.dumps(dataclasses.asdict(solver)),
        "n_trajectories": n_trajectories,
        "n_converged": int(arrays["converged"].sum()),
        **extra,
    }


def write_expert_file(
    path: Path, arrays: dict[str, np.ndarray], scenes: list[str], attrs: dict[str, Any]
) -> None:
    """Write the layout above atomically (temporary file, then ``os.replace``)."""
    import h5py

    path.parent.mkdir(parents=True, exist_ok=True)
    with replacing(path, copy=False) as tmp, h5py.File(tmp, "w") as f:
        for k, v in arrays.items():
            f.create_dataset(k, data=v, compression="gzip" if v.ndim >= 2 else None)
        f.create_dataset("scenes", data=np.array(scenes, dtype=object), dtype=h5py.string_dtype())
        f.attrs.update(attrs)


@dataclass(frozen=True)
class ExpertDataset:
    """An expert dataset in memory (the arrays of the layout above, plus the file attributes)."""

    arrays: dict[str, np.ndarray]
    scenes: list[str]
    attrs: dict[str, Any]

    def __len__(self) -> int:
        return len(self.arrays["goals"])

    @property
    def horizon(self) -> int:
        return int(self.attrs["horizon"])

    @property
    def solver_config(self) -> ProblemConfig:
        d = json.loads(self.attrs["solver_config"])["problem"]
        return ProblemConfig(**d)


FINITE = ("positions", "velocities", "commands", "starts", "goals", "obstacles")
"""Datasets whose converged trajectories (the training samples) must be finite."""


def load_expert_dataset(path: str | os.PathLike[str]) -> ExpertDataset:
    """Read an expert dataset, validating its layout.

    Raises:
        DataFileError: missing file, a directory, an empty file, not HDF5, wrong format or
            version, a missing dataset or attribute, a horizon that is not a positive integer,
            another step ``dt`` than :data:`sa_arm.constants.DT`, a dataset header of the wrong
            shape or dtype (checked before any data is read,
            :mod:`sa_arm.expert.dataset_header`), or NaN or inf in a converged trajectory; the
            message names which.
    """
    import h5py

    path = Path(path)
    if not path.exists():
        raise DataFileError(f"{path}: no such expert dataset")
    if path.is_dir():
        raise DataFileError(f"{path}: a directory, not an expert dataset")
    if path.stat().st_size == 0:
        raise DataFileError(f"{path}: an empty file (0 bytes), not an expert dataset")
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise DataFileError(f"{path}: not an HDF5 file ({exc})") from None
    with f:
        attrs = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}
        if attrs.get("format") != FORMAT:
            raise DataFileError(
                f"{path}: attribute format is {attrs.get('format')!r}, expected {FORMAT!r}"
            )
        if attrs.get("format_version") != FORMAT_VERSION:
            raise DataFileError(
                f"{path}: format_version {attrs.get('format_version')!r}, "
                f"this package reads {FORMAT_VERSION}"
            )
        for key in ("horizon", "dt", "family", "seed", "solver_config", "package_version"):
            if key not in attrs:
                raise DataFileError(f"{path}: missing attribute {key!r}")
        missing = [k for k in (*PER_TRAJECTORY, "scenes") if k not in f]
        if missing:
            raise DataFileError(f"{path}: missing datasets {missing}")
        horizon = attrs["horizon"]
        if isinstance(horizon, bool) or not isinstance(horizon, int | np.integer) or horizon < 1:
            shown = horizon.item() if isinstance(horizon, np.generic) else horizon
            raise DataFileError(f"{path}: attribute 'horizon' is {shown!r}, expected steps >= 1")
        try:
            dt = float(attrs["dt"])
        except (TypeError, ValueError):
            dt = float("nan")
        if not np.isclose(dt, DT, rtol=0.0, atol=1e-12):
            raise DataFileError(f"{path}: attribute 'dt' is {dt} s, this package's step is {DT} s")
        wrong = header_problem(f, attrs, int(horizon))  # before reading: a header may lie
        if wrong:
            raise DataFileError(f"{path}: {wrong}")
        arrays = {k: f[k][()] for k in PER_TRAJECTORY}
        scenes = [s.decode() if isinstance(s, bytes) else str(s) for s in f["scenes"][()]]
    n = len(arrays["goals"])
    if n and (arrays["scene_index"].min() < 0 or arrays["scene_index"].max() >= len(scenes)):
        raise DataFileError(f"{path}: scene_index out of range for {len(scenes)} scenes")
    converged = arrays["converged"]
    for k in FINITE:
        bad = ~np.isfinite(arrays[k].reshape(n, -1)).all(axis=1) & converged
        if bad.any():
            raise DataFileError(
                f"{path}: dataset {k!r} holds NaN or inf in {int(bad.sum())} converged "
                f"trajectories (the first: {int(np.flatnonzero(bad)[0])})"
            )
    return ExpertDataset(arrays=arrays, scenes=scenes, attrs=attrs)
