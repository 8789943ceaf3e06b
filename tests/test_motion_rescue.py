"""The motion policy's deadlock rescue: its rule counted by hand, and a real deadlock undone."""

from __future__ import annotations

import numpy as np
import pytest

from sa_arm.geometry import scene_sdf
from sa_arm.modes import ModeConfig, build_mode
from sa_arm.policy.motion_rescue import DETECT_STEPS, RESCUE_SPEED, MotionRescue
from sa_arm.scene import eval_scene_set
from sa_arm.worlds.base import Outcome, Phase, PlanarView
from sa_arm.worlds.planar import PlanarWorld

# one box, its top face at y = 0.15; a gripper 1 cm under it, the goal above it
BOX = np.array([[1.0, 1.0, 0.2, 0.2, 0.1, 0.05], [0, 0, 0, 0, 0, 0], [0, 0, 0, 0, 0, 0]])


class _Pushing:
    """A stand-in for pi_r whose unshielded command is fixed."""

    shield = False

    def __init__(self, command) -> None:
        self.command = np.asarray(command, dtype=float)

    def act(self, p, v, g, o, check=True, shield=None):
        return self.command.copy()


class _View:
    def __init__(self, position, phase=Phase.CARRY) -> None:
        self.position = np.atleast_2d(np.asarray(position, dtype=float))
        self.velocity = np.zeros((1, 2))
        self.phase = np.array([int(phase)])
        self.obstacles = BOX[None]


def _steps_until_active(rescue: MotionRescue, view: _View, goal, limit: int = 100) -> int | None:
    rescue.reset(1)
    a_r = np.zeros((1, 2))
    for k in range(1, limit + 1):
        rescue(view, np.atleast_2d(goal), a_r)
        if rescue.active[0]:
            return k
    return None


def test_a_network_pushing_into_an_obstacle_without_progress_is_rescued_after_detect_time():
    below = _View([0.2, 0.14])  # 1 cm under the box (its bottom face is at y = 0.15)
    goal = [0.2, 0.35]
    into = MotionRescue(_Pushing([0.0, 0.2]))  # up, into the box
    # no progress on step 1 (the first distance is the best), so blocked after DETECT_STEPS more
    assert _steps_until_active(into, below, goal) == DETECT_STEPS + 1
    # the rescue command: RESCUE_SPEED, first out of the 1.5 cm clearance (straight down), as
    # the gripper is inside it; from 2 cm under the face, sideways toward a corner of the box
    out = into(below, np.atleast_2d(goal), np.zeros((1, 2)))
    assert np.linalg.norm(out[0]) == pytest.approx(RESCUE_SPEED)
    np.testing.assert_allclose(out[0] / RESCUE_SPEED, [0.0, -1.0], atol=1e-12)
    clear = _View([0.2, 0.13])
    out = into(clear, np.atleast_2d(goal), np.zeros((1, 2)))
    assert np.linalg.norm(out[0]) == pytest.approx(RESCUE_SPEED)
    assert abs(out[0, 0]) > 0.9 * RESCUE_SPEED  # along the face, no longer into it


@pytest.mark.parametrize(
    ("command", "position", "goal", "phase"),
    [
        ([0.0, -0.2], [0.2, 0.14], [0.2, 0.35], Phase.CARRY),  # pushing away from the box
        ([0.0, 0.02], [0.2, 0.14], [0.2, 0.35], Phase.CARRY),  # too weak to count
        ([0.0, 0.2], [0.2, 0.10], [0.2, 0.35], Phase.CARRY),  # 5 cm away: not at the box
        ([0.0, 0.2], [0.2, 0.14], [0.2, 0.13], Phase.CARRY),  # 1 cm from its goal: arriving
        ([0.0, 0.2], [0.2, 0.14], [0.2, 0.35], Phase.GRASP),  # the world holds the gripper
    ],
)
def test_no_rescue_without_a_deadlock(command, position, goal, phase):
    rescue = MotionRescue(_Pushing(command))
    assert _steps_until_active(rescue, _View(position, phase), goal) is None


def _autonomy(scene, rescue: bool):
    world = PlanarWorld()
    view = world.reset(scene)
    mode = build_mode("autonomy", ModeConfig(scenes="obstacles", rescue=rescue))
    mode.reset(PlanarView.stack([view]), np.array([scene.target]))
    path, commands, rescued = [], [], 0
    while True:
        out = mode.step(PlanarView.stack([view]), np.zeros((1, 2)))
        result = world.step(out.a_s[0], bool(out.grasp[0]))
        view = result.view
        path.append(view.position.copy())
        commands.append(out.a_r[0].copy())
        rescued += bool(out.rescue[0]) if out.rescue is not None else 0
        if result.done:
            return result.outcome, np.array(path), np.array(commands), rescued


def test_a_real_deadlock_of_the_shipped_network_is_undone():
    # obstacles evaluation scene 77: carrying, pi_r drives the block into the corner between
    # two boxes and the shield stops it there
    scene = eval_scene_set("obstacles")[77]
    stuck, path, _, _ = _autonomy(scene, rescue=False)
    assert stuck == Outcome.TIMEOUT
    assert np.ptp(path[-200:], axis=0).max() < 0.005  # still for the last 10 s
    outcome, path, _, rescued = _autonomy(scene, rescue=True)
    assert outcome == Outcome.SUCCESS and rescued > 0
    assert scene_sdf(path, scene.obstacle_array()).min() > 0.0  # never inside an obstacle


def test_episodes_without_a_deadlock_are_unchanged():
    scene = eval_scene_set("obstacles")[0]
    plain = _autonomy(scene, rescue=False)
    with_rescue = _autonomy(scene, rescue=True)
    assert plain[0] == with_rescue[0] == Outcome.SUCCESS and with_rescue[3] == 0
    np.testing.assert_array_equal(plain[2], with_rescue[2])


class _Batch:
    def __init__(self, positions, phases) -> None:
        self.position = np.asarray(positions, dtype=float)
        self.velocity = np.zeros_like(self.position)
        self.phase = np.asarray(phases)
        self.obstacles = np.repeat(BOX[None], len(self.position), axis=0)


def test_the_batch_of_one_path_counts_as_the_array_path():
    rng = np.random.default_rng(5)
    one, two = MotionRescue(_Pushing([0.0, 0.2])), MotionRescue(_Pushing([0.0, 0.2]))
    one.reset(1)
    two.reset(2)
    p = np.array([0.2, 0.14])
    goals = [np.array([0.2, 0.35]), np.array([0.25, 0.35])]
    activated = 0
    for t in range(120):
        p = p + rng.normal(0.0, 0.002, 2) * (t % 7 != 0)  # mostly jitter: little progress
        phase = int(Phase.REACH) if t < 50 else int(Phase.CARRY) if t > 55 else int(Phase.GRASP)
        goal = goals[(t // 9) % 2]  # g* flips now and then
        out1 = one(_Batch([p], [phase]), goal[None], np.zeros((1, 2)))
        other = [0.05, 0.05]
        out2 = two(
            _Batch([p, other], [phase, int(Phase.REACH)]), np.stack([goal, goal]), np.zeros((2, 2))
        )
        assert one.active[0] == two.active[0] and one._since[0] == two._since[0]
        assert one._best[0] == two._best[0]
        np.testing.assert_array_equal(out1[0], out2[0])
        activated += bool(one.active[0])
    assert activated > 10  # both the count and the rescue command were compared


def test_the_quick_nearness_test_never_misses_a_near_obstacle():
    from sa_arm.policy.motion_rescue import BLOCK_DISTANCE, _maybe_near

    rng = np.random.default_rng(0)
    hits = 0
    for _ in range(3000):
        o = np.zeros((3, 6))
        for k in range(rng.integers(1, 4)):
            box = rng.random() < 0.5
            half = rng.uniform(0.01, 0.07, 2) if box else np.full(2, rng.uniform(0.02, 0.05))
            o[k] = [1.0, float(box), *rng.uniform(0.0, 0.4, 2), *half]
        p = rng.uniform(0.0, 0.4, 2)
        near = scene_sdf(p, o) <= BLOCK_DISTANCE
        hits += near
        assert _maybe_near(p, o) or not near
    assert hits > 100  # the near case was exercised
