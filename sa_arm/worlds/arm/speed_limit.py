"""The task-space speed the arm's joints can follow, and the target slowed to it.

Near the far edge of the table the arm is stretched: a planar speed of the gripper needs much
more elbow speed than in the middle of the rectangle. Without a limit the smoothed target runs
ahead of the frame the joints can reach at their velocity caps, the lag grows by about 0.1 mm
per tick, and the IK flags a failure at :data:`~sa_arm.worlds.arm.constants.IK_FAIL_DISTANCE`
(measured: 0.35 m/s along base +x from scene ``open`` 4, elbow ``right_e1`` at its cap, failure
at x = 0.759 m). The controller therefore limits the commanded speed to the speed the joints can
follow along the commanded direction, which it estimates here each tick.

**Estimate.** ``J`` is the (6, n) Jacobian of the gripper frame, linear rows over angular rows,
both in the base (world) frame. A gripper twist ``[u; 0]`` (unit direction ``u`` (3,), the
orientation held) at unit speed needs, at least in the least-squares sense, the joint velocity

    qd_u = J^T (J J^T + lambda I)^-1 [u; 0]                       [rad/s per m/s]

(the minimum-norm solution, damped by ``lambda`` so a singular ``J`` gives a finite answer).
The speed ``s`` [m/s] along ``u`` at which no joint exceeds its cap ``qd_max`` is

    s = min_i qd_max_i / |qd_u_i|

and ``inf`` when no joint has to move. The IK's QP also holds a posture and keeps clear of
collisions, so it does not follow this solution exactly; the controller keeps a margin
(:data:`~sa_arm.worlds.arm.constants.IK_SPEED_MARGIN`).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
from scipy.linalg.lapack import dposv

JACOBIAN_DAMPING: float = 1e-8
"""``lambda`` [m^2] of the damped right inverse: negligible against ``J J^T`` of the arm
(eigenvalues ~1e-2 .. 1 m^2 over the table), finite at a singularity."""


def achievable_speed(
    jacobian: np.ndarray, direction: np.ndarray, velocity_limit: np.ndarray
) -> float:
    """Largest speed [m/s] of the frame along ``direction`` within the joints' velocity caps.

    Args:
        jacobian: (6, n) frame Jacobian, linear rows [m/rad] then angular rows [1], base frame.
        direction: (3,) direction of motion in the base frame; normalised here (not zero).
        velocity_limit: (n,) joint velocity caps [rad/s], > 0.

    Returns:
        ``min_i qd_max_i / |qd_u_i|`` (module docstring); ``inf`` if no joint must move.

    Raises:
        ValueError: ``direction`` is zero or not finite, the shapes do not match, or the
            Jacobian is not finite.
    """
    J, u, cap = jacobian, direction, velocity_limit
    if J.shape != (6, cap.shape[0]) or u.shape != (3,):
        raise ValueError(
            f"achievable_speed: expected jacobian (6, n), direction (3,), velocity_limit (n,);"
            f" got {J.shape}, {u.shape}, {cap.shape}"
        )
    norm = math.sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2])
    if not (math.isfinite(norm) and norm > 0.0):
        raise ValueError(f"achievable_speed: direction must be finite and non-zero, got {u}")
    A = J @ J.T
    A += _DAMPING_EYE
    twist = np.zeros(6)
    twist[0], twist[1], twist[2] = u[0] / norm, u[1] / norm, u[2] / norm
    # Cholesky solve of the symmetric positive definite system (LAPACK dposv, a tenth of the
    # cost of np.linalg.solve at this size)
    _c, y, info = dposv(A, twist)
    if info != 0:
        raise ValueError(f"achievable_speed: J J^T is not positive definite (LAPACK info {info})")
    ratio = float((np.abs(J.T @ y) / cap).max())
    if not math.isfinite(ratio):
        raise ValueError("achievable_speed: the jacobian is not finite")
    return math.inf if ratio == 0.0 else 1.0 / ratio


_DAMPING_EYE = JACOBIAN_DAMPING * np.eye(6)


def worst_planar_speed(
    model: mujoco.MjModel,
    site: str,
    q: np.ndarray,
    velocity_limit: np.ndarray,
    directions: int = 32,
) -> float:
    """The smallest :func:`achievable_speed` [m/s] over ``directions`` planar (base x-y)
    directions, evenly spaced, of ``site`` at configuration ``q`` [rad] of ``model`` (a model
    whose ``qpos`` is the arm's joints, like the IK model)."""
    data = mujoco.MjData(model)
    data.qpos[: len(q)] = q
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    J = np.zeros((6, model.nv))
    mujoco.mj_jacSite(model, data, J[:3], J[3:], model.site(site).id)
    cap = np.asarray(velocity_limit, dtype=float)
    angles = np.linspace(0.0, 2.0 * np.pi, directions, endpoint=False)
    return min(achievable_speed(J, np.array([np.cos(t), np.sin(t), 0.0]), cap) for t in angles)
