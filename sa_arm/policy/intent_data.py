"""Recorded episodes -> padded (B, T) sequences of the intent network's inputs and targets.

Episodes (from an HDF5 file, :class:`sa_arm.data.EpisodeFile`, or fresh rollouts) carry the
per-step gripper state, the operator command, the held object and the true current goal
(``goal_position``, ``goal_index``: 0-3 the target object in reach and grasp, 4 the place
location from the carry on); the scene is a per-episode attribute. The objects of each step are
the scene's, with a held object at the gripper (as the planar world shows them).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from sa_arm.constants import MAX_OBSTACLES, N_OBJECTS
from sa_arm.errors import SceneError
from sa_arm.geometry import OBSTACLE_FEATURES
from sa_arm.scene import Scene
from sa_arm.worlds.base import Phase

STEP_KEYS = ("position", "velocity", "a_u", "held", "phase", "goal_position", "goal_index")


@dataclass
class IntentSequences:
    """Padded sequences of B episodes, T steps (zeros past each episode's end).

    Attributes:
        position: (B, T, 2) [m].
        velocity: (B, T, 2) [m/s].
        a_u: (B, T, 2) [m/s].
        held: (B, T) held object, -1 if none.
        phase: (B, T) :class:`sa_arm.worlds.base.Phase`.
        goal_position: (B, T, 2) true current goal [m].
        goal_index: (B, T) true current goal, 0-3 an object, 4 the place.
        objects: (B, T, 4, 2) object centres of each step [m].
        sides: (B, 4) object sides [m].
        place: (B, 2) [m].
        obstacles: (B, 3, 6) obstacle encoding.
        target: (B,) hidden target object.
        lengths: (B,) steps per episode.
        reach_lengths: (B,) steps of the reach phase (the first step not in REACH).
        participant: (B,) participant names.
    """

    position: np.ndarray
    velocity: np.ndarray
    a_u: np.ndarray
    held: np.ndarray
    phase: np.ndarray
    goal_position: np.ndarray
    goal_index: np.ndarray
    objects: np.ndarray
    sides: np.ndarray
    place: np.ndarray
    obstacles: np.ndarray
    target: np.ndarray
    lengths: np.ndarray
    reach_lengths: np.ndarray
    participant: np.ndarray

    def __len__(self) -> int:
        return len(self.lengths)

    @property
    def mask(self) -> np.ndarray:
        """(B, T) valid steps."""
        return np.arange(self.position.shape[1])[None] < self.lengths[:, None]

    def goals(self) -> np.ndarray:
        """Candidate goals of each step (B, T, 5, 2) [m]: the four objects and the place."""
        place = np.broadcast_to(self.place[:, None, None, :], (*self.objects.shape[:2], 1, 2))
        return np.concatenate([self.objects, place], axis=2)

    def subset(self, rows: np.ndarray) -> IntentSequences:
        """The sequences of ``rows``."""
        return IntentSequences(**{k: v[rows] for k, v in self.__dict__.items()})


def from_episodes(
    steps: Sequence[Mapping[str, np.ndarray]],
    scenes: Sequence[Scene | Mapping[str, Any]],
    participants: Sequence[str] | None = None,
) -> IntentSequences:
    """Pad per-step arrays of episodes (``STEP_KEYS``) with their scenes into sequences."""
    b = len(steps)
    lengths = np.array([len(s["position"]) for s in steps], dtype=np.int64)
    t = int(lengths.max()) if b else 0
    out: dict[str, np.ndarray] = {}
    for key in STEP_KEYS:
        first = np.asarray(steps[0][key]) if b else np.zeros((0,))
        arr = np.zeros((b, t, *first.shape[1:]), dtype=np.float64)
        for i, s in enumerate(steps):
            arr[i, : lengths[i]] = s[key]
        out[key] = arr
    for key in ("held", "phase", "goal_index"):
        out[key] = out[key].astype(np.int64)
    # pad past the end with "done" and "not holding" so padding is never mistaken for a reach
    pad = ~(np.arange(t)[None] < lengths[:, None])
    out["phase"][pad] = int(Phase.DONE)
    out["held"][pad] = -1
    sc = [s if isinstance(s, Scene) else Scene.from_dict(dict(s)) for s in scenes]
    objects = np.stack([s.objects for s in sc]) if b else np.zeros((0, N_OBJECTS, 2))
    obj_t = np.repeat(objects[:, None], t, axis=1)
    rows, steps_ = np.nonzero(out["held"] >= 0)
    obj_t[rows, steps_, out["held"][rows, steps_]] = out["position"][rows, steps_]
    not_reach = out["phase"] != int(Phase.REACH)
    reach = np.where(not_reach.any(1), not_reach.argmax(1), lengths)
    return IntentSequences(
        **out,
        objects=obj_t,
        sides=np.stack([s.object_sides for s in sc]) if b else np.zeros((0, N_OBJECTS)),
        place=np.stack([s.place for s in sc]) if b else np.zeros((0, 2)),
        obstacles=(
            np.stack([s.obstacle_array() for s in sc])
            if b
            else np.zeros((0, MAX_OBSTACLES, OBSTACLE_FEATURES))
        ),
        target=np.array([s.target for s in sc], dtype=np.int64),
        lengths=lengths,
        reach_lengths=reach.astype(np.int64),
        participant=np.array(list(participants) if participants is not None else [""] * b),
    )


def concat_sequences(a: IntentSequences, b: IntentSequences) -> IntentSequences:
    """The episodes of ``a`` then ``b``, padded to the longer (as in :func:`from_episodes`)."""
    t = max(a.position.shape[1], b.position.shape[1])
    out = {}
    for key, x in a.__dict__.items():
        y = b.__dict__[key]
        if key in (*STEP_KEYS, "objects"):  # the (B, T, ...) arrays
            x, y = _pad_time(x, t, key), _pad_time(y, t, key)
        out[key] = np.concatenate([x, y])
    return IntentSequences(**out)


def _pad_time(x: np.ndarray, t: int, key: str) -> np.ndarray:
    """Pad the step axis (1) of ``x`` to ``t`` steps with the padding of :func:`from_episodes`."""
    if x.shape[1] == t:
        return x
    fill = {"phase": int(Phase.DONE), "held": -1}.get(key, 0)
    pad = np.full((x.shape[0], t - x.shape[1], *x.shape[2:]), fill, dtype=x.dtype)
    if key == "objects":  # padded steps show the scene's last layout
        pad[:] = x[:, -1:]
    return np.concatenate([x, pad], axis=1)


def load_sequences(path: str | os.PathLike[str]) -> IntentSequences:
    """All episodes of an episode file as :class:`IntentSequences`.

    Raises:
        sa_arm.errors.DataFileError: the file is missing, malformed, or holds no episodes.
        sa_arm.data.errors.EpisodeError: an episode does not follow the schema.
        SceneError: an episode's scene is malformed (names the file and the episode).
    """
    from sa_arm.data import EpisodeFile
    from sa_arm.errors import DataFileError

    with EpisodeFile(path) as f:
        if not len(f):
            raise DataFileError(f"{path}: holds no episodes")
        fields = {k: f.field(k) for k in STEP_KEYS}
        attrs = [f.episode_attrs(i) for i in range(len(f))]
        names = list(f.names)
    scenes = []
    for name, a in zip(names, attrs):
        try:
            scenes.append(Scene.from_dict(a["scene"]))
        except (SceneError, TypeError, ValueError, KeyError) as exc:
            raise SceneError(f"{path}: episode {name}: attr 'scene': {exc}") from None
    steps = [{k: fields[k][i] for k in STEP_KEYS} for i in range(len(attrs))]
    people = [a.get("participant", "") for a in attrs]
    return from_episodes(steps, scenes, people)


def episode_modes(path: str | os.PathLike[str]) -> dict[str, int]:
    """How many episodes of each mode an episode file holds (``mode`` attribute)."""
    from sa_arm.data import EpisodeFile

    counts: dict[str, int] = {}
    with EpisodeFile(path) as f:
        for value in f.attr_values("mode"):
            mode = "?" if value is None else str(value)
            counts[mode] = counts.get(mode, 0) + 1
    return counts
