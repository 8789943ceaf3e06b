"""Reachability of the table rectangle, checked against Pinocchio's forward kinematics."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin

from sa_arm.constants import WORKSPACE_SIZE
from sa_arm.scene import sample_scene
from sa_arm.worlds.arm.constants import (
    ARM_JOINTS,
    GRASP_HEIGHT,
    HOVER_HEIGHT,
    TABLE_TOP_Z,
    arm_limits,
    urdf_path,
)
from sa_arm.worlds.arm.ik import solve_pose
from sa_arm.worlds.arm.reachability import reachability_check
from sa_arm.worlds.arm.scene_mjcf import ik_mjcf
from sa_arm.worlds.arm.table_frame import (
    base_to_planar,
    half_extents_to_base,
    planar_to_base,
    planar_to_point,
    planar_vector_to_base,
)


def test_table_map_is_rigid_and_keeps_metres() -> None:
    w, h = WORKSPACE_SIZE
    corners = np.array([[0, 0], [w, 0], [0, h], [w, h]])
    mapped = planar_to_base(corners)
    d_planar = np.linalg.norm(corners[:, None] - corners[None], axis=-1)
    d_base = np.linalg.norm(mapped[:, None] - mapped[None], axis=-1)
    np.testing.assert_allclose(d_base, d_planar, atol=1e-12)
    np.testing.assert_allclose(base_to_planar(mapped), corners, atol=1e-12)


def test_table_map_has_the_documented_origin_and_axes() -> None:
    """``table_frame`` docstring: planar (0, 0) is base (0.42, -0.10), planar +y is base +x
    (away from the robot), planar +x is base -y (the robot's right); so the rectangle is
    x in [0.42, 0.82], y in [-0.50, -0.10] (``TABLE_ORIGIN``), and a planar box's half extents
    swap axes."""
    np.testing.assert_allclose(planar_to_base([0.0, 0.0]), [0.42, -0.10], atol=1e-12)
    np.testing.assert_allclose(planar_to_base([0.4, 0.0]), [0.42, -0.50], atol=1e-12)
    np.testing.assert_allclose(planar_to_base([0.0, 0.4]), [0.82, -0.10], atol=1e-12)
    np.testing.assert_allclose(planar_to_base([0.4, 0.4]), [0.82, -0.50], atol=1e-12)
    np.testing.assert_allclose(planar_vector_to_base([1.0, 0.0]), [0.0, -1.0], atol=1e-12)
    np.testing.assert_allclose(planar_vector_to_base([0.0, 1.0]), [1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(base_to_planar([0.62, -0.30]), [0.2, 0.2], atol=1e-12)
    np.testing.assert_allclose(half_extents_to_base([0.05, 0.01]), [0.01, 0.05], atol=1e-12)
    np.testing.assert_allclose(
        planar_to_point(np.array([0.0, 0.0]), 0.1), [0.42, -0.10, TABLE_TOP_Z + 0.1], atol=1e-12
    )


def test_grid_corners_reachable_pointing_down() -> None:
    out = reachability_check(n_per_side=2)
    assert out["points"] == 8
    assert out["reached"] == 8, out["unreached"]
    assert out["min_joint_limit_margin_rad"] > 0.0
    # the arm is stretched at the far edge (planar y = H, away from the robot): the joints allow
    # less task-space speed there than at the near edge
    speed = {(x, y, h): s for x, y, h, s in out["planar_speed_m_s"]}
    h = WORKSPACE_SIZE[1]
    for x in (0.0, WORKSPACE_SIZE[0]):
        for z in (HOVER_HEIGHT, GRASP_HEIGHT):
            assert 0.0 < speed[(x, h, z)] < speed[(x, 0.0, z)]
    assert out["min_planar_speed_m_s"] == min(speed.values())


def test_ik_solution_verified_by_pinocchio() -> None:
    model = mujoco.MjModel.from_xml_string(ik_mjcf(sample_scene("open", 0)))
    pm = pin.buildModelFromUrdf(str(urdf_path()))
    pd = pm.createData()
    frame = pm.getFrameId("right_gripper")
    lim = arm_limits()
    for planar, h in (((0.0, 0.4), GRASP_HEIGHT), ((0.4, 0.0), HOVER_HEIGHT)):
        goal = planar_to_point(np.array(planar), h)
        sol = solve_pose(model, goal)
        assert np.all(sol.q >= lim.lower) and np.all(sol.q <= lim.upper)
        q = pin.neutral(pm)
        for name, value in zip(ARM_JOINTS, sol.q):
            q[pm.joints[pm.getJointId(name)].idx_q] = value
        pin.framesForwardKinematics(pm, pd, q)
        np.testing.assert_allclose(pd.oMf[frame].translation, goal, atol=1e-5)
        # gripper z axis points straight down
        np.testing.assert_allclose(pd.oMf[frame].rotation[:, 2], [0, 0, -1], atol=1e-5)
        assert goal[2] > TABLE_TOP_Z
