import json

import numpy as np
import pytest

from sa_arm.constants import WORKSPACE_SIZE
from sa_arm.errors import SceneError, UnknownNameError
from sa_arm.geometry import scene_sdf
from sa_arm.scene import (
    MIN_OBJECT_SEPARATION,
    OBSTACLE_CLEARANCE,
    Scene,
    eval_scene_set,
    load_scene_set,
    reachable,
    sample_scene,
    sample_scenes,
    save_scene_set,
)


@pytest.mark.parametrize("family", ["open", "obstacles"])
def test_sampled_scenes_respect_separations_and_are_reachable(family):
    for scene in sample_scenes(family, 20, 3):
        d = np.linalg.norm(scene.objects[:, None] - scene.objects[None], axis=-1)
        assert d[np.triu_indices(4, 1)].min() >= MIN_OBJECT_SEPARATION
        assert np.all(scene.objects >= 0) and np.all(scene.objects <= WORKSPACE_SIZE)
        if family == "open":
            assert scene.obstacles == ()
        else:
            assert 1 <= len(scene.obstacles) <= 3
            keys = np.vstack([scene.objects, scene.place, scene.start])
            assert scene_sdf(keys, scene.obstacle_array()).min() >= OBSTACLE_CLEARANCE
            goals = np.vstack([scene.objects, scene.place])
            assert reachable(scene.start, goals, scene.obstacle_array()).all()


def test_sampling_is_seeded():
    assert sample_scene("obstacles", 5) == sample_scene("obstacles", 5)
    assert sample_scene("obstacles", 5) != sample_scene("obstacles", 6)


def test_json_round_trip():
    scene = sample_scene("obstacles", 11)
    again = Scene.from_json(scene.to_json())
    assert again == scene
    np.testing.assert_array_equal(again.obstacle_array(), scene.obstacle_array())


def test_reachability_detects_a_walled_off_goal():
    # A box wall across the whole workspace separates start from goal.
    wall = np.zeros((3, 6))
    wall[0] = [1, 1, 0.2, 0.2, 0.25, 0.01]
    assert not reachable(np.array([0.2, 0.05]), np.array([[0.2, 0.35]]), wall)[0]
    assert reachable(np.array([0.2, 0.05]), np.array([[0.2, 0.1]]), wall)[0]


def test_unknown_family_lists_valid_names():
    with pytest.raises(UnknownNameError, match="obstacles"):
        sample_scene("forest", 0)


def test_bad_scene_fields_are_named(tmp_path):
    d = sample_scene("open", 1).to_dict()
    d["objects"] = d["objects"][:3]
    with pytest.raises(SceneError, match="objects"):
        Scene.from_dict(d)
    d = sample_scene("open", 1).to_dict()
    d["workspace"] = [1.0, 1.0]
    with pytest.raises(SceneError, match="workspace"):
        Scene.from_dict(d)
    path = tmp_path / "set.json"
    path.write_text(json.dumps({"scenes": [sample_scene("open", 1).to_dict(), {"version": 1}]}))
    with pytest.raises(SceneError, match="scene 1"):
        load_scene_set(path)


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("center", [0.1, 0.2, 0.3], r"obstacles\[0\]\.center: expected two finite numbers"),
        ("center", [0.1, float("nan")], r"obstacles\[0\]\.center: expected two finite numbers"),
        ("center", "ab", r"obstacles\[0\]: malformed"),
        ("half_extents", [0.02], r"obstacles\[0\]\.half_extents: expected two finite"),
        ("half_extents", [0.02, -0.01], r"obstacles\[0\]\.half_extents: expected > 0"),
        ("radius", 0.0, r"obstacles\[0\]\.radius: expected > 0"),
    ],
)
def test_malformed_obstacles_are_named_on_load(field, value, message):
    d = sample_scene("open", 1).to_dict()
    kind = "disc" if field == "radius" else "box"
    box = {"kind": "box", "center": [0.2, 0.2], "half_extents": [0.02, 0.03]}
    disc = {"kind": "disc", "center": [0.2, 0.2], "radius": 0.03}
    d["obstacles"] = [{**(disc if kind == "disc" else box), field: value}]
    with pytest.raises(SceneError, match=message):
        Scene.from_dict(d)


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("object_sides", [float("nan")] * 4, r"object_sides: expected 4 finite positive sides"),
        ("object_sides", [0.04, 0.04, 0.0, 0.04], r"object_sides: expected 4 finite positive"),
        ("place_radius", float("nan"), r"place_radius: expected a radius in \(0, 0.2\] m"),
        ("place_radius", -0.03, r"place_radius: expected a radius in \(0, 0.2\] m, got -0.03"),
        ("place_radius", 1e9, r"place_radius: .* got 1000000000.0"),  # placing anywhere
        ("target", 2.9, r"target: expected an index in \[0, 4\), got 2.9"),  # not 2
        ("target", True, r"target: expected an object index, got True"),
        ("target", 4, r"target: expected an index in \[0, 4\), got 4"),
        ("workspace", [0.4], r"workspace: expected \(width, height\)"),
    ],
)
def test_impossible_scenes_are_refused_naming_the_field(field, value, message):
    """Values that would make a run silently meaningless (a negative place radius: every
    episode times out; a huge one: every release succeeds) or blame the operator (NaN sides
    gave NaN commands) are refused."""
    d = sample_scene("open", 1).to_dict()
    d[field] = value
    with pytest.raises(SceneError, match=message):
        Scene.from_dict(d)


def test_a_scene_set_whose_scenes_are_not_a_list_is_named(tmp_path):
    path = tmp_path / "set.json"
    for scenes, kind in ((5, "int"), ("abc", "str")):
        path.write_text(json.dumps({"scenes": scenes}))
        with pytest.raises(SceneError, match=rf"set.json: 'scenes' is a {kind}, expected a list"):
            load_scene_set(path)
    path.write_text(json.dumps({"scenes": [sample_scene("open", 1).to_dict(), [1, 2]]}))
    with pytest.raises(SceneError, match=r"set.json: scene 1: "):
        load_scene_set(path)


def test_scene_set_file_round_trip(tmp_path):
    scenes = sample_scenes("obstacles", 4, 2)
    save_scene_set(tmp_path / "s.json", scenes)
    assert load_scene_set(tmp_path / "s.json") == scenes


def test_shipped_eval_sets():
    for family in ("open", "obstacles"):
        scenes = eval_scene_set(family)
        assert len(scenes) == 200
        assert all(s.family == family for s in scenes)


def test_sampling_and_json_refuse_bad_arguments_naming_them():
    """A negative seed was numpy's error, a float seed a TypeError, a negative count []."""
    for seed in (-1, 1.5, True):
        with pytest.raises(ValueError, match=r"seed: expected a non-negative integer, got "):
            sample_scene("open", seed)
    with pytest.raises(ValueError, match=r"n: expected a number of scenes >= 0, got -1"):
        sample_scenes("open", -1, 0)
    assert sample_scenes("open", 0, 0) == []
    for text, message in ((None, "scene JSON: "), ("[1, 2]", "expected an object, got a list")):
        with pytest.raises(SceneError, match=message):
            Scene.from_json(text)


def test_save_scene_set_with_its_arguments_swapped_says_so(tmp_path) -> None:
    from sa_arm.scene import sample_scenes, save_scene_set

    scenes = sample_scenes("open", 2, 0)
    with pytest.raises(TypeError, match="path is a list"):
        save_scene_set(scenes, str(tmp_path / "s.json"))  # type: ignore[arg-type]
    with pytest.raises(TypeError, match=r"scenes \[1\] are not Scene"):
        save_scene_set(tmp_path / "s.json", [scenes[0], "open"])  # type: ignore[list-item]
    assert not (tmp_path / "s.json").exists()
