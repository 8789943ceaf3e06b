"""The arm's task-space speed limit: the estimate against hand-worked Jacobians and a linear
program on Pinocchio's Jacobian of the same URDF, and the controller's stretched-arm pushes."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from scipy.optimize import linprog

from sa_arm.constants import MAX_SPEED
from sa_arm.scene import sample_scene
from sa_arm.worlds.arm.constants import (
    ARM_JOINTS,
    IK_FAIL_DISTANCE,
    IK_SPEED_MARGIN,
    IK_VELOCITY_FRACTION,
    READY_POSTURE,
    arm_limits,
    urdf_path,
)
from sa_arm.worlds.arm.speed_limit import achievable_speed
from sa_arm.worlds.arm.world import ArmWorld

CAP = IK_VELOCITY_FRACTION * arm_limits().velocity


def _diagonal(*gains: float) -> np.ndarray:
    """A (6, 7) Jacobian: joint i moves twist coordinate i with ``gains[i]``; joint 7 nothing."""
    J = np.zeros((6, 7))
    J[range(6), range(6)] = gains
    return J


def test_decoupled_joints_hand_worked() -> None:
    J = _diagonal(2.0, 1.0, 1.0, 1.0, 1.0, 1.0)
    cap = np.array([1.0, 3.0, 1.0, 1.0, 1.0, 1.0, 1.0])
    # along x only joint 1 moves, at 1/2 rad/s per m/s: its cap 1 rad/s allows 2 m/s
    # (the damping lambda = 1e-8 m^2 shifts the answers by ~1e-8 relative)
    assert achievable_speed(J, np.array([1.0, 0.0, 0.0]), cap) == pytest.approx(2.0, rel=1e-7)
    # the length of the direction does not matter
    assert achievable_speed(J, np.array([5.0, 0.0, 0.0]), cap) == pytest.approx(2.0, rel=1e-7)
    # along (1, 1, 0)/sqrt 2: joint 1 needs 1/(2 sqrt 2), joint 2 1/sqrt 2 per m/s
    s = achievable_speed(J, np.array([1.0, 1.0, 0.0]), cap)
    assert s == pytest.approx(min(1.0 * 2 * math.sqrt(2), 3.0 * math.sqrt(2)), rel=1e-7)


def test_redundant_joints_share_the_motion() -> None:
    """Two joints that both move x: the minimum-norm solution gives each half."""
    J = _diagonal(1.0, 1.0, 1.0, 1.0, 1.0, 1.0)
    J[0, 6] = 1.0
    cap = np.array([0.4, 1.0, 1.0, 1.0, 1.0, 1.0, 2.0])
    assert achievable_speed(J, np.array([1.0, 0.0, 0.0]), cap) == pytest.approx(0.8, rel=1e-7)


def test_no_joint_needed_is_unlimited() -> None:
    """A direction no joint has to move for does not limit the speed (a frame on the joint axis
    itself would; here the Jacobian's z row is zero and the damped inverse asks for nothing)."""
    J = _diagonal(1.0, 1.0, 0.0, 1.0, 1.0, 1.0)
    assert achievable_speed(J, np.array([0.0, 0.0, 1.0]), CAP) == math.inf


def test_bad_input_is_named() -> None:
    J = _diagonal(1.0, 1.0, 1.0, 1.0, 1.0, 1.0)
    with pytest.raises(ValueError, match="non-zero"):
        achievable_speed(J, np.zeros(3), CAP)
    with pytest.raises(ValueError, match="non-zero"):
        achievable_speed(J, np.array([np.nan, 0.0, 0.0]), CAP)
    with pytest.raises(ValueError, match="expected jacobian"):
        achievable_speed(J[:3], np.ones(3), CAP)
    with pytest.raises(ValueError, match="expected jacobian"):
        achievable_speed(J, np.ones(2), CAP)
    bad = J.copy()
    bad[0, 0] = np.nan
    with pytest.raises(ValueError, match=r"not (finite|positive definite)"):
        achievable_speed(bad, np.ones(3), CAP)


def _pinocchio() -> tuple[pin.Model, pin.Data, int, list[int], list[int]]:
    pm = pin.buildModelFromUrdf(str(urdf_path()))
    iq = [pm.joints[pm.getJointId(n)].idx_q for n in ARM_JOINTS]
    iv = [pm.joints[pm.getJointId(n)].idx_v for n in ARM_JOINTS]
    return pm, pm.createData(), pm.getFrameId("right_gripper"), iq, iv


def _pin_jacobian(q_arm: np.ndarray) -> np.ndarray:
    """Pinocchio's (6, 7) Jacobian of the gripper frame, axes of the base frame."""
    pm, pd, frame, iq, iv = _pinocchio()
    q = pin.neutral(pm)
    q[iq] = q_arm
    J = pin.computeFrameJacobian(pm, pd, q, frame, pin.LOCAL_WORLD_ALIGNED)
    return np.asarray(J[:, iv])


def _best_speed(J: np.ndarray, u: np.ndarray, cap: np.ndarray) -> float:
    """The true largest speed along ``u`` (orientation held) within the caps, by LP:
    max s s.t. J qd = s [u; 0], |qd_i| <= cap_i."""
    n = J.shape[1]
    c = np.zeros(n + 1)
    c[-1] = -1.0
    A = np.hstack([J, -np.r_[u, 0.0, 0.0, 0.0][:, None]])
    bounds = [(-float(a), float(a)) for a in cap] + [(0.0, None)]
    res = linprog(c, A_eq=A, b_eq=np.zeros(6), bounds=bounds)
    assert res.success
    return float(res.x[-1])


def test_estimate_is_feasible_and_below_the_linear_program_on_pinocchio() -> None:
    """On Baxter's Jacobian (Pinocchio, same URDF) the estimate is a speed the joints can reach
    (the minimum-norm solution is one way to do it), so at most the LP's optimum. It is
    conservative: on these 12 random postures near the ready posture it is 0.54 of the optimum
    at worst, and above 0.9 of it for most."""
    rng = np.random.default_rng(3)
    ratios = []
    for _ in range(12):
        q = np.asarray(READY_POSTURE) + rng.normal(0.0, 0.3, 7)
        J = _pin_jacobian(q)
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        s = achievable_speed(J, u, CAP)
        best = _best_speed(J, u, CAP)
        assert s <= best * (1 + 1e-6)
        ratios.append(s / best)
        # the minimum-norm joint velocity at that speed moves the frame along u, within the caps
        qd = J.T @ np.linalg.solve(J @ J.T, np.r_[u, 0.0, 0.0, 0.0]) * s
        assert (np.abs(qd) / CAP).max() == pytest.approx(1.0)
        np.testing.assert_allclose(J @ qd, np.r_[u * s, 0.0, 0.0, 0.0], atol=1e-9)
    assert min(ratios) > 0.5
    assert np.median(ratios) > 0.9


@pytest.fixture(scope="module")
def world() -> ArmWorld:
    return ArmWorld()


def test_full_speed_push_to_the_far_edge_is_slowed_and_tracked(world: ArmWorld) -> None:
    """Along base +x from scene ``open`` 4 at full speed the stretched elbow cannot keep up
    (without the limit the frame fell 5 mm behind and the IK failed at x = 0.759 m). With it the
    target slows to the margin times the speed Pinocchio's Jacobian allows at the commanded
    configuration, and the frame stays within 1 mm of it."""
    world.reset(sample_scene("open", 4))
    c = world.controller
    c.set_velocity(np.array([MAX_SPEED, 0.0, 0.0]))
    limited = 0
    worst = 0.0
    while c.target[0] < 0.73:  # before the edge brake's reach (8.6 cm from x = 0.82)
        r = world.tick()
        assert not r.ik_failed
        limited += r.speed_limited
        worst = max(worst, r.target_error)
    assert limited > 100
    assert worst < 0.2 * IK_FAIL_DISTANCE
    u = np.array([1.0, 0.0, 0.0])
    allowed = IK_SPEED_MARGIN * achievable_speed(_pin_jacobian(c.q_cmd), u, CAP)
    assert allowed < 0.9 * MAX_SPEED
    assert np.linalg.norm(c.target_velocity) == pytest.approx(allowed, rel=0.02)


def test_feasible_command_is_not_touched(world: ArmWorld) -> None:
    """In the middle of the rectangle a full-speed command is far below what the joints allow:
    no tick is limited and the target reaches the commanded velocity exactly."""
    world.reset(sample_scene("open", 2))
    c = world.controller
    cmd = np.array([0.0, -MAX_SPEED, 0.0])
    c.set_velocity(cmd)
    for _ in range(150):
        assert not world.tick().speed_limited
    np.testing.assert_allclose(c.target_velocity, cmd, rtol=0, atol=1e-12)
