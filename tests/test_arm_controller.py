"""Task-space control of the arm: ruckig limits, edge stop, URDF joint limits, failure handling."""

from __future__ import annotations

import numpy as np
import pytest

from sa_arm.constants import MAX_ACCEL, MAX_SPEED, WORKSPACE_SIZE
from sa_arm.errors import InvalidCommandError
from sa_arm.scene import Disc, Scene, sample_scene
from sa_arm.worlds.arm.constants import HOVER_HEIGHT, TABLE_TOP_Z, VERTICAL_SPEED, arm_limits
from sa_arm.worlds.arm.world import ArmWorld


@pytest.fixture(scope="module")
def world() -> ArmWorld:
    return ArmWorld(record=True)


def test_smoothed_target_respects_speed_and_acceleration(world: ArmWorld) -> None:
    world.reset(sample_scene("open", 2))
    c = world.controller
    targets = []
    for i in range(200):
        if i == 0:
            c.set_velocity(np.array([MAX_SPEED, 0.0, 0.0]))
        if i == 100:
            c.set_velocity(np.array([-MAX_SPEED, 0.0, 0.0]))
        world.tick()
        targets.append(c.target.copy())
    p = np.array(targets)
    v = np.diff(p, axis=0) * world.control_rate
    a = np.diff(v, axis=0) * world.control_rate
    assert np.linalg.norm(v, axis=1).max() <= MAX_SPEED * (1 + 1e-6)
    assert np.linalg.norm(a, axis=1).max() <= MAX_ACCEL * (1 + 1e-3)
    np.testing.assert_allclose(p[:, 2], TABLE_TOP_Z + HOVER_HEIGHT, atol=1e-9)  # height held


def test_command_stops_at_table_edge(world: ArmWorld) -> None:
    scene = sample_scene("open", 4)
    world.reset(scene)
    for _ in range(40):  # 2 s towards planar -x at full speed
        r = world.step(np.array([-MAX_SPEED, 0.0]), False)
    assert r.info["edge_stop"] or r.view.position[0] < 0.01
    assert r.view.position[0] >= -0.002
    assert abs(r.view.velocity[0]) < 0.01
    for _ in range(30):
        r = world.step(np.array([0.0, MAX_SPEED]), False)
    assert r.view.position[1] <= WORKSPACE_SIZE[1] + 0.002


def test_nan_command_rejected_naming_the_field(world: ArmWorld) -> None:
    world.reset(sample_scene("open", 5))
    with pytest.raises(InvalidCommandError, match="a_s"):
        world.step(np.array([np.nan, 0.0]), False)
    with pytest.raises(InvalidCommandError, match="a_s"):
        world.step(np.array([0.1, 0.0, 0.0]), False)


def test_fast_command_is_clipped_and_flagged(world: ArmWorld) -> None:
    world.reset(sample_scene("open", 6))
    speeds = []
    for _ in range(10):
        r = world.step(np.array([0.0, 3.0]), False)
        speeds.append(np.linalg.norm(r.view.velocity))
    assert r.info["clipped"]
    assert max(speeds) <= MAX_SPEED * 1.05


def test_joint_motion_within_urdf_limits(world: ArmWorld) -> None:
    world.reset(sample_scene("open", 7))
    world.records = []
    for i in range(30):
        world.step(np.array([0.3, 0.2]) * (1 if i < 15 else -1), False)
    rec = np.array(world.records)
    lim = arm_limits()
    q, qd, qd_cmd = rec[:, 10:17], rec[:, 17:24], rec[:, 24:31]
    assert np.all(q >= lim.lower) and np.all(q <= lim.upper)
    assert np.all(np.abs(qd) <= lim.velocity)
    assert np.all(np.abs(qd_cmd) <= lim.velocity * (1 + 1e-9))


def test_blocked_target_flags_ik_failure_and_holds(world: ArmWorld) -> None:
    base = sample_scene("open", 8)
    # A wide column right in front of the start.
    start = np.array([0.2, 0.05])
    scene = Scene(
        objects=base.objects,
        object_sides=base.object_sides,
        target=base.target,
        place=np.array([0.35, 0.05]),
        start=start,
        obstacles=(Disc((0.2, 0.16), 0.05),),
        family="obstacles",
    )
    world.reset(scene)
    world.records = []
    flagged = False
    for _ in range(60):
        r = world.step(np.array([0.0, 0.2]), False)
        flagged |= r.info["ik_failed"]
        assert not r.done
    assert flagged
    rec = np.array(world.records)
    assert rec[:, 3].sum() == 0  # no arm-obstacle penetration
    # it stopped short of the column (fingers reach 22.5 mm towards it, plus mink's margin)
    assert r.view.position[1] < 0.16 - 0.05 - 0.02


def test_velocity_mode_returns_the_target_to_the_hover_height(world: ArmWorld) -> None:
    """An IK failure restarts the target on the commanded frame, height included; velocity mode
    then brings it back to the hover height within the vertical limits, without overshoot."""
    world.reset(sample_scene("open", 3))
    c = world.controller
    hover = TABLE_TOP_Z + HOVER_HEIGHT
    for _ in range(20):  # at rest at the hover height
        world.tick()
    assert c.target[2] == pytest.approx(hover, abs=1e-9)
    off = c.target.copy()
    off[2] = hover + 0.004  # as left by a pull-back to a frame 4 mm high (within IK_FAIL_DISTANCE)
    c._hold_target(off)
    z = [c.target[2]]
    for _ in range(1000):  # 2 s, no planar command
        c.set_velocity(np.zeros(3))
        world.tick()
        z.append(c.target[2])
    z = np.array(z)
    vz = np.diff(z) * world.control_rate
    assert abs(z[-1] - hover) < 1e-4  # back within 0.1 mm (time constant 0.2 s)
    assert z.min() >= hover - 1e-6  # no overshoot below it
    assert np.abs(vz).max() <= VERTICAL_SPEED * (1 + 1e-6)
    assert np.abs(np.diff(vz) * world.control_rate).max() <= MAX_ACCEL * (1 + 1e-3)


@pytest.mark.parametrize("jerk", [30.0, 120.0])
def test_jerk_limit_sets_how_fast_a_reversal_is_taken_up(jerk: float) -> None:
    """A full reversal of the command (+v_max to -v_max) takes the time-optimal jerk-limited
    profile's 2 v_max / a_max + a_max / j (acceleration ramps of a_max / j at each end), and the
    target's third difference stays within the jerk limit."""
    w = ArmWorld(ee_max_jerk=jerk)
    w.reset(sample_scene("open", 2))
    c = w.controller
    c.set_velocity(np.array([MAX_SPEED, 0.0, 0.0]))
    for _ in range(250):  # 0.5 s: at speed
        w.tick()
    c.set_velocity(np.array([-MAX_SPEED, 0.0, 0.0]))
    p = [c.target.copy()]
    for _ in range(300):
        w.tick()
        p.append(c.target.copy())
    v = np.diff(np.array(p), axis=0) * w.control_rate
    j = np.diff(v, n=2, axis=0) * w.control_rate**2
    assert v[0, 0] == pytest.approx(MAX_SPEED, rel=1e-3)
    reversed_at = int(np.argmax(v[:, 0] <= -MAX_SPEED * (1 - 1e-6))) / w.control_rate
    expected = 2 * MAX_SPEED / MAX_ACCEL + MAX_ACCEL / jerk
    assert reversed_at == pytest.approx(expected, abs=2.0 / w.control_rate)
    assert np.abs(j).max() <= jerk * (1 + 1e-6)


def test_bad_rates_are_named() -> None:
    for bad in (-500.0, 0.0, float("inf"), float("nan"), "500", None, True):
        with pytest.raises(ValueError, match="control_rate"):
            ArmWorld(control_rate=bad)
    for bad in (0, -1, 1.5, "2", None):
        with pytest.raises(ValueError, match="substeps"):
            ArmWorld(substeps=bad)


def test_bad_jerk_limit_is_named() -> None:
    with pytest.raises(ValueError, match="ee_max_jerk"):
        ArmWorld(ee_max_jerk=0.0)
    with pytest.raises(ValueError, match="ee_max_jerk"):
        ArmWorld(ee_max_jerk=float("nan"))
    # not numbers: a bare "could not convert string to float: 'x'" / TypeError before
    for bad in ("x", None, True):
        with pytest.raises(ValueError, match="ee_max_jerk"):
            ArmWorld(ee_max_jerk=bad)


def test_a_bad_target_is_refused_and_the_controller_still_moves(world: ArmWorld) -> None:
    """A NaN goal reached ruckig's input (a bare RuckigError on every tick until another goal
    was set); a NaN velocity was turned by the edge limit into a drive to the near edge."""
    world.reset(sample_scene("open", 3))
    c = world.controller
    for bad in ([np.nan, 0.0, 0.0], [0.5, -0.3], [np.inf, 0.0, 0.0]):
        with pytest.raises(InvalidCommandError, match="position"):
            c.set_position(np.array(bad))
        with pytest.raises(InvalidCommandError, match="velocity"):
            c.set_velocity(np.array(bad))
    for bad_speed in (0.0, -0.1, float("nan")):
        with pytest.raises(InvalidCommandError, match="speed"):
            c.set_position(c.target + 0.01, bad_speed)
    # a valid goal 3 cm along base x and 2 cm up: the physical gripper gets there
    goal = world.ee_position() + np.array([0.03, 0.0, 0.02])
    c.set_position(goal)
    for _ in range(500):  # 1 s
        world.tick()
    assert c.position_reached()
    np.testing.assert_allclose(world.ee_position(), goal, atol=1e-3)
