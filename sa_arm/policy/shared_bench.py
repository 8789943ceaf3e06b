"""Benchmark of the full shared-policy step: intent + motion + arbitration + blend, batch 1."""

from __future__ import annotations

from typing import Any

import numpy as np

from sa_arm.bench import figure, timed_with_probe


def bench_shared(repeats: int = 3000) -> dict[str, dict[str, Any]]:
    """``shared.step_us`` (learned arbiter) and ``shared.handcrafted_step_us``, stateful, batch 1.

    Uses the shipped checkpoints; a missing one skips the figure (listed as skipped by bench).
    """
    from sa_arm.modes import ModeConfig, build_mode
    from sa_arm.scene import sample_scene
    from sa_arm.worlds.planar import PlanarWorldBatch

    out: dict[str, dict[str, Any]] = {}
    for name, mode in (
        ("shared.step_us", "learned"),
        ("shared.handcrafted_step_us", "geometric-handcrafted"),
    ):
        assist = build_mode(mode, ModeConfig("obstacles"))
        world = PlanarWorldBatch([sample_scene("obstacles", 3)])
        view = world.view()
        assist.reset(view)
        a_u = np.array([[0.1, 0.05]])
        step = lambda a=assist, v=view, u=a_u: a.step(v, u)  # noqa: E731
        samples, probe = timed_with_probe(step, repeats)
        out[name] = figure(samples, "us", probe, batch=1)
    return out
