"""Authority back to the person when the assisted gripper is stuck (modes ``NAME+override``).

With the linear blend at ``alpha = 1`` the robot has full authority; where its own command goes
nowhere (``a_r`` = 0 at the corner of two obstacles, or pushing into one) the gripper stays
still however the person steers, until the episode times out. These stalls are every timeout
of the linear modes on the ``obstacles`` scenes (``stalled_episodes`` in ``sa-arm evaluate``).
The paper's arbitration has no rule for it; this wrapper adds the usual one of teleoperation
interfaces, a user override, to any mode:

- the gripper has been still (within :data:`~sa_arm.constants.STILL_RADIUS`, see
  :mod:`sa_arm.stillness`) for :data:`DETECT_TIME` of steered time (reach or carry; the count
  starts again after a grasp or place primitive, which holds the gripper by design) while the
  person commands at least :data:`MIN_COMMAND`: the person gets full authority
  (``alpha = 0``, ``a_s = a_u``) for :data:`HOLD_TIME`;
- after the hold, assistance resumes; if the gripper is still stuck, the override starts again.

The three values were fixed before the first evaluation and are not tuned on results.
``AssistOutput.override`` marks the overridden steps; the rollouts report ``override_time``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sa_arm.constants import DT
from sa_arm.policy.base import Assistance, AssistOutput
from sa_arm.stillness import Stillness
from sa_arm.worlds.base import Phase

SUFFIX = "+override"
"""Mode-name suffix that wraps a mode in :class:`StallOverride`."""
DETECT_TIME = 1.0
"""Still time that counts as stuck [s] (20 decisions; a person's reaction time is ~0.2-0.3 s,
an assisted gripper that pauses to turn is still for far less)."""
HOLD_TIME = 2.0
"""Time the person then keeps full authority [s] (at 0.1-0.2 m/s, 20-40 cm: past an
obstacle of the workspace)."""
MIN_COMMAND = 0.05
"""Operator speed from which the person is steering, not resting [m/s]."""


class StallOverride:
    """``NAME+override``: mode ``base`` with the stall override (module docstring).

    Args:
        base: The wrapped mode.
        detect_time: :data:`DETECT_TIME` [s].
        hold_time: :data:`HOLD_TIME` [s].
        min_command: :data:`MIN_COMMAND` [m/s].
    """

    def __init__(
        self,
        base: Assistance,
        detect_time: float = DETECT_TIME,
        hold_time: float = HOLD_TIME,
        min_command: float = MIN_COMMAND,
    ) -> None:
        self.base = base
        self.detect_steps = max(1, round(detect_time / DT))
        self.hold_steps = max(1, round(hold_time / DT))
        self.min_command = float(min_command)
        self.stillness = Stillness()
        self.hold = np.zeros(0, dtype=np.int64)

    def reset(self, obs: Any, targets: np.ndarray | None = None) -> None:
        self.base.reset(obs, targets=targets)
        self.stillness.reset()
        self.hold = np.zeros(len(obs.position), dtype=np.int64)

    def step(self, obs: Any, a_u: np.ndarray) -> AssistOutput:
        out = self.base.step(obs, a_u)
        # A grasp or place primitive holds the gripper and ignores planar commands: a stall
        # of the world's making, not of the assistance's; the count starts again after it.
        phase = np.asarray(obs.phase)
        steered = (phase == int(Phase.REACH)) | (phase == int(Phase.CARRY))
        self.stillness.update(obs.position, steered)
        self.stillness.restart(obs.position, ~steered)
        still = self.stillness.steps
        steering = np.linalg.norm(a_u, axis=1) >= self.min_command
        start = (still >= self.detect_steps) & steering & (self.hold == 0)
        self.hold[start] = self.hold_steps
        active = self.hold > 0
        self.hold = np.maximum(self.hold - 1, 0)
        out.override = active
        if active.any():
            out.a_s = np.where(active[:, None], a_u, out.a_s)
            out.alpha = np.where(active, 0.0, out.alpha)
        return out
