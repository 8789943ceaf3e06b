"""A scene the table cannot hold is refused by name (the arm world unchanged), and the world
asks for a reset before it has a scene."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from sa_arm.errors import SceneError
from sa_arm.scene import Box, Disc, Scene, sample_scene
from sa_arm.worlds.arm.world import ArmWorld, ArmWorldError


def _with(scene: Scene, **fields: object) -> Scene:
    return Scene(**{**scene.__dict__, **fields})


def _unchecked(scene: Scene, **fields: object) -> Scene:
    """A copy of ``scene`` with ``fields`` set past the Scene's own checks (which refuse them
    when a Scene is built), as an unpickled or mutated scene can hold them."""
    out = copy.copy(scene)
    for name, value in fields.items():
        object.__setattr__(out, name, value)
    return out


BASE = sample_scene("open", 1)
BAD_SCENES = {
    "nan_centre": (_unchecked(BASE, obstacles=(Disc((math.nan, 0.2), 0.03),)), r"obstacles\[0\]"),
    "negative_radius": (
        _unchecked(BASE, obstacles=(Disc((0.2, 0.2), -0.03),)),
        r"obstacles\[0\]",
    ),
    "zero_box": (
        _unchecked(BASE, obstacles=(Disc((0.1, 0.2), 0.02), Box((0.3, 0.2), (0.0, 0.02)))),
        r"obstacles\[1\]",
    ),
    "one_half_extent": (
        _unchecked(BASE, obstacles=(Box((0.3, 0.2), (0.02,)),)),
        r"obstacles\[0\]",
    ),
    "text_centre": (_unchecked(BASE, obstacles=(Disc(("a", 0.2), 0.03),)), r"obstacles\[0\]"),
    "massless_block": (_with(BASE, object_sides=np.array([1e-6, 0.03, 0.03, 0.03])), "block_0"),
}


@pytest.mark.parametrize("name", sorted(BAD_SCENES))
def test_a_scene_the_table_cannot_hold_is_refused_and_the_episode_goes_on(name: str) -> None:
    bad, match = BAD_SCENES[name]
    world = ArmWorld()
    world.reset(BASE)
    for _ in range(3):
        world.step(np.array([0.1, 0.0]), False)
    before = world.view()
    with pytest.raises(SceneError, match=match):
        world.reset(bad)
    # the scene of the running episode, not the refused one (its place and obstacles differ)
    assert world.scene is BASE
    after = world.step(np.array([0.1, 0.0]), False)
    assert world.steps == 4
    np.testing.assert_array_equal(after.view.obstacles, BASE.obstacle_array())
    np.testing.assert_array_equal(after.view.place, BASE.place)
    # still moving along planar +x at the commanded speed's order (not reset to the start)
    assert after.view.position[0] > before.position[0]


def test_a_fresh_world_whose_first_reset_was_refused_asks_for_reset() -> None:
    world = ArmWorld()
    with pytest.raises(SceneError):
        world.reset(BAD_SCENES["negative_radius"][0])
    with pytest.raises(ArmWorldError, match="reset"):
        world.step(np.zeros(2), False)


def _layout(objects: list[list[float]], obstacles: tuple, start: list[float]) -> Scene:
    return _with(
        BASE,
        objects=np.array(objects),
        object_sides=np.full(4, 0.03),
        obstacles=obstacles,
        start=np.array(start),
    )


ROW = [[0.05, 0.3], [0.15, 0.3], [0.25, 0.3], [0.35, 0.3]]
"""Four 3 cm blocks 10 cm apart, all clear of the obstacles below."""


@pytest.mark.parametrize(
    ("objects", "obstacles", "start", "match"),
    [
        # 2.9 cm between the centres of two 3 cm blocks
        (
            [[0.05, 0.3], [0.079, 0.3], [0.25, 0.3], [0.35, 0.3]],
            (),
            [0.2, 0.05],
            r"objects\[0\] and",
        ),
        # block 3 (x 0.335 .. 0.365) reaches 5 mm into a box spanning x 0.36 .. 0.40
        (ROW, (Box((0.38, 0.3), (0.02, 0.02)),), [0.2, 0.05], r"objects\[3\].*obstacles\[0\]"),
        # the closed paddles reach 22.5 mm along planar y: a disc's bottom 20 mm above the start
        (
            ROW,
            (Disc((0.2, 0.15), 0.02), Disc((0.2, 0.09), 0.02)),
            [0.2, 0.05],
            r"start.*obstacles\[1\]",
        ),
    ],
)
def test_a_layout_the_table_cannot_hold_is_refused(objects, obstacles, start, match) -> None:
    with pytest.raises(SceneError, match=match):
        ArmWorld().reset(_layout(objects, obstacles, start))


def test_blocks_and_paddles_a_tenth_of_a_millimetre_apart_are_accepted() -> None:
    objects = [[0.05, 0.3], [0.0801, 0.3], [0.25, 0.3], [0.35, 0.3]]  # blocks 0, 1: 0.1 mm
    # block 3 (to x 0.365) and the box (from 0.3651); the paddles (to y 0.0725) and the disc
    obstacles = (Box((0.3826, 0.3), (0.0175, 0.02)), Disc((0.2, 0.0926), 0.02))
    view = ArmWorld().reset(_layout(objects, obstacles, [0.2, 0.05]))
    np.testing.assert_allclose(view.objects, objects, atol=1e-4)


@pytest.mark.parametrize(
    "call",
    [
        "view",
        "tick",
        "joint_state",
        "ee_position",
        "ee_velocity",
        "block_positions",
        "arm_contacts",
        "assistance_view",
    ],
)
def test_every_query_before_reset_asks_for_reset(call: str) -> None:
    """Before reset these raised AssertionError or AttributeError ('controller', 'data')."""
    world = ArmWorld()
    args = (None,) if call == "assistance_view" else ()
    with pytest.raises(ArmWorldError, match=rf"reset\(scene\) before {call}\(\)"):
        getattr(world, call)(*args)


def test_an_arm_rollout_names_the_episode_whose_scene_is_refused() -> None:
    from sa_arm.arm_rollout import run_arm_episode
    from sa_arm.operators.population import participants
    from sa_arm.rollout import EpisodeSpec, RolloutJob

    # the JSON carries it (Scene.from_json takes it), the table does not: two blocks overlap
    bad = _layout([[0.05, 0.3], [0.079, 0.3], [0.25, 0.3], [0.35, 0.3]], (), [0.2, 0.05])
    spec = EpisodeSpec(7, bad.to_json(), participants("heldout")[0].name, 0)
    job = RolloutJob("arm", "direct", (spec,))
    with pytest.raises(SceneError, match=r"^episode 7 \(open scene, sampled with seed 1\)"):
        run_arm_episode(job, 0)
