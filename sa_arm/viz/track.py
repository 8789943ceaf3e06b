"""A recorded episode as the per-step arrays the viewers draw, with the blocks reconstructed.

Episode files record the gripper, the commands, alpha, the phase and the held object, and on the
arm the joint angles and the end-effector position, but not the objects' poses. They are
reconstructed from the task rules:

- planar world: a held object moves with the gripper (the world sets it to the gripper
  position), otherwise it stays where it is;
- arm world: a held block stays on the table until the gripper has come down to grasp it
  (end effector within :data:`ATTACH_HEIGHT` of the table), then moves with the end effector.
  The place primitive lowers it, opens the paddles at the bottom and lifts the empty gripper
  (:func:`sa_arm.worlds.arm.primitives.place`), while ``held`` still names the block until
  the phase is DONE: so in PLACE the block is let go as soon as the end effector has risen
  :data:`RISE_TOLERANCE` above the lowest point of the phase so far, and from then on (and
  whenever ``held`` is -1) it rests on the table where it was let go.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sa_arm.constants import INTENT_GRID
from sa_arm.data import Episode
from sa_arm.errors import DataFileError
from sa_arm.scene import Scene
from sa_arm.worlds.arm.constants import BLOCK_HEIGHT, GRASP_HEIGHT, TABLE_TOP_Z
from sa_arm.worlds.arm.table_frame import base_to_planar
from sa_arm.worlds.base import Phase

ATTACH_HEIGHT = GRASP_HEIGHT + 0.01
"""End-effector height above the table [m] below which a held block is taken along."""
RISE_TOLERANCE = 0.002
"""Rise [m] of the end effector above its lowest point in PLACE at which the block is let go.
Measured on open scene 0 (H01, direct): every step of the descent is lower than the one before,
and while the paddles open the end effector stays within 0.26 mm of its lowest point."""
HEATMAP_FIELDS = ("intent_heatmap", "heatmap")
"""Per-step (28, 28) heatmap fields a file may carry (optional)."""


@dataclass(frozen=True)
class Track:
    """Per-step arrays of one episode (T steps).

    Attributes:
        world: ``planar`` or ``arm``.
        scene: The scene.
        time: Step times (T,) [s].
        position: Planar gripper position (T, 2) [m].
        a_u: Person's command (T, 2) [m/s].
        a_r: Robot's command (T, 2) [m/s] (NaN where none).
        a_s: Shared command (T, 2) [m/s].
        alpha: Arbitration (T,).
        grasp: Grasp presses (T,).
        phase: Phase (T,).
        held: Held object (T,), -1 if none.
        objects: Planar object centres (T, 4, 2) [m] (reconstructed).
        object_z: Block centre heights in the base frame (T, 4) [m] (arm; reconstructed).
        attached: Object moving with the gripper (T,), -1 if none (reconstructed).
        scores: Intent scores (T, 4), or None.
        heatmaps: Intent heatmaps (T, 28, 28), or None.
        joint_q: Arm joint angles (T, 7) [rad] (arm).
        ee_position: End effector in the base frame (T, 3) [m] (arm).
    """

    world: str
    scene: Scene
    time: np.ndarray
    position: np.ndarray
    a_u: np.ndarray
    a_r: np.ndarray
    a_s: np.ndarray
    alpha: np.ndarray
    grasp: np.ndarray
    phase: np.ndarray
    held: np.ndarray
    objects: np.ndarray
    object_z: np.ndarray
    attached: np.ndarray
    scores: np.ndarray | None = None
    heatmaps: np.ndarray | None = None
    joint_q: np.ndarray | None = None
    ee_position: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.time)


def _heatmaps(steps: dict[str, np.ndarray], n: int) -> np.ndarray | None:
    for name in HEATMAP_FIELDS:
        if name in steps:
            h = np.asarray(steps[name], dtype=float)
            if h.shape != (n, INTENT_GRID, INTENT_GRID):
                raise DataFileError(
                    f"{name}: expected shape ({n}, {INTENT_GRID}, {INTENT_GRID}), got {h.shape}"
                )
            return h
    return None


def track_of(episode: Episode, heatmaps: np.ndarray | None = None) -> Track:
    """The drawable arrays of ``episode`` (``heatmaps`` (T, 28, 28) overrides the file's).

    Raises:
        DataFileError: the episode lacks its scene, or an arm episode its joint angles.
    """
    attrs, steps = episode.attrs, episode.steps
    if "scene" not in attrs:
        raise DataFileError("episode has no 'scene' attribute; cannot draw it")
    scene = attrs["scene"]
    scene = scene if isinstance(scene, Scene) else Scene.from_dict(scene)
    world = str(attrs.get("world", "planar"))
    n = episode.num_samples
    if n == 0:
        raise DataFileError("episode has no steps")
    if world == "arm":
        missing = [f for f in ("joint_q", "ee_position") if f not in steps]
        if missing:
            raise DataFileError(f"arm episode lacks {missing}; cannot pose the robot")
    held = np.asarray(steps["held"], dtype=int)
    position = np.asarray(steps["position"], dtype=float)
    ee = np.asarray(steps["ee_position"], dtype=float) if world == "arm" else None
    phase = np.asarray(steps["phase"], dtype=int)
    objects, object_z, attached = reconstruct_objects(scene, position, held, ee, phase)
    if heatmaps is None:
        heatmaps = _heatmaps(steps, n)
    elif np.shape(heatmaps) != (n, INTENT_GRID, INTENT_GRID):
        raise ValueError(
            f"heatmaps: expected shape ({n}, {INTENT_GRID}, {INTENT_GRID}), "
            f"got {np.shape(heatmaps)}"
        )
    return Track(
        world=world,
        scene=scene,
        time=np.asarray(steps["time"], dtype=float),
        position=position,
        a_u=np.asarray(steps["a_u"], dtype=float),
        a_r=np.asarray(steps["a_r"], dtype=float),
        a_s=np.asarray(steps["a_s"], dtype=float),
        alpha=np.asarray(steps["alpha"], dtype=float),
        grasp=np.asarray(steps["grasp"], dtype=bool),
        phase=phase,
        held=held,
        objects=objects,
        object_z=object_z,
        attached=attached,
        scores=np.asarray(steps["intent_scores"], float) if "intent_scores" in steps else None,
        heatmaps=heatmaps,
        joint_q=np.asarray(steps["joint_q"], dtype=float) if world == "arm" else None,
        ee_position=ee,
    )


def reconstruct_objects(
    scene: Scene,
    position: np.ndarray,
    held: np.ndarray,
    ee_position: np.ndarray | None = None,
    phase: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Object centres (T, 4, 2) [m], block heights (T, 4) [m] and the object moving with the
    gripper (T,) (see the module docstring).

    Args:
        scene: The episode's scene (the objects' start positions).
        position: Planar gripper positions (T, 2) [m].
        held: Held object per step (T,), -1 if none.
        ee_position: End effector in the base frame (T, 3) [m] (arm), or None (planar).
        phase: :class:`~sa_arm.worlds.base.Phase` per step (T,) (arm: finds the release in
            PLACE; None: a block is let go only when ``held`` becomes -1).
    """
    n = len(held)
    rest_z = TABLE_TOP_Z + BLOCK_HEIGHT / 2
    objects = np.empty((n, len(scene.objects), 2))
    heights = np.full((n, len(scene.objects)), rest_z)
    attached_at = np.full(n, -1)
    current = scene.objects.astype(float).copy()
    z = heights[0].copy()
    attached = -1
    released = -1  # block let go in the current PLACE phase (held still names it)
    lowest = np.inf  # lowest end-effector height [m] of the current PLACE phase so far
    for t in range(n):
        k = int(held[t])
        if ee_position is None:
            if k >= 0:
                current[k] = position[t]
            attached = k
        else:
            ee_z = float(ee_position[t, 2])
            placing = phase is not None and int(phase[t]) == Phase.PLACE
            lowest = min(lowest, ee_z) if placing else np.inf
            if not placing:
                released = -1
            if placing and attached >= 0 and ee_z > lowest + RISE_TOLERANCE:
                released = attached
            if (k < 0 or released >= 0) and attached >= 0:
                z[attached] = rest_z
                attached = -1
            if k >= 0 and attached != k and released != k and ee_z - TABLE_TOP_Z <= ATTACH_HEIGHT:
                attached = k
            if attached >= 0:
                current[attached] = base_to_planar(ee_position[t, :2])
                z[attached] = max(rest_z, ee_z)
        objects[t] = current
        heights[t] = z
        attached_at[t] = attached
    return objects, heights, attached_at
