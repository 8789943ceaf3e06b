"""A scene set is checked whole before the first episode: a scene a world of the run would
refuse at reset is named by its index, exit code 2, and nothing runs or is written."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sa_arm.cli import main
from sa_arm.errors import SceneError
from sa_arm.scene import Scene, eval_scene_set, save_scene_set
from sa_arm.scene import load_scene_set as _load
from sa_arm.scene_preflight import preflight_scenes

SHIPPED = eval_scene_set("obstacles")
BAD_AT = 3
"""Index of the refused scene in a set of 6 (episode 3 of 6 would have met it)."""


def _overlapping(scene: Scene) -> Scene:
    """``scene`` with block 1 centred 1 cm right of block 0: blocks of 3 to 5 cm sides
    overlap, a fact of the geometry (the planar world's points take it, a table cannot)."""
    objects = scene.objects.copy()
    objects[1] = objects[0] + np.array([0.01, 0.0])
    return Scene(**{**scene.__dict__, "objects": objects})


def _tiny_block(scene: Scene) -> Scene:
    """``scene`` with a 1 um block, which MuJoCo cannot give a mass."""
    sides = scene.object_sides.copy()
    sides[2] = 1e-6
    return Scene(**{**scene.__dict__, "object_sides": sides})


def _set(tmp_path: Path, bad: Scene) -> str:
    scenes = list(SHIPPED[:6])
    scenes[BAD_AT] = bad
    path = tmp_path / "set.json"
    save_scene_set(path, scenes)
    return str(path)


@pytest.mark.parametrize(
    ("make", "problem"),
    [(_overlapping, "objects\\[0\\] and objects\\[1\\]"), (_tiny_block, "MuJoCo cannot build")],
)
def test_a_scene_the_arm_refuses_is_named_before_any_episode(make, problem, tmp_path) -> None:
    path = _set(tmp_path, make(SHIPPED[BAD_AT]))
    with pytest.raises(SceneError, match=rf"set\.json: scene {BAD_AT}: on the arm's table: "):
        preflight_scenes(_load(path), ["arm"], path)
    with pytest.raises(SceneError, match=problem):
        preflight_scenes(_load(path), ["planar", "arm"], path)
    preflight_scenes(_load(path), ["planar"], path)  # points in the plane: the planar world runs it


def _no_jobs(*args, **kwargs):
    raise AssertionError("an episode was started before the scene set was checked")


@pytest.mark.parametrize("command", ["evaluate", "transfer"])
def test_the_commands_refuse_the_set_up_front_exit_2(command, tmp_path, monkeypatch, capsys):
    import sa_arm.study
    import sa_arm.transfer_eval

    monkeypatch.setattr(sa_arm.study, "imap_jobs", _no_jobs)
    monkeypatch.setattr(sa_arm.transfer_eval, "imap_jobs", _no_jobs)
    path = _set(tmp_path, _overlapping(SHIPPED[BAD_AT]))
    out = tmp_path / "out.json"
    world = ["--world", "arm"] if command == "evaluate" else []
    argv = [command, *world, "--scenes", "obstacles", "--scene-set", path, "--json", str(out)]
    assert main([*argv, "--episodes", "6", "--modes", "direct", "--backend", "serial"]) == 2
    err = capsys.readouterr().err
    assert f"scene {BAD_AT}: on the arm's table: objects[0] and objects[1]" in err
    assert not out.exists() and not out.with_suffix(".md").exists()


def test_every_shipped_scene_passes_both_worlds() -> None:
    for family in ("open", "obstacles"):
        preflight_scenes(eval_scene_set(family), ["planar", "arm"], family)
