"""Cross-check of the MuJoCo model's kinematics against Pinocchio on the same URDF.

For random right-arm configurations drawn uniformly within the URDF limits, compares the pose of
the ``right_gripper`` frame (MuJoCo site vs. Pinocchio frame placement) and its 6 x 7 Jacobian
(MuJoCo ``mj_jacSite`` vs. Pinocchio ``LOCAL_WORLD_ALIGNED`` frame Jacobian: linear velocity of
the frame origin and angular velocity, both in the base frame, per arm joint velocity).
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from sa_arm.worlds.arm.build import BuildOptions, robot_mjcf
from sa_arm.worlds.arm.checks import check_count
from sa_arm.worlds.arm.constants import ARM_JOINTS, EE_FRAME, arm_limits, urdf_path


def _rotation_error(Ra: np.ndarray, Rb: np.ndarray) -> float:
    """Angle of ``Ra^T Rb`` [rad], by ``atan2(|sin|, cos)`` (accurate near zero)."""
    E = Ra.T @ Rb
    s = 0.5 * np.linalg.norm([E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1]])
    c = 0.5 * (np.trace(E) - 1.0)
    return float(np.arctan2(s, c))


def check_kinematics(n_configurations: int = 1000, seed: int = 0) -> dict[str, Any]:
    """Compare end-effector pose and Jacobian of MuJoCo and Pinocchio.

    Args:
        n_configurations: Random configurations to compare.
        seed: Seed of the configurations.

    Returns:
        ``{"configurations", "max_position_error_m", "max_rotation_error_rad",
        "max_jacobian_error"}``; the Jacobian error is the largest absolute entry difference
        ([m/rad] for the linear rows, [rad/rad] for the angular rows).
    """
    import pinocchio as pin

    n_configurations = check_count(n_configurations, "n_configurations")

    model = mujoco.MjModel.from_xml_string(robot_mjcf(BuildOptions(actuators=False)))
    data = mujoco.MjData(model)
    site = model.site(EE_FRAME).id
    qadr = np.array([model.jnt_qposadr[model.joint(n).id] for n in ARM_JOINTS])
    dadr = np.array([model.jnt_dofadr[model.joint(n).id] for n in ARM_JOINTS])

    pmodel = pin.buildModelFromUrdf(str(urdf_path()))
    pdata = pmodel.createData()
    frame = pmodel.getFrameId(EE_FRAME)
    pq = np.array([pmodel.joints[pmodel.getJointId(n)].idx_q for n in ARM_JOINTS])
    pv = np.array([pmodel.joints[pmodel.getJointId(n)].idx_v for n in ARM_JOINTS])

    lim = arm_limits()
    rng = np.random.default_rng(seed)
    jacp = np.zeros((3, model.nv))
    jacr = np.zeros((3, model.nv))
    max_pos = max_rot = max_jac = 0.0
    for _ in range(n_configurations):
        q = rng.uniform(lim.lower, lim.upper)
        data.qpos[:] = 0.0
        data.qpos[qadr] = q
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        mujoco.mj_jacSite(model, data, jacp, jacr, site)
        J_mj = np.vstack([jacp[:, dadr], jacr[:, dadr]])

        pq_full = pin.neutral(pmodel)
        pq_full[pq] = q
        pin.computeJointJacobians(pmodel, pdata, pq_full)
        pin.updateFramePlacements(pmodel, pdata)
        oMf = pdata.oMf[frame]
        J_pin = pin.getFrameJacobian(pmodel, pdata, frame, pin.LOCAL_WORLD_ALIGNED)[:, pv]

        max_pos = max(max_pos, float(np.linalg.norm(data.site_xpos[site] - oMf.translation)))
        max_rot = max(max_rot, _rotation_error(data.site_xmat[site].reshape(3, 3), oMf.rotation))
        max_jac = max(max_jac, float(np.max(np.abs(J_mj - J_pin))))
    return {
        "configurations": int(n_configurations),
        "max_position_error_m": max_pos,
        "max_rotation_error_rad": max_rot,
        "max_jacobian_error": max_jac,
    }
