"""Static inverse kinematics: a configuration that puts the gripper frame at a pose.

Iterates mink's differential IK (FrameTask + a weak PostureTask, ConfigurationLimit, daqp) to
convergence: first with the posture pull (it picks the elbow-up branch near
:data:`~sa_arm.worlds.arm.constants.READY_POSTURE`), then with a vanishing posture cost so the
result is exact. Each step is mink's QP as :class:`~sa_arm.worlds.arm.qp.IkProblem` assembles
it (the same problem as :func:`mink.solve_ik`, about half the time).
"""

from __future__ import annotations

from typing import NamedTuple

import mink
import mujoco
import numpy as np

from sa_arm.worlds.arm.constants import EE_FRAME, EE_ROTATION, READY_POSTURE
from sa_arm.worlds.arm.qp import IkProblem


class PoseSolution(NamedTuple):
    """A static IK result: ``q`` [rad] (7,), position error [m], rotation error [rad] (both from
    MuJoCo's forward kinematics of ``q``)."""

    q: np.ndarray
    position_error: float
    rotation_error: float


def target_pose(position: np.ndarray, rotation: np.ndarray | None = None) -> mink.SE3:
    """The gripper-frame pose at ``position`` (3,) [m] with ``rotation`` (default pointing down)."""
    R = np.asarray(EE_ROTATION if rotation is None else rotation, dtype=float)
    return mink.SE3.from_rotation_and_translation(mink.SO3.from_matrix(R), np.asarray(position))


def solve_pose(
    model: mujoco.MjModel,
    position: np.ndarray,
    q_init: np.ndarray | None = None,
    iterations: int = 300,
) -> PoseSolution:
    """Solve for the arm configuration that puts the gripper frame at ``position``, pointing down.

    Args:
        model: A 7-DoF arm model (the IK model of :mod:`sa_arm.worlds.arm.scene_mjcf`).
        position: Target of the gripper frame in the base frame (3,) [m].
        q_init: Seed configuration [rad] (default the ready posture).
        iterations: Iterations of each of the two phases.
    """
    cfg = mink.Configuration(model)
    seed = np.asarray(READY_POSTURE if q_init is None else q_init, dtype=float)
    cfg.update(seed)
    task = mink.FrameTask(EE_FRAME, "site", position_cost=1.0, orientation_cost=1.0)
    task.set_target(target_pose(position))
    posture = mink.PostureTask(model, cost=1e-2)
    posture.set_target(np.asarray(READY_POSTURE))
    problem = IkProblem(cfg, [task, posture], [mink.ConfigurationLimit(model)], 0.05, 1e-5)
    for cost in (1e-2, 1e-7):
        posture.set_cost(cost)
        for _ in range(iterations):
            cfg.integrate_inplace(problem.solve(), 0.05)
    site = model.site(EE_FRAME).id
    pos_err = float(np.linalg.norm(cfg.data.site_xpos[site] - np.asarray(position)))
    E = np.asarray(EE_ROTATION).T @ cfg.data.site_xmat[site].reshape(3, 3)
    s = 0.5 * np.linalg.norm([E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1]])
    rot_err = float(np.arctan2(s, 0.5 * (np.trace(E) - 1.0)))
    return PoseSolution(cfg.q.copy(), pos_err, rot_err)
