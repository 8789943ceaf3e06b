"""The Baxter MJCF against independent facts: the URDF text itself and Pinocchio."""

from __future__ import annotations

import importlib.metadata
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from sa_arm.worlds.arm.build import BuildOptions, default_output, robot_mjcf
from sa_arm.worlds.arm.constants import ARM_JOINTS, FINGER_JOINTS, arm_limits, urdf_path
from sa_arm.worlds.arm.kinematics_check import check_kinematics

URDF = Path(
    str(
        importlib.metadata.distribution("example-robot-data").locate_file(
            "cmeel.prefix/share/example-robot-data/robots/baxter_description/urdf/baxter.urdf"
        )
    )
)


def _urdf_limit(name: str) -> dict[str, float]:
    root = ET.parse(URDF).getroot()
    for j in root.findall("joint"):
        if j.get("name") == name:
            return {k: float(v) for k, v in j.find("limit").attrib.items()}
    raise KeyError(name)


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(robot_mjcf())


def test_urdf_located_in_the_installed_distribution() -> None:
    assert urdf_path() == URDF
    assert URDF.is_file()


def test_compiler_uses_radians() -> None:
    root = ET.fromstring(robot_mjcf().split("-->", 1)[1])
    assert root.find("compiler").get("angle") == "radian"


def test_joint_ranges_equal_the_urdf(model: mujoco.MjModel) -> None:
    for name in (*ARM_JOINTS, *FINGER_JOINTS):
        lim = _urdf_limit(name)
        np.testing.assert_array_equal(model.joint(name).range, [lim["lower"], lim["upper"]])


def test_velocity_and_effort_limits_come_from_the_urdf(model: mujoco.MjModel) -> None:
    lim = arm_limits()
    expected_v = [_urdf_limit(n)["velocity"] for n in ARM_JOINTS]
    assert expected_v == [1.5, 1.5, 1.5, 1.5, 4.0, 4.0, 4.0]
    np.testing.assert_array_equal(lim.velocity, expected_v)
    for name in ARM_JOINTS:
        effort = _urdf_limit(name)["effort"]
        np.testing.assert_array_equal(model.actuator(name).forcerange, [-effort, effort])


def test_arm_link_masses_equal_the_urdf(model: mujoco.MjModel) -> None:
    root = ET.parse(URDF).getroot()
    masses = {
        link.get("name"): float(link.find("inertial/mass").get("value"))
        for link in root.findall("link")
        if link.find("inertial/mass") is not None
    }
    # right_upper_shoulder has no welded children: its body mass is the URDF link mass.
    assert model.body("right_upper_shoulder").mass[0] == pytest.approx(
        masses["right_upper_shoulder"], abs=1e-12
    )
    assert model.body("right_lower_shoulder").mass[0] == pytest.approx(
        masses["right_lower_shoulder"] + masses["right_upper_elbow_visual"], abs=1e-12
    )


def test_forward_kinematics_match_pinocchio(model: mujoco.MjModel) -> None:
    data = mujoco.MjData(model)
    pm = pin.buildModelFromUrdf(str(URDF))
    pd = pm.createData()
    frame = pm.getFrameId("right_gripper")
    rng = np.random.default_rng(1)
    lim = arm_limits()
    for _ in range(20):
        q = rng.uniform(lim.lower, lim.upper)
        data.qpos[:] = 0.0
        for name, value in zip(ARM_JOINTS, q):
            data.qpos[model.jnt_qposadr[model.joint(name).id]] = value
        mujoco.mj_kinematics(model, data)
        pq = pin.neutral(pm)
        for name, value in zip(ARM_JOINTS, q):
            pq[pm.joints[pm.getJointId(name)].idx_q] = value
        pin.framesForwardKinematics(pm, pd, pq)
        site = model.site("right_gripper").id
        np.testing.assert_allclose(data.site_xpos[site], pd.oMf[frame].translation, atol=1e-9)
        np.testing.assert_allclose(
            data.site_xmat[site].reshape(3, 3), pd.oMf[frame].rotation, atol=1e-9
        )


def test_check_kinematics_meets_targets() -> None:
    out = check_kinematics(n_configurations=100, seed=3)
    assert set(out) == {
        "configurations",
        "max_position_error_m",
        "max_rotation_error_rad",
        "max_jacobian_error",
    }
    assert out["configurations"] == 100
    assert out["max_position_error_m"] <= 1e-6
    assert out["max_jacobian_error"] <= 1e-6
    assert out["max_rotation_error_rad"] <= 1e-6


def _numbers(value: str) -> list[float] | None:
    try:
        return [float(v) for v in value.split()]
    except ValueError:
        return None


def test_generated_asset_is_reproducible() -> None:
    # The same elements and attributes in the same order; numbers equal to 1e-12 (the URDF's
    # rpy -> quaternion products differ in the last bit between CPUs' BLAS kernels).
    shipped = list(ET.fromstring(default_output().read_text()).iter())
    built = list(ET.fromstring(robot_mjcf()).iter())
    assert [e.tag for e in shipped] == [e.tag for e in built]
    for a, b in zip(shipped, built, strict=True):
        assert list(a.attrib) == list(b.attrib), a.tag
        for key, value in a.attrib.items():
            x, y = _numbers(value), _numbers(b.attrib[key])
            if x is None or y is None:
                assert value == b.attrib[key], (a.tag, key)
            else:
                np.testing.assert_allclose(x, y, rtol=1e-12, atol=1e-15, err_msg=f"{a.tag} {key}")


def test_lean_ik_model_has_only_the_arm_joints() -> None:
    m = mujoco.MjModel.from_xml_string(
        robot_mjcf(BuildOptions(finger_joints=False, visuals=False, actuators=False))
    )
    assert m.nv == 7
    assert [m.joint(i).name for i in range(m.njnt)] == list(ARM_JOINTS)
