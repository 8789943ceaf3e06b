"""Check every scene of a run's scene set before its first episode, in each world it runs in.

``sa-arm evaluate --scene-set FILE`` and ``sa-arm transfer --scene-set FILE`` found a scene the
arm's table cannot hold (blocks overlapping, the start inside an obstacle, a block MuJoCo cannot
give a mass) only when an episode reset the arm with it: with a bad last scene of a 6-scene set,
``evaluate --world arm --workers 2`` ran 2 of its 3 jobs (8 s) before it failed (measured), a
full run all but the last chunk's work. :func:`preflight_scenes` runs the arm's reset checks
(:func:`sa_arm.worlds.arm.scene_models.build_scene_models`, about 7 ms a scene) on every scene up
front, so nothing is run or written. The planar world's checks are the Scene's own, run when
each scene was built (:func:`sa_arm.scene.load_scene_set` names the scene's index).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

from sa_arm.errors import SceneError, UnknownNameError
from sa_arm.scene import Scene

WORLDS = ("arm", "planar")
"""The worlds a scene is checked for."""


def preflight_scenes(scenes: Sequence[Scene], worlds: Iterable[str], source: str) -> None:
    """Refuse a scene that a world of ``worlds`` would refuse at reset: the first one the
    arm's table refuses (the Scene's own checks, all the planar world has, ran when it was
    built).

    Args:
        scenes: The run's scenes (episode ``i`` runs scene ``i mod len(scenes)``).
        worlds: The worlds the run resets with them (``planar``, ``arm``).
        source: What the scenes came from (the scene-set file), named in the error.

    Raises:
        SceneError: ``'<source>: scene <i>: on the arm's table: <problem>'``.
        UnknownNameError: an unknown world.
    """
    worlds = tuple(worlds)
    for world in worlds:
        if world not in WORLDS:
            raise UnknownNameError("world", world, WORLDS)
    if "arm" not in worlds:
        return
    from sa_arm.worlds.arm.scene_models import build_scene_models  # mujoco: for the arm only

    for i, scene in enumerate(scenes):
        try:
            build_scene_models(scene)
        except SceneError as exc:
            raise SceneError(f"{source}: scene {i}: on the arm's table: {exc}") from None
