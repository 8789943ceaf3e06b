"""Fig. 2 (intent heatmap sequence): panel titles say what the policy uses, and the place zone is
drawn with the scene's radius.

The carry panel was titled with the network's object guess (``g* = A (0.80)``) while the goal
in the carry is the place location with confidence 1 (README, "Confidence"); the place circle
had a fixed 0.03 m radius whatever the scene's.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from matplotlib.patches import Circle

from sa_arm.constants import INTENT_GRID
from sa_arm.viz.heatmaps import heatmap_sequence_figure
from sa_arm.worlds.base import Phase

STEP = 0.05
"""The planar world's decision period [s]: step t is at t * 0.05 s."""


class _Guess:
    """A stand-in intent predictor: always object 0 (A) with confidence 0.8."""

    def reset(self, n: int) -> None:
        pass

    def step(self, *args: object, **kwargs: object) -> SimpleNamespace:
        return SimpleNamespace(
            heatmap=np.full((1, INTENT_GRID, INTENT_GRID), 1.0 / INTENT_GRID**2),
            scores=np.array([[0.8, 0.1, 0.05, 0.05]]),
            g_star=np.array([0]),
            confidence=np.array([0.8]),
        )


def _sequences() -> SimpleNamespace:
    """One 10-step episode: 6 reach steps, 1 grasp step, 3 carry steps."""
    n = 10
    phase = np.array([Phase.REACH] * 6 + [Phase.GRASP] + [Phase.CARRY] * 3)
    objects = np.tile([[0.1, 0.1], [0.3, 0.1], [0.1, 0.3], [0.3, 0.3]], (1, n, 1, 1))
    return SimpleNamespace(
        position=np.linspace([0.2, 0.02], [0.3, 0.3], n)[None],
        velocity=np.zeros((1, n, 2)),
        a_u=np.zeros((1, n, 2)),
        objects=objects,
        place=np.array([[0.25, 0.2]]),
        obstacles=np.zeros((1, 3, 6)),
        held=np.where(phase >= Phase.GRASP, 3, -1)[None],
        sides=np.full((1, 4), 0.04),
        target=np.array([3]),
        phase=phase[None],
        lengths=np.array([n]),
        reach_lengths=np.array([6]),
    )


def test_the_carry_panel_names_the_place_with_confidence_one() -> None:
    import matplotlib.pyplot as plt

    fig = heatmap_sequence_figure(_Guess(), _sequences(), steps=[2, 8], place_radius=0.07)
    try:
        reach, carry = (ax.get_title() for ax in fig.axes[:2])
        assert reach == f"t = {2 * STEP:.2f} s  g* = A (0.80)"
        assert carry == f"t = {8 * STEP:.2f} s  goal = place (1.00)"
        for ax in fig.axes[:2]:
            (circle,) = [p for p in ax.patches if isinstance(p, Circle)]
            assert circle.get_radius() == 0.07
            np.testing.assert_allclose(circle.center, [0.25, 0.2])
    finally:
        plt.close(fig)


def test_the_figure_of_a_shipped_scene_draws_its_place_radius(monkeypatch, tmp_path) -> None:
    """heatmap_figure passes the radius of the scene the episode ran on."""
    import sa_arm.viz.heatmaps as heatmaps
    from sa_arm.policy.defaults import default_checkpoint
    from sa_arm.scene import eval_scene_set

    seen: dict[str, object] = {}

    def capture(predictor, s, path, row, title, place_radius):
        seen.update(place=s.place[row], radius=place_radius)
        return path

    monkeypatch.setattr(heatmaps, "plot_heatmap_sequence", capture)
    episode = 1
    heatmaps.heatmap_figure(
        str(default_checkpoint("intent", "open")), tmp_path / "f.png", episode=episode
    )
    scene = eval_scene_set("open")[episode]
    assert seen["radius"] == pytest.approx(scene.place_radius)
    np.testing.assert_allclose(seen["place"], scene.place)
