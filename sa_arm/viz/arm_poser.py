"""Pose the arm world's MuJoCo model from a recorded step (for replays).

The physics model of the episode's scene is compiled (it is never stepped); each step sets the
7 arm joints from ``joint_q``, the fingers (from the phase: :meth:`ArmPoser.finger_opening`)
and the blocks' free joints from the reconstructed object poses (:mod:`sa_arm.viz.track`), and runs
``mj_kinematics``; the viewer then reads ``xpos/xmat`` and ``geom_xpos/geom_xmat`` as in a live
episode.
"""

from __future__ import annotations

import mujoco
import numpy as np

from sa_arm.scene import Scene
from sa_arm.viz.track import Track
from sa_arm.worlds.arm.constants import ARM_JOINTS, FINGER_JOINTS, finger_limits
from sa_arm.worlds.arm.gripper import PAD_INNER_OFFSET
from sa_arm.worlds.arm.scene_mjcf import physics_mjcf
from sa_arm.worlds.arm.table_frame import planar_to_base
from sa_arm.worlds.base import Phase


class ArmPoser:
    """A compiled physics model of ``scene`` posed step by step from a :class:`Track`."""

    def __init__(self, scene: Scene) -> None:
        self.scene = scene
        self.model = mujoco.MjModel.from_xml_string(physics_mjcf(scene))
        self.data = mujoco.MjData(self.model)
        m = self.model
        self._arm = np.array([m.jnt_qposadr[m.joint(n).id] for n in ARM_JOINTS])
        self._fingers = np.array([m.jnt_qposadr[m.joint(n).id] for n in FINGER_JOINTS])
        self._blocks = np.array(
            [m.jnt_qposadr[m.joint(f"block_{i}").id] for i in range(len(scene.objects))]
        )
        self._stroke = float(finger_limits().upper[0])

    def finger_opening(self, track: Track, t: int) -> float:
        """Each finger's opening [m], from the phase (episodes do not record the fingers).

        Closed on the block it carries; otherwise open in the grasp and place phases (where
        the primitives open them) and closed in the reach and carry, as in the simulation.
        """
        k = int(track.attached[t])
        if k < 0:
            opened = int(track.phase[t]) in (Phase.GRASP, Phase.PLACE)
            return self._stroke if opened else 0.0
        side = float(self.scene.object_sides[k])
        return float(np.clip((side - 2 * PAD_INNER_OFFSET) / 2, 0.0, self._stroke))

    def pose(self, track: Track, t: int) -> mujoco.MjData:
        """``data`` posed at step ``t`` of ``track`` (after ``mj_kinematics``)."""
        assert track.joint_q is not None
        d = self.data
        d.qpos[self._arm] = track.joint_q[t]
        q = self.finger_opening(track, t)
        d.qpos[self._fingers] = (q, -q)
        xy = planar_to_base(track.objects[t])
        for i, adr in enumerate(self._blocks):
            d.qpos[adr : adr + 3] = (xy[i, 0], xy[i, 1], track.object_z[t, i])
            d.qpos[adr + 3 : adr + 7] = (1.0, 0.0, 0.0, 0.0)
        mujoco.mj_kinematics(self.model, d)
        return d
