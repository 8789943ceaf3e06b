"""Arm replays: a placed block stays on the table once the place primitive lets go of it.

Episode files do not record the blocks; :func:`sa_arm.viz.track.reconstruct_objects` rebuilds
them. Checked here against the table's own constants and against the blocks the simulation
really moved (MuJoCo ``xpos``) in one episode of direct control.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from sa_arm.scene import sample_scene
from sa_arm.viz.track import reconstruct_objects
from sa_arm.worlds.arm.constants import BLOCK_HEIGHT, TABLE_TOP_Z
from sa_arm.worlds.arm.table_frame import planar_to_base
from sa_arm.worlds.base import Phase

REST_Z = TABLE_TOP_Z + BLOCK_HEIGHT / 2
"""Centre height [m] of a block resting on the table."""


def test_a_block_rests_on_the_table_once_the_gripper_rises_in_place() -> None:
    """Carry at 0.10 m, lower to 0.024 m, wait (paddles open), lift back to 0.10 m, while
    ``held`` still names the block: from the first step of the lift on, the block's centre is
    at the table top plus half its height, and stays where it was let go."""
    scene = sample_scene("open", 0)
    k = int(scene.target)
    z = np.concatenate(
        [np.full(3, 0.10), np.linspace(0.10, 0.024, 6), np.full(3, 0.024), [0.03, 0.06, 0.10]]
    )
    z = TABLE_TOP_Z + z
    phase = np.array([Phase.CARRY] * 3 + [Phase.PLACE] * (len(z) - 3))
    xy = np.tile(scene.place, (len(z), 1))
    ee = np.column_stack([planar_to_base(xy), z])
    held = np.full(len(z), k)
    # attached from the grasp: start the episode with the block already taken along
    held_from_grasp = np.concatenate([[k], held])
    ee_from_grasp = np.vstack([[*planar_to_base(scene.objects[k]), TABLE_TOP_Z + 0.02], ee])
    phase_from_grasp = np.concatenate([[Phase.GRASP], phase])
    objects, heights, attached = reconstruct_objects(
        scene, np.vstack([scene.objects[k], xy]), held_from_grasp, ee_from_grasp, phase_from_grasp
    )
    lift = 1 + 3 + 6 + 3  # first step of the lift (0.03 m)
    assert (attached[1:lift] == k).all()
    assert (attached[lift:] == -1).all()
    np.testing.assert_allclose(heights[lift:, k], REST_Z)
    np.testing.assert_allclose(objects[lift:, k], np.tile(scene.place, (3, 1)), atol=1e-9)
    np.testing.assert_allclose(heights[1:4, k], TABLE_TOP_Z + 0.10)  # carried before


def test_replayed_blocks_follow_the_simulated_ones_through_the_place() -> None:
    """One arm episode (open scene 0, H01, direct): in PLACE and DONE the reconstructed block
    height is within 5 mm of MuJoCo's (it followed the gripper back up, 80 mm off)."""
    from sa_arm.viz.live import make_operator, run_episode
    from sa_arm.worlds.arm.world import ArmWorld

    scene = sample_scene("open", 0)
    world = ArmWorld(max_steps=400)
    world.reset(scene)
    bodies = [world.model.body(f"block_{i}").id for i in range(len(scene.objects))]
    rec: dict[str, list] = {"pos": [], "held": [], "phase": [], "ee": [], "blocks": []}

    def record(live, view, a_u, out) -> None:
        rec["pos"].append(np.array(view.position))
        rec["held"].append(int(view.held))
        rec["phase"].append(int(view.phase))
        rec["ee"].append(world.ee_position().copy())
        rec["blocks"].append(world.data.xpos[bodies].copy())

    info = run_episode(
        world,
        scene,
        make_operator("participant", "H01", 0),
        "direct",
        record,
        SimpleNamespace(),
        False,
    )
    assert info["outcome"] == "success"
    phase = np.array(rec["phase"])
    _, heights, _ = reconstruct_objects(
        scene, np.array(rec["pos"]), np.array(rec["held"]), np.array(rec["ee"]), phase
    )
    simulated = np.array(rec["blocks"])[..., 2]
    k = int(scene.target)
    placing = phase >= Phase.PLACE
    assert placing.sum() > 10
    assert np.abs(heights[placing, k] - simulated[placing, k]).max() < 0.005
    assert abs(simulated[-1, k] - REST_Z) < 0.002  # the simulation agrees it rests on the table
    assert heights[-1, k] == REST_Z
