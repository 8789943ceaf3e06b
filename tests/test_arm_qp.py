"""The IK step solves mink's own problem: the direct DAQP call gives mink.solve_ik's ``v``, and
the preassembled :class:`IkProblem` is :func:`mink.build_ik`'s QP element for element."""

from __future__ import annotations

from collections import Counter

import mink
import numpy as np
import pytest
from mink.limits.limit import Constraint

from sa_arm.scene import sample_scene
from sa_arm.worlds.arm.constants import HOVER_HEIGHT, IK_DAMPING
from sa_arm.worlds.arm.qp import IkProblem, solve_ik_step
from sa_arm.worlds.arm.world import ArmWorld


@pytest.fixture(scope="module")
def world() -> ArmWorld:
    w = ArmWorld()
    w.reset(sample_scene("obstacles", 3))
    return w


def _mink(world: ArmWorld, limits: list[mink.Limit]) -> np.ndarray:
    c = world.controller
    return mink.solve_ik(
        c.configuration,
        [c.frame_task, c.posture_task],
        c.dt,
        "daqp",
        damping=IK_DAMPING,
        limits=limits,
    )


def test_same_velocity_as_mink_while_the_gripper_moves(world: ArmWorld) -> None:
    c = world.controller
    rng = np.random.default_rng(0)
    active: Counter[tuple[int, int]] = Counter()
    for i in range(300):
        if i % 30 == 0:  # a new planar velocity every 60 ms, up to the speed cap
            c.set_velocity(np.append(rng.uniform(-0.3, 0.3, 2), 0.0))
        world.tick()
        # The next tick's problem, with a target offset so the velocity limits can bind.
        goal = c.configuration.data.site_xpos[c._site] + rng.normal(0.0, 0.004, 3)
        c.frame_task.set_target(mink.SE3(np.concatenate([c._quat, goal])))
        # with every limit (the effort limit binds first on such jumps), and without the
        # effort limit, so that the velocity limit binds
        for limits in (c.limits, [lim for lim in c.limits if lim is not c.effort_limit]):
            ours = solve_ik_step(c.configuration, c._tasks, c.dt, IK_DAMPING, limits)
            ref = _mink(world, limits)
            np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-9)
            for k, lim in enumerate(limits):
                G = lim.compute_qp_inequalities(c.configuration, c.dt)
                active[(len(limits), k)] += int(np.any(np.abs(G.G @ (ref * c.dt) - G.h) < 1e-9))
    n = len(c.limits)
    assert active[(n, n - 1)] > 0  # some steps were pressed against the effort limit
    assert active[(n - 1, 1)] > 0  # and without it, against the velocity limit


def test_no_limits_is_the_unconstrained_solution(world: ArmWorld) -> None:
    c = world.controller
    ours = solve_ik_step(c.configuration, c._tasks, c.dt, IK_DAMPING, [])
    np.testing.assert_allclose(ours, _mink(world, []), rtol=0, atol=1e-9)


class _Contradiction(mink.Limit):
    """dq_0 <= -1 and -dq_0 <= -1: no dq satisfies both."""

    def __init__(self, nv: int) -> None:
        self.nv = nv

    def compute_qp_inequalities(self, configuration: mink.Configuration, dt: float) -> Constraint:
        G = np.zeros((2, self.nv))
        G[0, 0], G[1, 0] = 1.0, -1.0
        return Constraint(G=G, h=np.array([-1.0, -1.0]))


def test_infeasible_problem_raises_like_mink(world: ArmWorld) -> None:
    c = world.controller
    bad = [_Contradiction(c.configuration.model.nv)]
    with pytest.raises(mink.NoSolutionFound):
        _mink(world, bad)
    with pytest.raises(mink.NoSolutionFound):
        solve_ik_step(c.configuration, c._tasks, c.dt, IK_DAMPING, bad)


def _assert_same_problem(ik: IkProblem, tasks: list, limits: list, dt: float) -> None:
    ref = mink.build_ik(ik.configuration, tasks, dt, IK_DAMPING, limits)
    H, c = ik.objective()
    G, h = ik.inequalities()
    np.testing.assert_array_equal(H, ref.P)
    np.testing.assert_array_equal(c, ref.q)
    np.testing.assert_array_equal(G, ref.G)
    np.testing.assert_array_equal(h, ref.h)


def test_preassembled_problem_is_minks_bit_for_bit_on_the_arm() -> None:
    """Obstacle scene, moving and carrying (the held-block proxy rows), targets off the frame so
    the velocity, joint and collision rows all change."""
    w = ArmWorld()
    w.reset(sample_scene("obstacles", 5))
    c = w.controller
    tasks, limits = c._tasks, c.limits
    ik = IkProblem(c.configuration, tasks, limits, c.dt, IK_DAMPING)
    assert ik._fast_posture == [False, True]
    assert ik._limit_kind == ["configuration", "velocity", "generic", "generic"]
    rng = np.random.default_rng(3)
    collision_rows = 0
    c.set_position(c.frame_position() - np.array([0.0, 0.0, HOVER_HEIGHT - 0.01]))
    for i in range(500):
        if i >= 350 and i % 40 == 30:  # down near the table first, then planar moves
            c.set_velocity(np.append(rng.uniform(-0.3, 0.3, 2), 0.0))
        if i == 400:
            c.set_held(True)
        w.tick()
        goal = c.configuration.data.site_xpos[c._site] + rng.normal(0.0, 0.01, 3)
        c.frame_task.set_target(mink.SE3(np.concatenate([c._quat, goal])))
        _assert_same_problem(ik, tasks, limits, c.dt)
        np.testing.assert_array_equal(
            ik.solve(), solve_ik_step(c.configuration, tasks, c.dt, IK_DAMPING, limits)
        )
        collision_rows += int(np.isfinite(ik.inequalities()[1][ik._limit_rows[2]]).sum())
    assert collision_rows > 0  # some pairs were within the detection distance


BALL_AND_FREE = """
<mujoco>
  <worldbody>
    <body name="base">
      <freejoint/>
      <geom type="box" size=".1 .1 .1"/>
      <body name="arm" pos="0 0 .2">
        <joint name="ball" type="ball" range="0 1.2"/>
        <geom type="capsule" fromto="0 0 0 0 0 .3" size=".03"/>
        <body name="tip" pos="0 0 .3">
          <joint name="hinge" type="hinge" axis="0 1 0" range="-1 1"/>
          <joint name="slide" type="slide" axis="0 0 1" range="0 .1"/>
          <geom type="sphere" size=".02"/>
          <site name="tool"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def test_models_with_ball_and_free_joints_use_minks_own_blocks() -> None:
    """Where ``q (-) q*`` is not a subtraction, every block goes through mink and still matches."""
    import mujoco

    model = mujoco.MjModel.from_xml_string(BALL_AND_FREE)
    cfg = mink.Configuration(model)
    frame = mink.FrameTask("tool", "site", position_cost=1.0, orientation_cost=0.5)
    posture = mink.PostureTask(model, cost=0.1)
    posture.set_target(cfg.q)
    names = {"hinge": 2.0, "slide": 0.5}
    limits = [mink.ConfigurationLimit(model), mink.VelocityLimit(model, names)]
    ik = IkProblem(cfg, [frame, posture], limits, 0.01, IK_DAMPING)
    assert ik._fast_posture == [False, False]
    assert ik._limit_kind == ["generic", "velocity"]
    rng = np.random.default_rng(1)
    for _ in range(20):
        q = cfg.q.copy()
        q[7:11] = rng.normal(size=4)
        q[7:11] /= np.linalg.norm(q[7:11])
        q[11:] = rng.uniform([-1.0, 0.0], [1.0, 0.1])
        cfg.update(q)
        frame.set_target(mink.SE3.sample_uniform())
        _assert_same_problem(ik, [frame, posture], limits, 0.01)


def test_preassembled_problem_refuses_what_it_cannot_assemble(world: ArmWorld) -> None:
    c = world.controller
    with pytest.raises(ValueError, match="inactive"):
        IkProblem(c.configuration, c._tasks, [mink.VelocityLimit(c.model, {})], c.dt, 1e-9)
    with pytest.raises(TypeError, match=r"not a mink\.Task"):
        IkProblem(c.configuration, [object()], [], c.dt, 1e-9)  # type: ignore[list-item]


def test_preassembled_infeasible_problem_raises_like_mink(world: ArmWorld) -> None:
    c = world.controller
    ik = IkProblem(c.configuration, c._tasks, [_Contradiction(c.model.nv)], c.dt, IK_DAMPING)
    with pytest.raises(mink.NoSolutionFound):
        ik.solve()
