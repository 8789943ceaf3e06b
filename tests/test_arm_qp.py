"""The direct DAQP call of the IK step solves mink's own problem: same ``v`` as mink.solve_ik."""

from __future__ import annotations

import mink
import numpy as np
import pytest
from mink.limits.limit import Constraint

from sa_arm.scene import sample_scene
from sa_arm.worlds.arm.constants import IK_DAMPING
from sa_arm.worlds.arm.qp import solve_ik_step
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
    active = 0
    for i in range(300):
        if i % 30 == 0:  # a new planar velocity every 60 ms, up to the speed cap
            c.set_velocity(np.append(rng.uniform(-0.3, 0.3, 2), 0.0))
        world.tick()
        # The next tick's problem, with a target offset so the velocity limits can bind.
        goal = c.configuration.data.site_xpos[c._site] + rng.normal(0.0, 0.004, 3)
        c.frame_task.set_target(mink.SE3(np.concatenate([c._quat, goal])))
        ours = solve_ik_step(c.configuration, c._tasks, c.dt, IK_DAMPING, c.limits)
        ref = _mink(world, c.limits)
        np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-9)
        G = c.limits[1].compute_qp_inequalities(c.configuration, c.dt)
        active += int(np.any(np.abs(G.G @ (ref * c.dt) - G.h) < 1e-9))
    assert active > 0  # some steps were pressed against the velocity limit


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
