"""Operators in episodes longer than the ``max_steps`` their noise is drawn for.

A world may run longer than :data:`~sa_arm.constants.MAX_STEPS` (``sa-arm view --max-steps``,
``make_jobs(max_steps=...)``) while the operators draw their streams for ``MAX_STEPS``. Past it
the heading error must stay a stationary Ornstein-Uhlenbeck process (SD 1 in units of
``heading_noise``) and a corruption must keep its per-step probability; both once froze at the
value of the last drawn step.
"""

import numpy as np

from sa_arm.constants import MAX_STEPS
from sa_arm.operators.corruptions import Laggy
from sa_arm.operators.participant import SimulatedParticipants
from sa_arm.operators.population import participants
from sa_arm.scene import sample_scenes
from sa_arm.worlds.planar import PlanarWorldBatch


def test_heading_error_keeps_varying_past_max_steps():
    n = 8
    scenes = sample_scenes("open", n, 1)
    ops = SimulatedParticipants(participants("train")[:n])
    world = PlanarWorldBatch(scenes, max_steps=3 * MAX_STEPS)
    ops.reset(scenes, list(range(n)))
    view = world.view()
    heading = []
    for _ in range(3 * MAX_STEPS):
        a, g = ops.act(view)
        heading.append(ops.heading.copy())
        if not world.done.all():
            view, _, _ = world.step(a, g)
    late = np.array(heading)[MAX_STEPS + 60 :]  # past the drawn steps, transient gone
    # OU with unit stationary variance: about 1 pooled over rows, and changing every step.
    assert 0.6 < late.std() < 1.5
    assert (np.abs(np.diff(late, axis=0)) > 0).mean() > 0.99


class _Counting:
    """A batch whose command on step t is (t, 0): a repeat is visible as an old t."""

    def __init__(self, n: int) -> None:
        self.n = n

    def reset(self, scenes, seeds) -> None:
        self.t = 0

    def act(self, view):
        self.t += 1
        return np.tile([float(self.t), 0.0], (self.n, 1)), np.zeros(self.n, dtype=bool)


def test_laggy_keeps_its_probability_past_max_steps():
    n, p, steps = 200, 0.3, 3 * MAX_STEPS
    lag = Laggy(_Counting(n), p)
    lag.reset([None] * n, list(range(n)))
    out = np.array([lag.act(None)[0][:, 0] for _ in range(steps)])  # (steps, n)
    repeated = out != np.arange(1, steps + 1)[:, None]
    late = repeated[MAX_STEPS + 1 :]
    # Bernoulli(p) per step: pooled fraction within 5 binomial SDs, and no row stuck either way.
    sd = np.sqrt(p * (1 - p) / late.size)
    assert abs(late.mean() - p) < 5 * sd
    assert not late.all(axis=0).any()
    assert late.any(axis=0).all()
