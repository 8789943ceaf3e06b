"""A scene's two MuJoCo models (physics and IK), built or refused as a whole.

:class:`~sa_arm.scene.Scene` checks its fields when built (:mod:`sa_arm.scene_checks`), but a
scene can skip ``__init__`` (unpickled, copied). On the table an obstacle with a non-finite
centre became a column at NaN (MuJoCo only printed a warning), one with a size <= 0 a bare
MuJoCo ``ValueError`` from deep in the model compiler. :func:`build_scene_models` refuses both
with a :class:`~sa_arm.errors.SceneError` naming the obstacle (the Scene's own obstacle check),
and turns any other compile error (e.g. a block too small to have a mass) into one naming the
scene, before anything of the world is changed.

It also refuses a layout no table can hold, which the planar world (points) accepts: a block
overlapping another block or an obstacle, or the closed paddles at the start inside an obstacle
(the obstacles are taller than the hover height). Resting blocks start asleep, so MuJoCo left
such an overlap unresolved until the gripper woke a block and the contact threw it out; an
arm started inside an obstacle. No shipped evaluation scene and none of 3,000 sampled scenes
per family has either (the sampler keeps objects 7.5 cm apart and 4 cm from obstacles).
"""

from __future__ import annotations

import itertools
from typing import NamedTuple

import mujoco
import numpy as np

from sa_arm.errors import SceneError
from sa_arm.scene import Scene, checked_obstacles
from sa_arm.worlds.arm.footprint import hand_footprint, rectangle_clear
from sa_arm.worlds.arm.scene_mjcf import ik_mjcf, physics_mjcf


class SceneModels(NamedTuple):
    """The physics model (blocks, fingers actuated) and the lean IK model of one scene."""

    physics: mujoco.MjModel
    ik: mujoco.MjModel


def check_obstacles(scene: Scene) -> None:
    """Refuse an obstacle that is not a Disc or a Box, whose centre [m] is not finite or
    outside the workspace, or whose size [m] is not a finite positive number (disc radius, box
    half extents): :func:`sa_arm.scene.checked_obstacles`, the check a Scene runs when built
    and the planar world at reset.

    Raises:
        SceneError: naming ``obstacles[i]`` and the bad value.
    """
    checked_obstacles(scene.obstacles, scene.workspace)


def check_layout(scene: Scene) -> None:
    """Refuse blocks (squares of their sides, planar frame [m]) that overlap each other or an
    obstacle, and a start whose closed-paddle footprint (:func:`~sa_arm.worlds.arm.footprint.
    hand_footprint`) overlaps an obstacle. Touching is allowed.

    Raises:
        SceneError: naming the blocks, or the start, and the obstacle.
    """
    half = scene.object_sides / 2.0
    for i, j in itertools.combinations(range(len(half)), 2):
        if np.all(np.abs(scene.objects[i] - scene.objects[j]) < half[i] + half[j]):
            raise SceneError(
                f"objects[{i}] and objects[{j}]: the blocks overlap (centres "
                f"{scene.objects[i].tolist()} and {scene.objects[j].tolist()} m, sides "
                f"{2 * half[i]:.4g} and {2 * half[j]:.4g} m)"
            )
    for k, obs in enumerate(scene.obstacles):
        for i in range(len(half)):
            if not rectangle_clear(scene.objects[i], np.full(2, half[i]), (obs,)):
                raise SceneError(f"objects[{i}]: the block overlaps obstacles[{k}] {obs}")
        if not rectangle_clear(scene.start, hand_footprint(None), (obs,)):
            raise SceneError(
                f"start: the gripper at {scene.start.tolist()} m would be inside "
                f"obstacles[{k}] {obs} (its paddles reach {hand_footprint(None).tolist()} m)"
            )


def _compile(xml: str, what: str) -> mujoco.MjModel:
    try:
        return mujoco.MjModel.from_xml_string(xml)
    except ValueError as exc:
        message = " ".join(str(exc).split())
        raise SceneError(f"scene: MuJoCo cannot build its {what} model: {message}") from None


def build_scene_models(scene: Scene) -> SceneModels:
    """Both models of ``scene``, or a :class:`~sa_arm.errors.SceneError` (module docstring)."""
    check_obstacles(scene)
    check_layout(scene)
    return SceneModels(_compile(physics_mjcf(scene), "physics"), _compile(ik_mjcf(scene), "IK"))
