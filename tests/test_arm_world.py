"""The arm world against the World protocol and the shared task rules."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from sa_arm.constants import DT
from sa_arm.scene import Scene, sample_scene
from sa_arm.worlds.arm.constants import ARM_JOINTS, IK_FAIL_DISTANCE
from sa_arm.worlds.arm.scripted import corner_passed
from sa_arm.worlds.arm.tracking import (
    episode_metrics,
    run_scripted_episode,
    tracking_evaluation,
)
from sa_arm.worlds.arm.world import ArmWorld
from sa_arm.worlds.base import Outcome, Phase, World


@pytest.fixture(scope="module")
def world() -> ArmWorld:
    return ArmWorld()


def test_implements_the_world_protocol(world: ArmWorld) -> None:
    assert isinstance(world, World)
    assert world.dt == DT


def test_reset_view_is_the_scene_in_the_plane(world: ArmWorld) -> None:
    scene = sample_scene("obstacles", 11)
    view = world.reset(scene)
    np.testing.assert_allclose(view.position, scene.start, atol=1e-3)
    np.testing.assert_allclose(view.objects, scene.objects, atol=1e-4)
    np.testing.assert_array_equal(view.object_sides, scene.object_sides)
    real = scene.obstacle_array()
    np.testing.assert_array_equal(view.obstacles, real)  # what the person sees
    grown = world.assistance_view(view).obstacles  # what the networks read
    present = real[:, 0] > 0
    np.testing.assert_array_equal(grown[:, 2:4], real[:, 2:4])  # the same centres
    assert (grown[present, 4:] > real[present, 4:]).all()  # grown by the footprint
    assert (grown[present, 1] == 1.0).all() and not grown[~present].any()
    plain = ArmWorld(configuration_space_view=False)
    np.testing.assert_array_equal(plain.assistance_view(plain.reset(scene)).obstacles, real)
    assert int(view.phase) == Phase.REACH
    assert int(view.held) == -1


def test_step_info_carries_joint_state_and_flags(world: ArmWorld) -> None:
    world.reset(sample_scene("open", 12))
    r = world.step(np.array([0.1, 0.0]), False)
    assert r.info["q"].shape == (7,) and r.info["qdot"].shape == (7,)
    assert r.info["ee_position"].shape == (3,)
    for key in ("ik_failed", "clipped", "primitive_time"):
        assert key in r.info
    assert float(r.view.time) == pytest.approx(DT)


def test_grasp_away_from_objects_does_nothing(world: ArmWorld) -> None:
    world.reset(sample_scene("open", 13))
    r = world.step(np.zeros(2), True)
    assert not r.done
    assert int(r.view.phase) == Phase.REACH and int(r.view.held) == -1


def _drive_to(world: ArmWorld, goal: np.ndarray, steps: int = 80):
    r = None
    for _ in range(steps):
        view = world.view()
        d = goal - view.position
        if np.linalg.norm(d) < 0.003:
            break
        r = world.step(np.clip(4.0 * d, -0.3, 0.3), False)
    return r


def _grasp_target(world: ArmWorld, scene: Scene):
    """Drive to the target, press grasp and wait (still) for the carry; the last result."""
    _drive_to(world, scene.target_position)
    r = world.step(np.zeros(2), True)
    for _ in range(80):
        if int(r.view.phase) == Phase.CARRY:
            break
        r = world.step(np.zeros(2), False)
    assert int(r.view.phase) == Phase.CARRY
    return r


def test_grasping_a_wrong_object_ends_the_episode(world: ArmWorld) -> None:
    scene = sample_scene("open", 14)
    world.reset(scene)
    wrong = (scene.target + 1) % 4
    _drive_to(world, scene.objects[wrong])
    r = world.step(np.zeros(2), True)
    assert r.done and r.outcome == Outcome.WRONG_OBJECT
    assert int(r.view.phase) == Phase.DONE


def test_timeout(world: ArmWorld) -> None:
    short = ArmWorld(max_steps=3)
    short.reset(sample_scene("open", 15))
    outcomes = [short.step(np.zeros(2), False) for _ in range(3)]
    assert [o.done for o in outcomes] == [False, False, True]
    assert outcomes[-1].outcome == Outcome.TIMEOUT


def test_scripted_pick_and_place_succeeds_and_tracks(world: ArmWorld) -> None:
    scene = sample_scene("obstacles", 16)
    outcome, records, _ = run_scripted_episode(world, scene)
    assert outcome == Outcome.SUCCESS
    m = episode_metrics(records)
    rms = np.sqrt(m["ee_sq_error_sum"] / m["moving_ticks"])
    assert rms <= 0.005
    assert m["height_max_deviation_m"] <= 0.002
    assert m["joint_limit_violations"] == 0
    assert m["velocity_limit_violations"] == 0
    assert m["penetrations"] == 0
    # the block ended on the place location (physics, not the rule)
    block = world.view().objects[scene.target]
    assert np.linalg.norm(block - scene.place) <= scene.place_radius


def test_carrying_and_releasing_outside_the_place_drops(world: ArmWorld) -> None:
    scene = sample_scene("open", 17)
    world.reset(scene)
    _drive_to(world, scene.target_position)
    r = world.step(np.zeros(2), True)
    assert int(r.view.phase) == Phase.GRASP
    for _ in range(80):
        if int(r.view.phase) == Phase.CARRY:
            break
        # planar commands are ignored while the grasp primitive runs (traded control)
        r = world.step(np.array([0.3, 0.0]), False)
        assert r.info["primitive_time"] > 0.0
        dist = np.linalg.norm(r.view.position - scene.target_position)
        assert dist < scene.grasp_radii[scene.target]
    assert int(r.view.phase) == Phase.CARRY and int(r.view.held) == scene.target
    # the held block moves with the gripper
    np.testing.assert_allclose(r.view.objects[scene.target], r.view.position, atol=0.01)
    away = scene.place + np.array([0.0, 0.1])
    _drive_to(world, away, steps=40)
    r = world.step(np.zeros(2), True)
    assert r.done and r.outcome == Outcome.DROPPED


def test_resting_blocks_sleep_and_the_grasp_wakes_the_held_one(world: ArmWorld) -> None:
    """MuJoCo's sleeping: blocks at rest drop out of the physics step (no contacts, no solver
    rows), and the fingers' contact wakes the block they close on, which is then carried."""
    scene = sample_scene("open", 17)
    world.reset(scene)
    d, blocks = world.data, world._block_body
    for _ in range(10):  # 0.5 s with the gripper still, above the table
        world.step(np.zeros(2), False)
    assert not d.body_awake[blocks].any()
    assert d.ncon == 0  # no block-table contacts: no solver rows for the blocks
    assert set(d.efc_type[: d.nefc]) <= {int(mujoco.mjtConstraint.mjCNSTR_LIMIT_JOINT)}
    r = _grasp_target(world, scene)
    awake = d.body_awake[blocks].astype(bool)
    assert awake[scene.target] and awake.sum() == 1
    start = r.view.objects[scene.target].copy()
    toward = np.array([0.2, 0.2]) - start  # 6 cm toward the middle of the workspace
    goal = start + 0.06 * toward / np.linalg.norm(toward)
    r = _drive_to(world, goal, steps=30)
    assert np.linalg.norm(r.view.objects[scene.target] - goal) < 0.01


def test_control_rate_is_configurable() -> None:
    with pytest.raises(ValueError, match="control_rate"):
        ArmWorld(control_rate=333.0)  # 16.65 ticks per decision step
    slow = ArmWorld(control_rate=200.0, substeps=5)
    assert slow.ticks_per_step == 10
    view = slow.reset(sample_scene("open", 18))
    assert slow.model.opt.timestep == pytest.approx(0.001)
    start = view.position.copy()
    for _ in range(10):
        r = slow.step(np.array([0.1, 0.0]), False)
    moved = r.view.position - start
    assert moved[0] > 0.03 and abs(moved[1]) < 0.005  # 0.5 s at 0.1 m/s along planar x


def test_grasp_turns_when_the_open_fingers_would_meet_an_obstacle(world: ArmWorld) -> None:
    from sa_arm.scene import Box
    from sa_arm.worlds.arm.gripper import PAD_INNER_OFFSET, PAD_THICKNESS
    from sa_arm.worlds.arm.primitives import grasp_yaw

    base = sample_scene("open", 19)
    k = base.target
    objects = base.objects.copy()
    objects[k] = (0.2, 0.30)
    sides = base.object_sides.copy()
    sides[k] = 0.049
    # A box whose top face is 41 mm below the block centre, along the finger axis (planar y).
    wall = Box((0.2, 0.30 - 0.041 - 0.02), (0.04, 0.02))
    scene = Scene(
        objects=objects,
        object_sides=sides,
        target=k,
        place=base.place,
        start=base.start,
        obstacles=(wall,),
        family="obstacles",
    )
    world.reset(scene)
    opening = 0.020833
    assert PAD_INNER_OFFSET + opening + PAD_THICKNESS > 0.041  # the open fingers would reach it
    assert abs(grasp_yaw(world._ctx, k, opening)) == pytest.approx(np.pi / 2)
    world.reset(base)
    assert grasp_yaw(world._ctx, base.target, opening) == 0.0


def test_arm_contacts_counts_the_arm_penetrating_the_table(world: ArmWorld) -> None:
    import mujoco

    from sa_arm.scene import eval_scene_set

    world.reset(eval_scene_set("open")[0])
    m, d = world.model, world.data
    assert world.arm_contacts() == 0
    shoulder = m.jnt_qposadr[m.joint(ARM_JOINTS[1]).id]
    d.qpos[shoulder] += 0.5  # shoulder pitch down: the fingers go through the table top
    mujoco.mj_forward(m, d)
    # independent count from MuJoCo's contact list, by geom and body names
    arm = ("right_", "r_gripper")
    expected = 0
    for i in range(d.ncon):
        c = d.contact[i]
        names = [m.geom(g).name for g in (c.geom1, c.geom2)]
        bodies = [m.body(m.geom_bodyid[g]).name for g in (c.geom1, c.geom2)]
        on_arm = [b.startswith(arm) for b in bodies]
        on_env = [n == "table" or n.startswith("obstacle") for n in names]
        if c.dist < 0 and ((on_arm[0] and on_env[1]) or (on_arm[1] and on_env[0])):
            expected += 1
    assert expected >= 1
    assert world.arm_contacts() == expected
    world.reset(eval_scene_set("open")[0])  # leave the shared fixture as it was


def test_the_arm_stops_where_the_networks_see_the_grown_obstacle(world: ArmWorld) -> None:
    from sa_arm.scene import Box

    base = sample_scene("open", 19)
    wall = Box((0.2, 0.16), (0.08, 0.02))  # bottom face at planar y = 0.14 m
    scene = Scene(
        objects=base.objects,
        object_sides=base.object_sides,
        target=base.target,
        place=base.place,
        start=np.array([0.2, 0.06]),
        obstacles=(wall,),
        family="obstacles",
    )
    grown = world.assistance_view(world.reset(scene)).obstacles
    face = grown[0, 3] - grown[0, 5]  # the grown box's bottom face [m]
    assert face < 0.14 - 0.02  # grown by more than the paddles' half depth
    for _ in range(80):  # 4 s of pushing straight at the wall at 0.2 m/s
        view = world.step(np.array([0.0, 0.2]), False).view
    # The IK stops the paddles IK_MIN_DISTANCE short of the real face; the networks' point
    # gripper is then on the grown face, as a planar gripper stops on an obstacle surface.
    assert abs(float(view.position[1]) - face) < 0.002
    assert abs(float(view.velocity[1])) < 0.01


def test_placing_against_an_obstacle_opens_the_paddles_without_touching_it() -> None:
    from sa_arm.scene import Box
    from sa_arm.worlds.arm.constants import IK_MIN_DISTANCE
    from sa_arm.worlds.arm.primitives import RELEASE_CLEARANCE

    assert 0.0 < RELEASE_CLEARANCE < IK_MIN_DISTANCE  # the opened paddles stay in the margin
    world = ArmWorld(record=True)
    base = sample_scene("open", 17)  # target (0.28, 0.31), place (0.29, 0.11) [m]
    place = base.place
    # A wall beyond the place location along the fingers' axis (planar -y), its face 3 cm away.
    wall = Box((place[0], place[1] - 0.03 - 0.02), (0.04, 0.02))
    scene = Scene(
        objects=base.objects,
        object_sides=base.object_sides,
        target=base.target,
        place=place,
        start=base.start,
        obstacles=(wall,),
        family="obstacles",
    )
    world.reset(scene)
    r = _grasp_target(world, scene)
    _drive_to(world, place)
    for _ in range(40):  # push at the wall until the arm stops IK_MIN_DISTANCE short of it
        r = world.step(np.array([0.0, -0.2]), False)
    assert np.linalg.norm(r.view.position - place) < scene.place_radius
    before = len(world.records)
    r = world.step(np.zeros(2), True)
    while not r.done:
        r = world.step(np.zeros(2), False)
    assert r.outcome == Outcome.SUCCESS
    assert episode_metrics(np.array(world.records[:before]))["penetrations"] == 0  # pushing
    assert episode_metrics(np.array(world.records[before:]))["penetrations"] == 0  # placing
    assert episode_metrics(np.array(world.records[before:]))["moving_ticks"] == 0  # primitive


def test_scripted_follower_leaves_a_corner_it_overshot() -> None:
    corner, after = np.array([0.385, 0.235]), np.array([0.385, 0.105])  # next leg: -y
    assert not corner_passed(np.array([0.380, 0.245]), corner, after)  # before it, 11 mm away
    assert corner_passed(np.array([0.386, 0.236]), corner, after)  # within the capture radius
    assert corner_passed(np.array([0.392, 0.231]), corner, after)  # 4 mm down the next leg


def test_scripted_corner_is_taken_without_blocking_the_ik(world: ArmWorld) -> None:
    # obstacles seed 38: the carry turns a corner 3 cm beside an obstacle; chasing the corner
    # back after an overshoot swung the held block within the IK's collision margin of it
    scene = sample_scene("obstacles", 38)
    outcome, records, _ = run_scripted_episode(world, scene)
    assert outcome == Outcome.SUCCESS
    m = episode_metrics(records)
    assert m["ik_failed_ticks"] == 0
    assert m["ee_max_error_m"] <= IK_FAIL_DISTANCE


def test_tracking_evaluation_runs_on_the_arm_it_is_given() -> None:
    """Two scripted scenes (one with obstacles) at another jerk limit: both placed, sub-mm RMS
    tracking, no limit violation; the report names the limit it ran with."""
    r = tracking_evaluation(2, 0, {"ee_max_jerk": 100.0})
    assert r["ee_max_jerk"] == 100.0 and r["success_rate"] == 1.0
    assert r["ee_rms_error_m"] < 1e-3
    assert r["joint_limit_violations"] == r["velocity_limit_violations"] == 0


def test_diverged_physics_ends_the_episode_with_fault(
    world: ArmWorld, tmp_path, monkeypatch
) -> None:
    """MuJoCo resets a blown-up state to qpos0 inside mj_step (its positions are finite again):
    the world must still end the episode as FAULT, not carry on from the reset pose."""
    monkeypatch.chdir(tmp_path)  # MuJoCo logs the warning to MUJOCO_LOG.TXT in the cwd
    world.reset(sample_scene("open", 0))
    world.step(np.zeros(2), False)
    world.data.qvel[world._dadr] = 1e12
    r = world.step(np.zeros(2), False)
    assert r.done and r.outcome == Outcome.FAULT
    assert "BADQVEL" in r.info["fault"]
    world.reset(sample_scene("open", 0))  # a new episode starts clean
    r = world.step(np.zeros(2), False)
    assert not r.done and "fault" not in r.info


def test_a_failed_grasp_closes_the_paddles_for_the_rest_of_the_reach(monkeypatch) -> None:
    """The paddles open fully to let go of a block they could not hold; the reach must go on
    with them closed, the hand the networks' grown obstacles assume."""
    from sa_arm.worlds.arm import primitives
    from sa_arm.worlds.arm.scripted import ScriptedOperator

    monkeypatch.setattr(primitives, "GAP_TOLERANCE", -1.0)  # verification can never pass
    scene = sample_scene("open", 0)
    w = ArmWorld()
    view = w.reset(scene)
    op = ScriptedOperator(scene)
    for _ in range(600):
        a, press = op.act(view)
        r = w.step(a, press)
        view = r.view
        if r.info["grasp_failed"]:
            break
    assert r.info["grasp_failed"] and Phase(int(r.view.phase)) == Phase.REACH
    for _ in range(10):  # 0.5 s of the reach
        r = w.step(np.zeros(2), False)
    assert w.gripper.command == 0.0  # closed
    np.testing.assert_allclose(w.data.qpos[w.gripper.qadr], 0.0, atol=1e-3)


def _move_block(world: ArmWorld, k: int, xyz: np.ndarray) -> None:
    """Put block ``k`` at ``xyz`` (base frame) at rest, as if it had slipped away."""
    adr = world.model.jnt_qposadr[world.model.body_jntadr[world._block_body[k]]]
    world.data.qpos[adr : adr + 3] = xyz
    world.data.qpos[adr + 3 : adr + 7] = (1.0, 0.0, 0.0, 0.0)
    mujoco.mj_forward(world.model, world.data)


def test_a_block_that_leaves_the_paddles_in_the_carry_is_dropped(world: ArmWorld) -> None:
    """Caught on something and left behind above the table (not down on it): still dropped."""
    from sa_arm.worlds.arm.constants import BLOCK_HEIGHT, TABLE_TOP_Z

    scene = sample_scene("open", 17)
    world.reset(scene)
    _grasp_target(world, scene)
    k = scene.target
    behind = world.ee_position()[:2] + np.array([0.0, scene.object_sides[k]])  # a side away
    _move_block(world, k, np.array([*behind, TABLE_TOP_Z + BLOCK_HEIGHT / 2 + 0.05]))
    r = world.step(np.zeros(2), False)
    assert r.done and r.outcome == Outcome.DROPPED


def test_a_place_that_leaves_the_block_away_from_the_gripper_is_dropped(world) -> None:
    """Where is the press's (the planar world's rule); the physics must then set the block down
    under the gripper, on the table."""
    from sa_arm.worlds.arm.table_frame import planar_to_base

    scene = sample_scene("open", 17)
    world.reset(scene)
    _grasp_target(world, scene)
    _drive_to(world, scene.place, steps=60)
    r = world.step(np.zeros(2), True)
    assert int(r.view.phase) == Phase.PLACE
    for _ in range(3):  # the place primitive is lowering the block ...
        r = world.step(np.zeros(2), False)
    # ... which is then knocked off to the side, on the table outside the place radius
    off = planar_to_base(scene.place + np.array([3 * scene.place_radius, 0.0]))
    from sa_arm.worlds.arm.constants import BLOCK_HEIGHT, TABLE_TOP_Z

    _move_block(world, scene.target, np.array([*off, TABLE_TOP_Z + BLOCK_HEIGHT / 2]))
    for _ in range(80):
        if r.done:
            break
        r = world.step(np.zeros(2), False)
    assert r.done and r.outcome == Outcome.DROPPED
