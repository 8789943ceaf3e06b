"""A network that turns NaN mid-episode: direct control from that step, logged once per episode.

The live shared policy used to log one warning per step of the fallback: an arbiter giving NaN
from step 20 of a planar ``sa-arm evaluate --modes learned --episodes 2`` wrote 77 identical
lines, one arm episode 134.
"""

from __future__ import annotations

import logging

import numpy as np
import torch

from sa_arm.policy.arbitration import ArbitrationNet
from sa_arm.policy.intent import IntentNet, IntentNetConfig
from sa_arm.policy.intent_predictor import IntentPredictor
from sa_arm.policy.shared import SharedAssistance
from sa_arm.scene import sample_scenes
from sa_arm.worlds.planar import PlanarWorldBatch

ONSET = 2
"""Step (0-based) from which the stub motion policy gives NaN in row 0 [steps]."""
STEPS = 6
"""Steps run per episode [steps]."""


class NaNFromOnset:
    """A motion policy commanding 0.1 m/s, NaN in row 0 from step :data:`ONSET` on."""

    def __init__(self) -> None:
        self.calls = 0

    def act(self, position, velocity, goal, obstacles, check=True):
        out = np.full(np.shape(position), 0.1)
        if self.calls >= ONSET:
            out[0] = np.nan
        self.calls += 1
        return out


def test_fallback_from_the_nan_step_is_logged_once_per_episode(caplog) -> None:
    torch.manual_seed(0)
    intent = IntentNet(IntentNetConfig(hidden=16, channels=(4, 4))).eval()
    arbiter = ArbitrationNet().eval()
    motion = NaNFromOnset()
    live = SharedAssistance(IntentPredictor(intent), motion, arbiter)
    world = PlanarWorldBatch(sample_scenes("open", 2, 3))
    view = world.view()
    a_u = np.array([[0.05, 0.02], [0.0, 0.05]])
    for episode in range(2):
        motion.calls = 0
        live.reset(view)
        caplog.clear()
        fallback, alpha, a_s = [], [], []
        with caplog.at_level(logging.WARNING, logger="sa_arm.policy.shared"):
            for _ in range(STEPS):
                out = live.step(view, a_u)
                fallback.append(out.fallback.copy())
                alpha.append(out.alpha.copy())
                a_s.append(out.a_s.copy())
        fallback_ = np.array(fallback)
        want = np.zeros((STEPS, 2), dtype=bool)
        want[ONSET:, 0] = True  # row 0 from the onset, row 1 never
        np.testing.assert_array_equal(fallback_, want)
        assert (np.array(alpha)[ONSET:, 0] == 0.0).all()
        np.testing.assert_array_equal(np.array(a_s)[ONSET:, 0], np.tile(a_u[0], (STEPS - ONSET, 1)))
        warnings = [r for r in caplog.records if r.levelno == logging.WARNING]
        assert len(warnings) == 1, f"episode {episode}: {[r.getMessage() for r in warnings]}"
        message = warnings[0].getMessage()
        assert f"at step {ONSET} in 1 episode(s) (rows [0])" in message
        assert "alpha = 0" in message
