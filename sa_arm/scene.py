"""Scenes of the pick-and-place task: objects, hidden target, place location, obstacles.

A scene lives in the planar workspace ``[0, W] x [0, H]`` [m] of :mod:`sa_arm.constants`. The
gripper starts near the bottom edge (the operator's side), the four square objects lie in a band
near the top, the place location near the bottom, and obstacles (``obstacles`` family only) in the
band between, so that they stand in the way of both the reach and the carry.

Sampling is seeded and enforces minimum separations; every object and the place location are
checked to be reachable from the start through free space with a clearance of at least
:data:`PATH_CLEARANCE`, by a breadth-first search over a 5 mm grid.
"""

from __future__ import annotations

import json
import math
import os
from collections import deque
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sa_arm.atomic import write_text
from sa_arm.constants import (
    MAX_OBSTACLES,
    MAX_PLACE_RADIUS,
    N_OBJECTS,
    OBJECT_SIDE_RANGE,
    PLACE_RADIUS,
    WORKSPACE_SIZE,
)
from sa_arm.errors import SceneError, UnknownNameError
from sa_arm.geometry import OBSTACLE_FEATURES, scene_sdf
from sa_arm.scene_checks import check_family_name, check_obstacle, check_seed

SCENE_FORMAT_VERSION = 1

# Sampling bands [m] (x range shared by all; y ranges per role).
X_RANGE = (0.04, 0.36)
START_Y = (0.03, 0.08)
PLACE_Y = (0.04, 0.11)
OBJECT_Y = (0.25, 0.36)
OBSTACLE_Y = (0.14, 0.21)
MIN_OBJECT_SEPARATION = 0.075
"""Centre-to-centre distance between objects [m]; grasp regions never overlap."""
MIN_START_PLACE_SEPARATION = 0.08
"""Distance between start and place location [m]."""
OBSTACLE_CLEARANCE = 0.04
"""Distance from an obstacle surface to the start, objects and place location [m]."""
PATH_CLEARANCE = 0.015
"""Free-space clearance a path to every object and the place location must have [m]."""
DISC_RADIUS_RANGE = (0.02, 0.045)
BOX_HALF_X_RANGE = (0.02, 0.07)
BOX_HALF_Y_RANGE = (0.012, 0.03)


@dataclass(frozen=True)
class Disc:
    """A disc obstacle: ``center`` [m], ``radius`` [m]."""

    center: tuple[float, float]
    radius: float

    def encode(self) -> list[float]:
        return [1.0, 0.0, self.center[0], self.center[1], self.radius, self.radius]

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "disc", "center": list(self.center), "radius": self.radius}


@dataclass(frozen=True)
class Box:
    """An axis-aligned box obstacle: ``center`` [m], ``half_extents`` (hx, hy) [m]."""

    center: tuple[float, float]
    half_extents: tuple[float, float]

    def encode(self) -> list[float]:
        return [1.0, 1.0, *self.center, *self.half_extents]

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "box", "center": list(self.center), "half_extents": list(self.half_extents)}


Obstacle = Disc | Box


def checked_obstacles(
    obstacles: Iterable[object], workspace: tuple[float, float] = WORKSPACE_SIZE
) -> tuple[Obstacle, ...]:
    """``obstacles`` as discs and boxes of float centres and sizes [m], or a SceneError naming
    ``obstacles[i]`` and the field (:func:`sa_arm.scene_checks.check_obstacle`: a finite
    centre inside ``workspace`` (W, H) [m], finite sizes > 0 m)."""
    out: list[Obstacle] = []
    for i, obs in enumerate(obstacles):
        if isinstance(obs, Disc):
            center, (radius,) = check_obstacle(i, obs.center, obs.radius, 1, workspace)
            out.append(Disc(center, radius))
        elif isinstance(obs, Box):
            center, (hx, hy) = check_obstacle(i, obs.center, obs.half_extents, 2, workspace)
            out.append(Box(center, (hx, hy)))
        else:
            raise SceneError(f"obstacles[{i}]: expected a Disc or a Box, got {type(obs).__name__}")
    return tuple(out)


@dataclass(frozen=True)
class Scene:
    """One pick-and-place scene.

    Attributes:
        objects: Object centres, shape (4, 2) [m].
        object_sides: Side length of each square object, shape (4,) [m].
        target: Index of the operator's hidden target object. Only the operator (and the
            evaluation) may read it; policies are given the objects without it.
        place: Centre of the place location [m].
        start: Initial gripper position [m].
        obstacles: 0 to 3 discs or boxes.
        family: The family the scene was sampled from (``open`` or ``obstacles``).
        place_radius: Radius of the place location [m].
        seed: The seed it was sampled with, if any.

    Raises:
        SceneError: a field no world can run, naming it: points outside the workspace or not
            finite, sides or place radius out of range, a target that is not an object index,
            an obstacle with a centre outside the workspace or a size <= 0 m or not finite, a
            family not in :data:`SCENE_FAMILIES`, a seed that is not an integer >= 0
            (:mod:`sa_arm.scene_checks`).
    """

    objects: np.ndarray
    object_sides: np.ndarray
    target: int
    place: np.ndarray
    start: np.ndarray
    obstacles: tuple[Obstacle, ...] = ()
    family: str = "open"
    place_radius: float = PLACE_RADIUS
    seed: int | None = None
    workspace: tuple[float, float] = field(default=WORKSPACE_SIZE)

    def __post_init__(self) -> None:
        objects = np.asarray(self.objects, dtype=float)
        sides = np.asarray(self.object_sides, dtype=float)
        object.__setattr__(self, "objects", objects)
        object.__setattr__(self, "object_sides", sides)
        object.__setattr__(self, "place", np.asarray(self.place, dtype=float))
        object.__setattr__(self, "start", np.asarray(self.start, dtype=float))
        object.__setattr__(self, "obstacles", tuple(self.obstacles))
        object.__setattr__(self, "workspace", tuple(float(w) for w in self.workspace))
        if len(self.workspace) != 2:
            raise SceneError(f"workspace: expected (width, height) [m], got {self.workspace}")
        if objects.shape != (N_OBJECTS, 2):
            raise SceneError(f"objects: expected shape ({N_OBJECTS}, 2), got {objects.shape}")
        if sides.shape != (N_OBJECTS,) or not np.all(np.isfinite(sides) & (sides > 0)):
            raise SceneError(
                f"object_sides: expected {N_OBJECTS} finite positive sides, got {sides}"
            )
        t = self.target
        if isinstance(t, bool) or not isinstance(t, int | np.integer | float | np.floating):
            raise SceneError(f"target: expected an object index, got {t!r}")
        if not (float(t).is_integer() and 0 <= int(t) < N_OBJECTS):
            raise SceneError(f"target: expected an index in [0, {N_OBJECTS}), got {t}")
        object.__setattr__(self, "target", int(t))
        r = float(self.place_radius)
        if not (math.isfinite(r) and 0 < r <= MAX_PLACE_RADIUS):
            raise SceneError(
                f"place_radius: expected a radius in (0, {MAX_PLACE_RADIUS}] m, got {r}"
            )
        if len(self.obstacles) > MAX_OBSTACLES:
            raise SceneError(
                f"obstacles: at most {MAX_OBSTACLES} are supported, got {len(self.obstacles)}"
            )
        if not np.allclose(self.workspace, WORKSPACE_SIZE):
            raise SceneError(
                f"workspace: this package's workspace is {WORKSPACE_SIZE} m, the scene's is "
                f"{self.workspace} m"
            )
        for name in ("place", "start"):
            p = getattr(self, name)
            if p.shape != (2,):
                raise SceneError(f"{name}: expected shape (2,), got {p.shape}")
        for name, p in (("objects", objects), ("place", self.place), ("start", self.start)):
            if not np.all(np.isfinite(p)) or np.any(p < 0) or np.any(p > np.array(self.workspace)):
                raise SceneError(f"{name}: outside the workspace {self.workspace} m: {p.tolist()}")
        object.__setattr__(self, "obstacles", checked_obstacles(self.obstacles, self.workspace))
        object.__setattr__(self, "family", check_family_name(self.family, SCENE_FAMILIES))
        object.__setattr__(self, "seed", check_seed(self.seed))

    # --- derived views ------------------------------------------------------------------
    @property
    def grasp_radii(self) -> np.ndarray:
        """Grasp radius of each object [m]: half its side (the gripper is over the object)."""
        return self.object_sides / 2.0

    @property
    def target_position(self) -> np.ndarray:
        """Centre of the hidden target [m]."""
        return self.objects[self.target]

    def obstacle_array(self) -> np.ndarray:
        """Fixed-size obstacle encoding, shape (MAX_OBSTACLES, 6); see :mod:`sa_arm.geometry`."""
        out = np.zeros((MAX_OBSTACLES, OBSTACLE_FEATURES))
        for i, obs in enumerate(self.obstacles):
            out[i] = obs.encode()
        return out

    def with_target(self, target: int) -> Scene:
        """The same scene with another hidden target."""
        return Scene(**{**self.__dict__, "target": int(target)})

    # --- JSON ---------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        return {
            "version": SCENE_FORMAT_VERSION,
            "family": self.family,
            "workspace": list(self.workspace),
            "objects": self.objects.tolist(),
            "object_sides": self.object_sides.tolist(),
            "target": int(self.target),
            "place": self.place.tolist(),
            "place_radius": float(self.place_radius),
            "start": self.start.tolist(),
            "obstacles": [o.to_dict() for o in self.obstacles],
            "seed": self.seed,
        }

    def to_json(self) -> str:
        return json.dumps(self.to_dict())

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Scene:
        """Build a scene from :meth:`to_dict` output, naming any missing or bad field."""
        if not isinstance(d, dict):
            raise SceneError(f"scene: expected a JSON object, got {type(d).__name__}")
        if d.get("version") != SCENE_FORMAT_VERSION:
            raise SceneError(
                f"scene version: expected {SCENE_FORMAT_VERSION}, got {d.get('version')!r}"
            )
        required = ("objects", "object_sides", "target", "place", "start", "obstacles")
        missing = [k for k in required if k not in d]
        if missing:
            raise SceneError(f"scene: missing fields {missing}")
        obstacles: list[Obstacle] = []
        for i, o in enumerate(d["obstacles"]):
            kind = o.get("kind") if isinstance(o, dict) else None
            try:
                if kind == "disc":
                    center = _pair(o["center"], f"obstacles[{i}].center")
                    radius = float(o["radius"])
                    if not (math.isfinite(radius) and radius > 0):
                        raise SceneError(f"obstacles[{i}].radius: expected > 0 m, got {radius}")
                    obstacles.append(Disc(center, radius))
                elif kind == "box":
                    center = _pair(o["center"], f"obstacles[{i}].center")
                    half = _pair(o["half_extents"], f"obstacles[{i}].half_extents")
                    if min(half) <= 0:
                        raise SceneError(
                            f"obstacles[{i}].half_extents: expected > 0 m, got {list(half)}"
                        )
                    obstacles.append(Box(center, half))
                else:
                    raise SceneError(f"obstacles[{i}].kind: expected 'disc' or 'box', got {kind!r}")
            except SceneError:
                raise
            except (KeyError, TypeError, ValueError) as exc:
                raise SceneError(f"obstacles[{i}]: malformed ({exc!r})") from None
        return cls(
            objects=np.asarray(d["objects"], dtype=float),
            object_sides=np.asarray(d["object_sides"], dtype=float),
            target=d["target"],  # checked integral in __post_init__ (2.9 is refused, not 2)
            place=np.asarray(d["place"], dtype=float),
            start=np.asarray(d["start"], dtype=float),
            obstacles=tuple(obstacles),
            family=str(d.get("family", "open")),
            place_radius=float(d.get("place_radius", PLACE_RADIUS)),
            seed=d.get("seed"),
            workspace=tuple(d.get("workspace", WORKSPACE_SIZE)),
        )

    @classmethod
    def from_json(cls, text: str) -> Scene:
        try:
            d = json.loads(text)
        except (json.JSONDecodeError, TypeError) as exc:
            raise SceneError(f"scene JSON: {exc}") from None
        if not isinstance(d, dict):
            raise SceneError(f"scene JSON: expected an object, got a {type(d).__name__}")
        return cls.from_dict(d)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Scene) and self.to_dict() == other.to_dict()

    def __hash__(self) -> int:
        return hash(self.to_json())


# --- sampling ---------------------------------------------------------------------------------
SCENE_FAMILIES: dict[str, tuple[int, int]] = {"open": (0, 0), "obstacles": (1, MAX_OBSTACLES)}
"""Scene families and their (min, max) obstacle counts."""


def check_family(family: str) -> str:
    if family not in SCENE_FAMILIES:
        raise UnknownNameError("scene family", family, SCENE_FAMILIES)
    return family


def _uniform(rng: np.random.Generator, lo_hi: tuple[float, float]) -> float:
    return float(rng.uniform(*lo_hi))


def _sample_obstacle(rng: np.random.Generator) -> Obstacle:
    center = (_uniform(rng, X_RANGE), _uniform(rng, OBSTACLE_Y))
    if rng.random() < 0.5:
        return Disc(center, _uniform(rng, DISC_RADIUS_RANGE))
    return Box(center, (_uniform(rng, BOX_HALF_X_RANGE), _uniform(rng, BOX_HALF_Y_RANGE)))


def reachable(
    start: np.ndarray,
    goals: np.ndarray,
    obstacles: np.ndarray,
    clearance: float = PATH_CLEARANCE,
    resolution: float = 0.005,
) -> np.ndarray:
    """Whether each goal [G, 2] is connected to ``start`` through free space [bool, G].

    Breadth-first search over a grid of ``resolution`` [m] on the cells whose signed distance
    to every obstacle is at least ``clearance`` [m].
    """
    nx = round(WORKSPACE_SIZE[0] / resolution) + 1
    ny = round(WORKSPACE_SIZE[1] / resolution) + 1
    xs = np.linspace(0.0, WORKSPACE_SIZE[0], nx)
    ys = np.linspace(0.0, WORKSPACE_SIZE[1], ny)
    grid = np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1)
    free = scene_sdf(grid, obstacles) >= clearance

    def cell(p: np.ndarray) -> tuple[int, int]:
        return (round(p[0] / resolution), round(p[1] / resolution))

    s = cell(start)
    seen = np.zeros_like(free)
    if free[s]:
        seen[s] = True
        queue = deque([s])
        while queue:
            i, j = queue.popleft()
            for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1)):
                a, b = i + di, j + dj
                if 0 <= a < nx and 0 <= b < ny and free[a, b] and not seen[a, b]:
                    seen[a, b] = True
                    queue.append((a, b))
    return np.array([bool(seen[cell(g)]) for g in goals])


def _natural(value: object) -> bool:
    """Whether ``value`` is an integer >= 0 (a bool is not)."""
    return not isinstance(value, bool) and isinstance(value, int | np.integer) and bool(value >= 0)


def sample_scene(family: str, seed: int, target: int | None = None) -> Scene:
    """Sample one scene of ``family`` deterministically from ``seed``.

    Raises:
        UnknownNameError: ``family`` is not one of :data:`SCENE_FAMILIES`.
        ValueError: ``seed`` is not a non-negative integer.
    """
    lo, hi = SCENE_FAMILIES[check_family(family)]
    if not _natural(seed):
        raise ValueError(f"seed: expected a non-negative integer, got {seed!r}")
    rng = np.random.default_rng([seed, 0x5CE7E])
    for _ in range(1000):
        start = np.array([_uniform(rng, X_RANGE), _uniform(rng, START_Y)])
        place = np.array([_uniform(rng, X_RANGE), _uniform(rng, PLACE_Y)])
        if np.linalg.norm(place - start) < MIN_START_PLACE_SEPARATION:
            continue
        objects: list[np.ndarray] = []
        for _ in range(200):
            cand = np.array([_uniform(rng, X_RANGE), _uniform(rng, OBJECT_Y)])
            if all(np.linalg.norm(cand - o) >= MIN_OBJECT_SEPARATION for o in objects):
                objects.append(cand)
                if len(objects) == N_OBJECTS:
                    break
        if len(objects) < N_OBJECTS:
            continue
        sides = rng.uniform(*OBJECT_SIDE_RANGE, size=N_OBJECTS)
        n_obs = int(rng.integers(lo, hi + 1))
        obstacles: list[Obstacle] = []
        keypoints = np.vstack([start, place, *objects])
        for _ in range(200):
            if len(obstacles) == n_obs:
                break
            obs = _sample_obstacle(rng)
            enc = np.array([obs.encode()])
            if np.min(scene_sdf(keypoints, enc)) < OBSTACLE_CLEARANCE:
                continue
            obstacles.append(obs)
        if len(obstacles) < n_obs:
            continue
        scene = Scene(
            objects=np.array(objects),
            object_sides=sides,
            target=int(rng.integers(N_OBJECTS)) if target is None else int(target),
            place=place,
            start=start,
            obstacles=tuple(obstacles),
            family=family,
            seed=int(seed),
        )
        goals = np.vstack([scene.objects, scene.place])
        if obstacles and not np.all(reachable(start, goals, scene.obstacle_array())):
            continue
        return scene
    raise SceneError(f"could not sample a valid {family!r} scene for seed {seed}")


def sample_scenes(family: str, n: int, seed: int) -> list[Scene]:
    """``n`` scenes of ``family``; scene ``i`` is ``sample_scene(family, seed * 1_000_003 + i)``.

    Raises:
        ValueError: ``n`` below 0, or a seed that is not a non-negative integer.
    """
    check_family(family)
    if not _natural(n):
        raise ValueError(f"n: expected a number of scenes >= 0, got {n!r}")
    return [sample_scene(family, seed * 1_000_003 + i) for i in range(n)]


# --- scene sets on disk ------------------------------------------------------------------------
def save_scene_set(path: str | os.PathLike[str], scenes: Sequence[Scene], **meta: Any) -> None:
    """Write scenes to a JSON file atomically (temporary file, then rename).

    Raises:
        TypeError: ``path`` is not a path, or an entry of ``scenes`` is not a :class:`Scene`
            (e.g. the arguments given the other way round).
    """
    if not isinstance(path, str | os.PathLike):
        raise TypeError(f"save_scene_set(path, scenes): path is a {type(path).__name__}")
    bad = [i for i, x in enumerate(scenes) if not isinstance(x, Scene)][:5]
    if bad or isinstance(scenes, str | os.PathLike):
        raise TypeError(f"save_scene_set(path, scenes): scenes {bad} are not Scene objects")
    payload = {"version": SCENE_FORMAT_VERSION, **meta, "scenes": [s.to_dict() for s in scenes]}
    write_text(path, json.dumps(payload, indent=1))


def load_scene_set(path: str | os.PathLike[str]) -> list[Scene]:
    """Read a scene-set file, naming the file and the scene index of any bad entry."""
    path = Path(path)
    try:
        payload = json.loads(path.read_text())
    except FileNotFoundError:
        raise SceneError(f"{path}: no such scene-set file") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise SceneError(f"{path}: not a JSON scene set ({exc})") from None
    if not isinstance(payload, dict) or "scenes" not in payload:
        raise SceneError(f"{path}: expected an object with a 'scenes' list")
    scenes = []
    if not isinstance(payload["scenes"], list):
        kind = type(payload["scenes"]).__name__
        raise SceneError(f"{path}: 'scenes' is a {kind}, expected a list of scenes")
    for i, d in enumerate(payload["scenes"]):
        try:
            scenes.append(Scene.from_dict(d))
        except (TypeError, ValueError, KeyError) as exc:  # SceneError is a ValueError
            raise SceneError(f"{path}: scene {i}: {exc}") from None
    return scenes


EVAL_SET_SEED = 7_000
"""Seed of the shipped evaluation scene sets (training code samples with other seeds)."""
EVAL_SET_SIZE = 200


def eval_scene_set(family: str) -> list[Scene]:
    """The shipped, fixed evaluation scenes of ``family`` (``assets/scenes/<family>.json``)."""
    from sa_arm.resources import asset_dir

    check_family(family)
    return load_scene_set(asset_dir() / "scenes" / f"{family}.json")


def evaluation_scenes(family: str, scene_set: str | os.PathLike[str] | None = None) -> list[Scene]:
    """The scenes an evaluation runs on: ``scene_set`` (a JSON scene set, e.g. written by
    :func:`save_scene_set`) if given, else the shipped evaluation set of ``family``.

    Raises:
        SceneError: the file is unreadable, empty, or holds scenes of another family (the
            default checkpoints are chosen by family, so a mixed set would be mislabelled).
    """
    check_family(family)
    if scene_set is None:
        return eval_scene_set(family)
    scenes = load_scene_set(scene_set)
    if not scenes:
        raise SceneError(f"{scene_set}: no scenes")
    other = sorted({s.family for s in scenes} - {family})
    if other:
        raise SceneError(
            f"{scene_set}: holds {', '.join(other)} scenes, the run is --scenes {family}"
        )
    return scenes


def _pair(value: Any, name: str) -> tuple[float, float]:
    """A finite ``(x, y)`` pair [m] from JSON, or a :class:`SceneError` naming ``name``."""
    items = tuple(float(v) for v in value)
    if len(items) != 2 or not all(math.isfinite(v) for v in items):
        raise SceneError(f"{name}: expected two finite numbers, got {list(value)}")
    return (items[0], items[1])
