"""A Scene refuses obstacles, a family and a seed no world can run, naming the field; both
worlds refuse such a scene even when it skipped the Scene's checks (unpickled, copied); every
shipped evaluation scene and every sampled one passes."""

from __future__ import annotations

import copy
import json
import math

import numpy as np
import pytest

from sa_arm.constants import WORKSPACE_SIZE
from sa_arm.errors import SceneError
from sa_arm.scene import (
    Box,
    Disc,
    Scene,
    eval_scene_set,
    load_scene_set,
    sample_scene,
    sample_scenes,
)
from sa_arm.worlds.planar import PlanarWorld, PlanarWorldBatch

BASE = sample_scene("obstacles", 3)
W, H = WORKSPACE_SIZE
NAN = math.nan

BAD = {
    "disc radius nan": ({"obstacles": (Disc((0.2, 0.17), NAN),)}, r"obstacles\[0\]\.radius"),
    "disc radius 0": ({"obstacles": (Disc((0.2, 0.17), 0.0),)}, r"obstacles\[0\]\.radius"),
    "disc radius < 0": ({"obstacles": (Disc((0.2, 0.17), -0.03),)}, r"obstacles\[0\]\.radius"),
    "box half 0": (
        {"obstacles": (Disc((0.1, 0.17), 0.02), Box((0.3, 0.17), (0.0, 0.02)))},
        r"obstacles\[1\]\.half_extents",
    ),
    "box half inf": (
        {"obstacles": (Box((0.3, 0.17), (0.02, math.inf)),)},
        r"obstacles\[0\]\.half_extents",
    ),
    "box one half": ({"obstacles": (Box((0.3, 0.17), (0.02,)),)}, r"obstacles\[0\]\.half_extents"),
    "centre nan": ({"obstacles": (Box((NAN, 0.17), (0.03, 0.02)),)}, r"obstacles\[0\]\.center"),
    "centre text": ({"obstacles": (Disc(("a", 0.17), 0.03),)}, r"obstacles\[0\]\.center"),
    "centre right of": ({"obstacles": (Disc((W + 0.01, 0.17), 0.03),)}, r"obstacles\[0\]\.center"),
    "centre below": ({"obstacles": (Disc((0.2, -0.01), 0.03),)}, r"obstacles\[0\]\.center"),
    "not an obstacle": ({"obstacles": ((0.2, 0.17, 0.03),)}, r"obstacles\[0\]: expected a Disc"),
    "family foo": ({"family": "foo"}, r"family: expected one of 'obstacles', 'open', got 'foo'"),
    "family None": ({"family": None}, r"family"),
    "seed -1": ({"seed": -1}, r"seed: expected None or an integer >= 0"),
    "seed text": ({"seed": "x"}, r"seed"),
    "seed bool": ({"seed": True}, r"seed"),
    "objects nan": ({"objects": np.full((4, 2), NAN)}, r"objects"),
}


def _unchecked(scene: Scene, **fields: object) -> Scene:
    """``scene`` with ``fields`` set past the Scene's checks, as a copy or a pickle can."""
    out = copy.copy(scene)
    for name, value in fields.items():
        object.__setattr__(out, name, value)
    return out


@pytest.mark.parametrize("case", sorted(BAD))
def test_a_scene_built_with_a_bad_field_is_refused_by_name(case: str) -> None:
    fields, match = BAD[case]
    with pytest.raises(SceneError, match=match):
        Scene(**{**BASE.__dict__, **fields})


@pytest.mark.parametrize("case", sorted(BAD))
def test_the_planar_world_refuses_a_bad_scene_that_skipped_the_checks(case: str) -> None:
    fields, match = BAD[case]
    bad = _unchecked(BASE, **fields)
    with pytest.raises(SceneError, match=match):
        PlanarWorld().reset(bad)
    with pytest.raises(SceneError, match=match):
        PlanarWorldBatch([BASE, bad])


def test_obstacles_on_the_workspace_edge_and_reaching_past_it_are_accepted() -> None:
    edge = (Disc((0.0, 0.17), 0.03), Box((W, 0.17), (0.05, 0.02)), Disc((0.2, H), 0.06))
    scene = Scene(**{**BASE.__dict__, "obstacles": edge})
    assert scene.obstacles == edge
    PlanarWorld().reset(scene)


def test_obstacles_are_kept_as_floats_the_caller_cannot_change() -> None:
    centre = [0.2, 0.17]
    scene = Scene(**{**BASE.__dict__, "obstacles": (Disc(centre, np.float32(0.03)),)})  # type: ignore[arg-type]
    centre[0] = 5.0
    (disc,) = scene.obstacles
    assert disc == Disc((0.2, 0.17), float(np.float32(0.03)))
    assert type(disc.radius) is float and type(disc.center) is tuple


def test_a_scene_set_with_an_unknown_family_is_refused_naming_the_scene(tmp_path) -> None:
    d = BASE.to_dict()
    path = tmp_path / "set.json"
    path.write_text(json.dumps({"scenes": [d, {**d, "family": "foo"}]}))
    with pytest.raises(SceneError, match=r"scene 1: family: expected one of"):
        load_scene_set(path)


def test_every_shipped_and_sampled_scene_passes() -> None:
    """The 400 shipped evaluation scenes and 150 sampled per family build and reset as before
    (the scripts of the commit checked 2,000 per family)."""
    shipped = eval_scene_set("open") + eval_scene_set("obstacles")
    assert len(shipped) == 400
    sampled = sample_scenes("open", 150, 11) + sample_scenes("obstacles", 150, 11)
    scenes = shipped + sampled
    for s in scenes:
        assert Scene(**s.__dict__) == s
    PlanarWorldBatch(scenes)
