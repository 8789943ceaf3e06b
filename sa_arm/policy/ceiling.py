"""Ceiling modes: what an arbiter could reach with these operators, given the true goal.

Oracle modes like ``autonomy`` (the hidden target is given at reset, and never to a real
arbiter). They bound the learned modes from above, so that a missed target can be told apart
from a shortfall of learning:

- ``hindsight``: the **label policy** of the learned arbiter. The same intent, ``g*`` and
  ``a_r = pi_r(state, g*)`` as ``learned``, but ``alpha`` is the hindsight value of Eq. 3
  (:func:`~sa_arm.policy.hindsight.hindsight_alpha`) computed on the spot from
  ``a_h = pi_r(state, true goal)``, in the geometric blend. A learned arbiter trained by MSE
  on hindsight alpha imitates exactly this policy, so it cannot beat it by imitation.
- ``hindsight-linear``: the same for ``learned-linear``: the linear-blend analogue
  (:func:`~sa_arm.policy.hindsight.hindsight_alpha_linear`) in the linear blend.
- ``oracle-geometric``: perfect intent and full assistance in the geometric blend,
  ``a_s = R(theta_uh) a_u = |a_u| a_h / |a_h|``: the person's speed along the motion policy's
  direction toward the true goal (any geometric arbiter with a correct ``g*`` and ``alpha = 1``).
- ``oracle-linear``: perfect intent and full assistance in the linear blend, ``a_s = a_h``
  (``autonomy`` without the robot's own grasp presses: the person still presses).

Where the hindsight alpha is undefined (``valid`` False: a zero command, or ``a_u`` parallel to
``a_r``, where every alpha gives the same ``a_s``), the person keeps authority (``alpha = 0``).
"""

from __future__ import annotations

import numpy as np

from sa_arm.modes import ModeConfig, register_mode
from sa_arm.policy.autonomy import CARRY, true_goal
from sa_arm.policy.base import AssistOutput, PlanarObservation
from sa_arm.policy.blend import BLENDS
from sa_arm.policy.hindsight import hindsight_alpha, hindsight_alpha_linear
from sa_arm.policy.intent_predictor import IntentPredictor
from sa_arm.policy.motion import MotionPolicy
from sa_arm.policy.motion_rescue import MotionRescue

CEILING_MODES = {
    "hindsight": ("geometric", False),
    "hindsight-linear": ("linear", False),
    "oracle-geometric": ("geometric", True),
    "oracle-linear": ("linear", True),
}
"""Mode name -> (blend, perfect intent)."""
HINDSIGHT_ALPHA = {"geometric": hindsight_alpha, "linear": hindsight_alpha_linear}


class CeilingAssistance:
    """One of the :data:`CEILING_MODES` (see the module docstring).

    Args:
        intent: Stateful intent predictor (``g*`` of the ``hindsight`` modes).
        motion: Motion policy pi_r.
        blend: ``geometric`` or ``linear``.
        perfect_intent: Assist toward the true goal with ``alpha = 1`` (the ``oracle`` modes).
        rescue: Run pi_r through the motion deadlock rescue
            (:class:`~sa_arm.policy.motion_rescue.MotionRescue`), as every mode with pi_r does
            unless ``--no-rescue``.
    """

    def __init__(
        self,
        intent: IntentPredictor,
        motion: MotionPolicy,
        blend: str,
        perfect_intent: bool,
        rescue: bool = True,
    ) -> None:
        if blend not in BLENDS:
            raise ValueError(f"blend: expected one of {sorted(BLENDS)}, got {blend!r}")
        self.intent = intent
        self.motion = motion
        self.blend_name = blend
        self.blend = BLENDS[blend]
        self.perfect_intent = perfect_intent
        self.rescue = MotionRescue(motion) if rescue else None
        self.targets = np.zeros(0, dtype=np.int64)
        self.return_heatmap = False
        """Also return the intent heatmap (as :class:`~sa_arm.policy.shared.SharedAssistance`)."""

    def reset(self, obs: PlanarObservation, targets: np.ndarray | None = None) -> None:
        if targets is None:
            raise ValueError("ceiling modes need the true targets (they are oracle modes)")
        self.targets = np.asarray(targets, dtype=np.int64).reshape(-1)
        if len(self.targets) != len(obs.position):
            raise ValueError(f"targets: {len(self.targets)} rows for {len(obs.position)} episodes")
        self.intent.reset(len(obs.position))
        if self.rescue is not None:
            self.rescue.reset(len(obs.position))

    def step(self, obs: PlanarObservation, a_u: np.ndarray) -> AssistOutput:
        n = len(a_u)
        # the heatmap only when asked: an intent predictor of the two-argument protocol
        # (``step_view(obs, a_u)``, e.g. a user's) serves every other caller
        if self.return_heatmap:
            it = self.intent.step_view(obs, a_u, True)
        else:
            it = self.intent.step_view(obs, a_u)
        goal_true, _ = true_goal(obs, self.targets)
        a_h = self.motion.act(obs.position, obs.velocity, goal_true, obs.obstacles, check=False)
        if self.perfect_intent:
            a_r, alpha = a_h, np.ones(n)
            if self.rescue is not None:  # a_r drives the gripper; a_h stays the network's
                a_r = self.rescue(obs, goal_true, a_h)
        else:
            rows = np.arange(n)
            carry = obs.phase >= CARRY
            goal = np.where(carry[:, None], obs.place, obs.objects[rows, it.g_star])
            a_r = self.motion.act(obs.position, obs.velocity, goal, obs.obstacles, check=False)
            if self.rescue is not None:
                a_r = self.rescue(obs, goal, a_r)
            alpha, valid = HINDSIGHT_ALPHA[self.blend_name](a_u, a_r, a_h)
            alpha = np.where(valid, alpha, 0.0)
        return AssistOutput(
            a_s=self.blend(a_u, a_r, alpha),
            alpha=alpha,
            a_r=a_r,
            scores=it.scores,
            fallback=np.zeros(n, dtype=bool),
            g_star=None if self.perfect_intent else it.g_star,  # perfect: the true goal
            rescue=None if self.rescue is None else self.rescue.active.copy(),
            heatmap=getattr(it, "heatmap", None) if self.return_heatmap else None,
        )


def _build(config: ModeConfig, name: str) -> CeilingAssistance:
    from sa_arm.policy.shared_modes import networks

    intent, motion = networks(config)
    blend, perfect = CEILING_MODES[name]
    return CeilingAssistance(intent, motion, blend, perfect, rescue=config.rescue)


for _name in CEILING_MODES:
    register_mode(_name, _build)
