"""The World interface: what every world (planar, arm) shows and accepts.

Everything that decides (operators, intent inference, motion generation, arbitration,
evaluation) talks to a world only through this interface and sees the task *in the plane*:
a :class:`PlanarView` with the gripper's planar position and velocity, the objects, the place
location and obstacles, in the planar workspace frame [m]. The hidden target is not part of the
view.

A world is stepped with a planar shared-control velocity ``a_s`` [m/s] and a grasp flag.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum
from typing import Any, Protocol, runtime_checkable

import numpy as np

from sa_arm.errors import InvalidCommandError
from sa_arm.scene import Scene


def check_max_steps(max_steps: int) -> int:
    """A world's time limit [steps] as an int, refused below 1 (an episode needs a step)."""
    if int(max_steps) < 1:
        raise ValueError(f"max_steps: expected at least 1, got {max_steps}")
    return int(max_steps)


def check_scene(scene: object) -> Scene:
    """``scene`` if it is a :class:`~sa_arm.scene.Scene` whose fields pass the Scene's own
    checks, else a TypeError naming its type (a family name or a scene's dict: sample or load
    it first) or the :class:`~sa_arm.errors.SceneError` naming the field.

    The fields are checked again (a Scene built anew from them, then dropped) because a scene
    can skip ``__init__``: every scene a pool worker runs is unpickled, and a copy or
    ``object.__setattr__`` can change a frozen one. Both worlds refuse the same scenes."""
    if not isinstance(scene, Scene):
        raise TypeError(
            f"scene: expected a sa_arm.scene.Scene, got {type(scene).__name__} {scene!r:.60} "
            "(sample_scene(family, seed) or Scene.from_dict(d) makes one)"
        )
    Scene(**scene.__dict__)
    return scene


def check_grasp(grasp: object, problem: str = "grasp: expected one bool") -> bool:
    """One grasp-button flag as a bool, or an error ``problem`` naming its shape or type.

    Raises:
        InvalidCommandError: an array of more than one value, not a number or bool, or NaN or
            inf (``bool(nan)`` is True: it would press).
    """
    try:
        g = np.asarray(grasp)
    except Exception as exc:  # an array-like's __array__ failed (a tensor that requires grad)
        raise InvalidCommandError(f"{problem}, got {type(grasp).__name__} ({exc})") from None
    if g.size != 1 or g.dtype.kind not in "biuf":
        raise InvalidCommandError(f"{problem}, got {type(grasp).__name__} of shape {g.shape}")
    if g.dtype.kind == "f" and not np.isfinite(g).all():
        raise InvalidCommandError(f"{problem}, got {g.reshape(()).item()}")
    return bool(g.reshape(()))


class Phase(IntEnum):
    """Task phase: reach -> grasp -> carry -> place -> done."""

    REACH = 0
    GRASP = 1
    CARRY = 2
    PLACE = 3
    DONE = 4


class Outcome(IntEnum):
    """How an episode ended (RUNNING while it has not)."""

    RUNNING = 0
    SUCCESS = 1
    WRONG_OBJECT = 2
    """The operator grasped an object that is not the hidden target."""
    DROPPED = 3
    """The object was released outside the place location."""
    TIMEOUT = 4
    FAULT = 5
    """The world could not go on (e.g. the arm's controller failed); see the step info."""


@dataclass(frozen=True)
class PlanarView:
    """What a person at the screen, and a policy, can see of the task, in the plane.

    Arrays may carry a leading batch dimension (one row per episode).

    Attributes:
        time: Time since the episode started [s].
        position: Gripper position (2,) [m].
        velocity: Gripper velocity (2,) [m/s].
        phase: :class:`Phase` as an int.
        held: Index of the held object, -1 if none.
        objects: Current object centres (4, 2) [m] (a held object moves with the gripper).
        object_sides: Object side lengths (4,) [m].
        place: Place location centre (2,) [m].
        place_radius: Place location radius [m].
        obstacles: Obstacle encoding (3, 6) (see :mod:`sa_arm.geometry`).
        start: Initial gripper position (2,) [m].
    """

    time: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    phase: np.ndarray
    held: np.ndarray
    objects: np.ndarray
    object_sides: np.ndarray
    place: np.ndarray
    place_radius: np.ndarray
    obstacles: np.ndarray
    start: np.ndarray

    def row(self, i: int) -> PlanarView:
        """Episode ``i`` of a batched view, as an unbatched view."""
        return PlanarView(**{k: np.asarray(v)[i] for k, v in self.__dict__.items()})

    @staticmethod
    def stack(views: list[PlanarView]) -> PlanarView:
        """A batched view of unbatched ``views`` (one row each)."""
        fields = views[0].__dict__
        return PlanarView(**{k: np.stack([v.__dict__[k] for v in views]) for k in fields})

    @property
    def goal_positions(self) -> np.ndarray:
        """The four objects and the place location (5, 2) [m], the candidate goals."""
        return np.concatenate([self.objects, self.place[..., None, :]], axis=-2)


@dataclass(frozen=True)
class StepResult:
    """What a world returns from one step."""

    view: PlanarView
    done: bool
    outcome: Outcome
    info: dict[str, Any] = field(default_factory=dict)


@runtime_checkable
class World(Protocol):
    """A single-episode world seen in the plane.

    Attributes:
        dt: Decision period [s]: one :meth:`step` advances the world by this much time.
    """

    dt: float

    def reset(self, scene: Scene) -> PlanarView:
        """Start an episode in ``scene``; returns the first view."""
        ...

    def step(self, a_s: np.ndarray, grasp: bool) -> StepResult:
        """Apply the planar velocity command ``a_s`` (2,) [m/s] and the grasp flag for ``dt``.

        Raises:
            sa_arm.errors.InvalidCommandError: ``a_s`` is not a finite (2,) vector.
        """
        ...


def assistance_view(world: Any, view: PlanarView) -> PlanarView:
    """The view the assistance networks read of ``world``'s current ``view``.

    ``world.assistance_view(view)`` where the world defines one (the arm: obstacles grown by
    the gripper's footprint, :mod:`sa_arm.worlds.arm.world`), else ``view`` itself (the planar
    world's gripper is the point the networks were trained on).
    """
    adapt = getattr(world, "assistance_view", None)
    return view if adapt is None else adapt(view)
