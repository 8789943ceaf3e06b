"""The right electric gripper in the physics model: finger targets and grasp sensing.

Each finger slide has its own position actuator (the URDF's two transmissions); the targets are
mirrored (the URDF's ``mimic`` r = -l). The inner faces of the finger paddles are
``2 * PAD_INNER_OFFSET + q_l - q_r`` apart: 18 mm closed, 59.7 mm open (URDF geometry).
"""

from __future__ import annotations

import mujoco
import numpy as np

from sa_arm.worlds.arm.build import FINGER_PAD_GEOMS
from sa_arm.worlds.arm.constants import FINGER_JOINTS, finger_limits

PAD_INNER_OFFSET = 0.009
"""Distance of a paddle's inner face from the gripper axis with its finger at 0 [m] (URDF:
finger origin 1.5 mm off axis, paddle centre 17.25 mm out, half thickness 6.75 mm)."""
PAD_THICKNESS = 0.0135
"""Paddle extent along the finger axis [m] (URDF box 0.0135 m)."""
PAD_HALF_WIDTH = 0.005
"""Half thickness of a paddle across the finger axis [m] (URDF box 0.01 m)."""
SETTLED_SPEED = 2e-3
"""Finger speed below which the fingers count as settled [m/s]."""


class Gripper:
    """Finger commands and sensing on a physics model/data pair."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        self.model = model
        self.data = data
        self.stroke = float(finger_limits().upper[0])
        jids = [model.joint(n).id for n in FINGER_JOINTS]
        self.qadr = np.array([model.jnt_qposadr[j] for j in jids])
        self.dadr = np.array([model.jnt_dofadr[j] for j in jids])
        self.act = np.array([model.actuator(n).id for n in FINGER_JOINTS])
        self.pads = tuple(model.geom(n).id for n in FINGER_PAD_GEOMS)
        self.command = 0.0

    def set_opening(self, q: float) -> None:
        """Command each finger to ``q`` [m] from closed (0) towards open (stroke)."""
        self.command = float(np.clip(q, 0.0, self.stroke))
        self.data.ctrl[self.act] = (self.command, -self.command)

    def open(self) -> None:
        self.set_opening(self.stroke)

    def close(self) -> None:
        self.set_opening(0.0)

    def gap(self) -> float:
        """Distance between the paddles' inner faces [m]."""
        ql, qr = self.data.qpos[self.qadr]
        return float(2.0 * PAD_INNER_OFFSET + ql - qr)

    def settled(self) -> bool:
        return bool(np.all(np.abs(self.data.qvel[self.dadr]) < SETTLED_SPEED))

    def at_command(self, tolerance: float = 5e-4) -> bool:
        ql, qr = self.data.qpos[self.qadr]
        return abs(ql - self.command) < tolerance and abs(-qr - self.command) < tolerance

    def touching(self, geom: int) -> tuple[bool, bool]:
        """Whether the left and right paddles touch ``geom``."""
        left = right = False
        con = self.data.contact
        for i in range(self.data.ncon):
            g1, g2 = int(con.geom1[i]), int(con.geom2[i])
            if geom not in (g1, g2):
                continue
            other = g2 if g1 == geom else g1
            left |= other == self.pads[0]
            right |= other == self.pads[1]
        return left, right
