"""Build the MJCF of Baxter from example-robot-data's URDF.

The body tree, joint origins, axes, position limits, damping and inertias are copied from the
URDF (:func:`sa_arm.worlds.arm.constants.baxter_urdf`) with full float precision, so MuJoCo's
kinematics equal Pinocchio's for the same file (see :mod:`sa_arm.worlds.arm.kinematics_check`).

- Actuated: the 7 right-arm hinges (``right_s0`` ... ``right_w2``) and the two finger slides of
  the right electric gripper, each with a position actuator whose force is clipped to the URDF
  effort limit. Gravity is compensated (``gravcomp``) on the arm, as Baxter's own joint
  controllers do.
- Fixed: torso, head (``head_pan`` = 0) and the left arm, parked at
  :data:`~sa_arm.worlds.arm.constants.LEFT_ARM_PARK` (its joint rotations are baked into the
  body frames).
- Collision geometry: the URDF's own primitives for the right arm (cylinders become capsules of
  the same radius and the same extent along the axis where the cylinder is at least as long as
  its diameter; a shorter one becomes a capsule of half-length 1 mm, so it reaches one radius
  further than the cylinder's caps: ``right_upper_elbow``, ``right_lower_elbow``,
  ``right_upper_forearm`` and ``right_lower_forearm`` 107 / 100 / 88 / 100 mm -> 122 mm,
  ``right_hand_link`` 46.4 -> 82 mm, a conservative cover; the finger paddles stay boxes).
  The half-round finger tips and finger mounts are visual only: with the tips the open
  gripper would leave 48 mm between the fingers, less than the largest 50 mm block; the
  paddles leave 59.7 mm.
  Torso, pedestal and the left arm are visual only (their ``.DAE`` meshes are replaced by boxes
  and capsules), since the right arm never reaches them over the table.

Contact classes (``contype`` / ``conaffinity`` bits): environment (table, obstacles) 1 / 0,
blocks 2 / 7, right arm and gripper 4 / 1. So the arm touches the environment and the blocks,
blocks touch everything, and nothing else collides (no self collision is computed).

Run ``python -m sa_arm.worlds.arm.build [PATH]`` to write the robot-only model to
``assets/baxter/baxter.xml``; the worlds build it in memory with :func:`robot_mjcf`.
"""

from __future__ import annotations

import argparse
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sa_arm.atomic import write_text
from sa_arm.worlds.arm.constants import (
    ARM_JOINTS,
    CONTROL_RATE,
    EE_FRAME,
    FINGER_ARMATURE,
    FINGER_JOINTS,
    FINGER_KP,
    FINGER_KV,
    JOINT_ARMATURE,
    JOINT_KP,
    JOINT_KV,
    LEFT_ARM_PARK,
    PHYSICS_SUBSTEPS,
    baxter_urdf,
    urdf_path,
)
from sa_arm.worlds.arm.urdf import (
    Geometry,
    Inertial,
    Joint,
    Robot,
    axis_angle_matrix,
    matrix_to_quaternion,
)

ENV_CONTYPE, ENV_CONAFFINITY = 1, 0
BLOCK_CONTYPE, BLOCK_CONAFFINITY = 2, 7
ARM_CONTYPE, ARM_CONAFFINITY = 4, 1

ARM_ROOT_JOINT = ARM_JOINTS[0]
VISUAL_ONLY_LINKS = ("r_gripper_l_finger_tip", "r_gripper_r_finger_tip")
"""Right-arm links whose URDF collision primitives are kept as visuals only (see above)."""
FINGER_PAD_GEOMS = ("r_gripper_l_finger_pad", "r_gripper_r_finger_pad")
"""Names given to the finger paddle boxes (the contact surfaces of a grasp)."""
PLACEHOLDER_GEOMS: dict[str, tuple[str, tuple[float, ...], tuple[float, float, float]]] = {
    "torso": ("box", (0.13, 0.17, 0.32), (0.0, 0.0, 0.32)),
    "pedestal": ("cylinder", (0.16, 0.45), (0.0, 0.0, -0.5)),
    "head": ("box", (0.05, 0.13, 0.09), (0.06, 0.0, 0.0)),
}
"""Visual stand-ins for mesh-only links: (type, MuJoCo size [m], position [m])."""

POINT_MASS_INERTIA = 1e-12
"""Inertia [kg m^2] given to the URDF's point masses (inertia 0, which MuJoCo rejects)."""
PAD_SOLREF = "0.004 1"
"""Contact time constant [s] and damping ratio of the finger paddles (stiffer than MuJoCo's
default 0.02 s, so a 20 N squeeze indents a block by well under a millimetre)."""
PAD_SOLIMP = "0.95 0.99 0.0005"
"""Contact impedance of the finger paddles (width 0.5 mm)."""


@dataclass(frozen=True)
class BuildOptions:
    """What to put in the robot model.

    Attributes:
        finger_joints: Give the fingers slide joints and actuators. Without, the fingers are
            welded at ``finger_opening`` (the lean 7-DoF model used by the IK).
        finger_opening: Opening of each finger [m] when welded (0 closed ... 0.020833 open).
        visuals: Add visual-only geoms (torso, head, left arm, finger tips).
        actuators: Add position actuators.
    """

    finger_joints: bool = True
    finger_opening: float = 0.020833
    visuals: bool = True
    actuators: bool = True


def _num(x: float) -> str:
    return repr(float(x))


def _vec(v: np.ndarray | tuple[float, ...]) -> str:
    return " ".join(_num(x) for x in v)


def _geom_attrs(geo: Geometry) -> dict[str, str]:
    """MuJoCo type / size / pose of a URDF primitive (cylinder -> capsule of the same extent, or
    of half-length 1 mm when the cylinder is shorter than its diameter)."""
    attrs = {"pos": _vec(geo.origin.xyz), "quat": _vec(geo.origin.quaternion)}
    if geo.kind == "box":
        attrs.update(type="box", size=_vec(np.asarray(geo.size) / 2.0))
    elif geo.kind == "cylinder":
        radius, length = geo.size
        attrs.update(type="capsule", size=_vec((radius, max(length / 2.0 - radius, 1e-3))))
    elif geo.kind == "sphere":
        attrs.update(type="sphere", size=_vec(geo.size))
    else:
        raise ValueError(f"no primitive for {geo.kind}")
    return attrs


def _inertial(parent: ET.Element, inertial: Inertial) -> None:
    ixx, iyy, izz, ixy, ixz, iyz = inertial.inertia
    tensor = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    R = inertial.origin.rotation
    t = R @ tensor @ R.T  # inertia in the link frame (MuJoCo's fullinertia takes no quat)
    full = (t[0, 0], t[1, 1], t[2, 2], t[0, 1], t[0, 2], t[1, 2])
    if not np.all(np.linalg.eigvalsh(t) > 0):  # the URDF's zero-inertia point masses
        full = (POINT_MASS_INERTIA,) * 3 + (0.0, 0.0, 0.0)
    ET.SubElement(
        parent,
        "inertial",
        pos=_vec(inertial.origin.xyz),
        mass=_num(inertial.mass),
        fullinertia=_vec(full),
    )


class _Builder:
    def __init__(self, robot: Robot, options: BuildOptions) -> None:
        self.robot = robot
        self.options = options
        self.active = set(ARM_JOINTS) | (set(FINGER_JOINTS) if options.finger_joints else set())

    def park(self, joint: Joint) -> float:
        if joint.name in LEFT_ARM_PARK:
            return LEFT_ARM_PARK[joint.name]
        if joint.name in FINGER_JOINTS:
            hi = joint.limit.upper  # type: ignore[union-attr]
            return self.options.finger_opening if hi > 0 else -self.options.finger_opening
        return 0.0

    def body(self, parent: ET.Element, joint: Joint | None, link: str, arm: bool) -> None:
        el = ET.SubElement(parent, "body", name=link)
        if joint is not None:
            R = joint.origin.rotation
            pos = np.asarray(joint.origin.xyz)
            if joint.type != "fixed" and joint.name not in self.active:
                q = self.park(joint)
                if joint.type == "prismatic":
                    pos = pos + R @ np.asarray(joint.axis) * q
                else:
                    R = R @ axis_angle_matrix(joint.axis, q)
            el.set("pos", _vec(pos))
            el.set("quat", _vec(matrix_to_quaternion(R)))
            arm = arm or joint.name == ARM_ROOT_JOINT
            if arm:
                el.set("gravcomp", "1")
            if joint.name in self.active:
                self.joint(el, joint)
        info = self.robot.links[link]
        if info.inertial is not None and info.inertial.mass > 0:
            _inertial(el, info.inertial)
        self.geoms(el, link, arm)
        if link == EE_FRAME:
            ET.SubElement(el, "site", name=EE_FRAME, size="0.01", rgba="1 0.5 0 1", group="2")
        for child_joint in self.robot.children.get(link, ()):
            j = self.robot.joints[child_joint]
            self.body(el, j, j.child, arm)

    def joint(self, body: ET.Element, joint: Joint) -> None:
        lim = joint.limit
        assert lim is not None
        kind = "hinge" if joint.type in ("revolute", "continuous") else "slide"
        if joint.name in ARM_JOINTS:
            armature = JOINT_ARMATURE[ARM_JOINTS.index(joint.name)]
        else:
            armature = FINGER_ARMATURE
        ET.SubElement(
            body,
            "joint",
            name=joint.name,
            type=kind,
            axis=_vec(joint.axis),
            range=_vec((lim.lower, lim.upper)),
            limited="true",
            damping=_num(joint.damping),
            armature=_num(armature),
        )

    def geoms(self, body: ET.Element, link: str, arm: bool) -> None:
        info = self.robot.links[link]
        collide = arm and link not in VISUAL_ONLY_LINKS
        for i, geo in enumerate(info.collisions):
            if geo.kind == "mesh" or geo.kind == "sphere":  # meshes; self-collision envelopes
                continue
            finger_pad = link in ("r_gripper_l_finger", "r_gripper_r_finger") and i == 0
            is_collision = collide and (finger_pad or not link.startswith("r_gripper_"))
            if not is_collision and not self.options.visuals:
                continue
            attrs = _geom_attrs(geo)
            name = f"{link}_{i}"
            if finger_pad:
                name = FINGER_PAD_GEOMS[0 if "_l_finger" in link else 1]
            if is_collision:
                attrs.update(
                    name=name,
                    contype=str(ARM_CONTYPE),
                    conaffinity=str(ARM_CONAFFINITY),
                    group="0",
                    rgba="0.55 0.12 0.12 1",
                )
                if finger_pad:
                    attrs.update(
                        friction="1.5 0.02 0.001",
                        condim="4",
                        rgba="0.2 0.2 0.2 1",
                        solref=PAD_SOLREF,
                        solimp=PAD_SOLIMP,
                    )
            else:
                attrs.update(
                    name=name, contype="0", conaffinity="0", group="1", rgba="0.35 0.35 0.38 1"
                )
            ET.SubElement(body, "geom", **attrs)  # type: ignore[arg-type]  # typeshed: ** vs attrib
        if self.options.visuals and link in PLACEHOLDER_GEOMS:
            kind, size, pos = PLACEHOLDER_GEOMS[link]
            ET.SubElement(
                body,
                "geom",
                name=f"{link}_visual",
                type=kind,
                size=_vec(size),
                pos=_vec(pos),
                contype="0",
                conaffinity="0",
                group="1",
                rgba="0.2 0.2 0.22 1",
            )

    def actuators(self, root: ET.Element) -> None:
        act = ET.SubElement(root, "actuator")
        for i, name in enumerate(ARM_JOINTS):
            effort = self.robot.joint(name).limit.effort  # type: ignore[union-attr]
            ET.SubElement(
                act,
                "position",
                name=name,
                joint=name,
                kp=_num(JOINT_KP[i]),
                kv=_num(JOINT_KV[i]),
                ctrllimited="false",
                forcelimited="true",
                forcerange=_vec((-effort, effort)),
            )
        if self.options.finger_joints:
            for name in FINGER_JOINTS:
                lim = self.robot.joint(name).limit
                assert lim is not None
                ET.SubElement(
                    act,
                    "position",
                    name=name,
                    joint=name,
                    kp=_num(FINGER_KP),
                    kv=_num(FINGER_KV),
                    ctrlrange=_vec((lim.lower, lim.upper)),
                    ctrllimited="true",
                    forcelimited="true",
                    forcerange=_vec((-lim.effort, lim.effort)),
                )


def robot_tree(options: BuildOptions | None = None, robot: Robot | None = None) -> ET.Element:
    """The robot-only MJCF as an element tree (``<mujoco>`` root), ready to add a scene to."""
    options = options or BuildOptions()
    robot = robot or baxter_urdf()
    root = ET.Element("mujoco", model="baxter")
    ET.SubElement(
        root,
        "compiler",
        angle="radian",
        autolimits="true",
        inertiafromgeom="auto",
        fusestatic="true",
    )
    ET.SubElement(
        root,
        "option",
        timestep=_num(1.0 / (CONTROL_RATE * PHYSICS_SUBSTEPS)),
        integrator="implicitfast",
        cone="elliptic",
        impratio="10",
    )
    world = ET.SubElement(root, "worldbody")
    builder = _Builder(robot, options)
    builder.body(world, None, robot.root, arm=False)
    if options.actuators:
        builder.actuators(root)
    return root


def robot_mjcf(options: BuildOptions | None = None) -> str:
    """The robot-only MJCF text (``<compiler angle="radian"/>``, world frame = Baxter base)."""
    root = robot_tree(options)
    ET.indent(root)
    header = (
        f"<!-- Generated by sa_arm.worlds.arm.build from {urdf_path().name} "
        f"(example-robot-data); do not edit. -->\n"
    )
    return header + ET.tostring(root, encoding="unicode") + "\n"


def default_output() -> Path:
    """``assets/baxter/baxter.xml`` of the source checkout."""
    return Path(__file__).resolve().parents[3] / "assets" / "baxter" / "baxter.xml"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("path", nargs="?", type=Path, default=default_output())
    args = parser.parse_args(argv)
    write_text(args.path, robot_mjcf())
    print(f"wrote {args.path}")


if __name__ == "__main__":
    main()
