"""Fig. 3: its time signals worked by hand, and the PNG of one and of two episodes."""

from __future__ import annotations

import numpy as np
import pytest

from sa_arm.data import Episode
from sa_arm.scene import sample_scene


def _episode(scores: np.ndarray, phase: np.ndarray, held: np.ndarray) -> Episode:
    scene = sample_scene("obstacles", 1)
    n = len(scores)
    t = np.arange(n) * 0.05
    pos = scene.start + np.outer(np.linspace(0, 1, n), scene.target_position - scene.start)
    v = np.tile([0.1, 0.2], (n, 1))
    return Episode(
        {
            "time": t,
            "position": pos,
            "velocity": v,
            "a_u": v,
            "a_r": v[:, ::-1],
            "a_s": v,
            "alpha": np.linspace(0, 1, n),
            "grasp": np.arange(n) == n - 1,
            "phase": phase,
            "held": held,
            "intent_scores": scores,
        },
        {"scene": scene.to_dict(), "world": "planar", "mode": "test"},
    )


def _worked_case() -> tuple[Episode, int]:
    """Four steps: two in the reach (g* = 1, then 0), one grasp step, one carry step."""
    target = sample_scene("obstacles", 1).target
    other = (target + 1) % 4
    scores = np.zeros((4, 4))
    scores[0, [target, other]] = [0.6, 0.2]  # p1 = 0.6 / 0.8 = 0.75
    scores[1, [target, other]] = [0.1, 0.3]  # g* wrong; p1 = 0.3 / 0.4 = 0.75
    scores[2, target] = 0.5
    scores[3, [target, other]] = [0.2, 0.3]  # carrying (p1 0.6): the goal is certain, 1
    ep = _episode(scores, np.array([0, 0, 1, 2]), np.array([-1, -1, target, target]))
    return ep, target


def test_signals_are_the_arbiters_confidence_and_the_timid_rule() -> None:
    from sa_arm.viz.figures import episode_signals
    from sa_arm.viz.track import track_of

    ep, _ = _worked_case()
    sig = episode_signals(track_of(ep), window=1)
    np.testing.assert_allclose(sig.confidence, [0.75, 0.75, 1.0, 1.0])
    # linear-timid: ramp(c; 0.6, 0.9) = (0.75 - 0.6) / 0.3 = 0.5 in the reach, 1 once certain
    np.testing.assert_allclose(sig.timid_alpha, [0.5, 0.5, 1.0, 1.0])
    assert sig.wrong.tolist() == [False, True, False, False]
    assert sig.grabbed.tolist() == [False, False, True, True]
    # window 2: step 1 sums (0.7, 0.5) over the two objects: g* is the target again, p1 = 0.7/1.2
    sig2 = episode_signals(track_of(ep), window=2)
    assert sig2.confidence[1] == pytest.approx(0.7 / 1.2)
    assert sig2.wrong.tolist() == [False, False, False, False]
    with pytest.raises(ValueError, match="window"):
        episode_signals(track_of(ep), window=0)


def test_plot_episode_and_episodes_write_pngs(tmp_path) -> None:
    from PIL import Image

    from sa_arm.viz.figures import plot_episode, plot_episodes

    n = 40
    ep = _episode(np.full((n, 4), 0.25), np.zeros(n, int), -np.ones(n, int))
    one = np.asarray(Image.open(plot_episode(ep, tmp_path / "fig3.png")).convert("L"))
    assert one.shape[0] > 300 and one.std() > 10
    two = plot_episodes([("round 1", ep), ("round 4", ep)], tmp_path / "fig3_pair.png")
    assert np.asarray(Image.open(two)).shape[0] > 1.8 * one.shape[0]  # one row per episode
    with pytest.raises(ValueError, match="at least one"):
        plot_episodes([], tmp_path / "none.png")
