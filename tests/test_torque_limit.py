"""The IK step stays within the actuators' effort: MuJoCo's own inverse dynamics of each
commanded step (``mj_inverse``), not the limit's rows, is the check."""

from __future__ import annotations

import mujoco
import numpy as np

from sa_arm.scene import sample_scene
from sa_arm.worlds.arm.constants import IK_DAMPING, IK_EFFORT_FRACTION, arm_limits
from sa_arm.worlds.arm.controller import TickReport
from sa_arm.worlds.arm.qp import solve_ik_step
from sa_arm.worlds.arm.world import ArmWorld


def _reversals(world: ArmWorld, limited: bool) -> tuple[np.ndarray, int]:
    """Planar velocity reversals at 0.35 m/s every 60 ms (a step the arm cannot follow within
    a tick): per tick, the feed-forward torque of the commanded step by ``mj_inverse`` on the
    state the tick started from (N, 7) [N m], and the ticks solved without the effort limit."""
    world.reset(sample_scene("open", 4))
    c = world.controller
    if not limited:
        c.set_dynamics = lambda mass, bias: None  # type: ignore[method-assign]
    m, d = world.model, world.data
    before = mujoco.MjData(m)
    arm = world._dadr
    rate = 1.0 / world.tick_dt
    torques, relaxed = [], 0
    for i in range(240):
        if i % 30 == 0:
            sign = 1.0 if (i // 30) % 2 else -1.0
            c.set_velocity(np.array([0.35 * sign, 0.35 * sign, 0.0]))
        mujoco.mj_copyData(before, m, d)
        qd_prev = c.qd_cmd.copy()
        report = world.tick()
        relaxed += report.effort_relaxed
        before.qacc[:] = 0.0
        before.qacc[arm] = (c.qd_cmd - qd_prev) * rate
        mujoco.mj_inverse(m, before)
        torques.append(before.qfrc_inverse[arm].copy())
    return np.array(torques), relaxed


def test_commanded_steps_need_at_most_the_effort_fraction() -> None:
    bound = IK_EFFORT_FRACTION * arm_limits().effort
    tau, relaxed = _reversals(ArmWorld(), limited=True)
    assert relaxed == 0
    # the limit uses M and b of the last physics evaluation (the substep before): within 0.5 %
    assert np.all(np.abs(tau) <= 1.005 * bound)
    assert np.any(np.abs(tau) >= 0.99 * bound)  # the limit was reached, not just respected
    # the same commands without the limit ask for more than the actuators have
    free, _ = _reversals(ArmWorld(), limited=False)
    assert np.any(np.abs(free) > arm_limits().effort)


def test_no_step_within_the_effort_is_solved_without_it() -> None:
    world = ArmWorld()
    world.reset(sample_scene("open", 4))
    c = world.controller
    world.tick()
    others = [lim for lim in c.limits if lim is not c.effort_limit]
    expected = solve_ik_step(c.configuration, c._tasks, c.dt, IK_DAMPING, others)
    c.effort_limit.bound = -c.effort_limit.bound  # |tau| <= -x: no step satisfies it
    report = TickReport()
    got = c._solve(report)
    assert report.effort_relaxed
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12)


def test_effort_limit_rows_need_the_dynamics() -> None:
    world = ArmWorld()
    world.reset(sample_scene("open", 4))  # builds the controller; no tick yet
    c = world.controller
    G = c.effort_limit.compute_qp_inequalities(c.configuration, c.dt)
    assert G.h is not None and np.all(G.h >= 1e29)  # no dynamics given yet: inactive rows
    c.set_dynamics(np.eye(7), np.zeros(7))
    G = c.effort_limit.compute_qp_inequalities(c.configuration, c.dt)
    assert G.h is not None
    np.testing.assert_allclose(
        G.h[:7], c.dt**2 * IK_EFFORT_FRACTION * arm_limits().effort, rtol=1e-12
    )
