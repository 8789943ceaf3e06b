"""Fig. 3 of one episode is written as a non-empty PNG."""

from __future__ import annotations

import numpy as np

from sa_arm.data import Episode
from sa_arm.scene import sample_scene


def test_plot_episode_writes_a_png(tmp_path) -> None:
    from PIL import Image

    from sa_arm.viz.figures import plot_episode

    scene = sample_scene("obstacles", 1)
    n = 40
    t = np.arange(n) * 0.05
    pos = scene.start + np.outer(np.linspace(0, 1, n), scene.target_position - scene.start)
    v = np.tile([0.1, 0.2], (n, 1))
    ep = Episode(
        {
            "time": t,
            "position": pos,
            "velocity": v,
            "a_u": v,
            "a_r": v[:, ::-1],
            "a_s": v,
            "alpha": np.linspace(0, 1, n),
            "grasp": np.arange(n) == n - 1,
            "phase": np.zeros(n, int),
            "held": -np.ones(n, int),
            "intent_scores": np.full((n, 4), 0.25),
        },
        {"scene": scene.to_dict(), "world": "planar", "mode": "test"},
    )
    path = plot_episode(ep, tmp_path / "fig3.png")
    img = np.asarray(Image.open(path).convert("L"))
    assert img.shape[0] > 300 and img.std() > 10
