"""The live view runs an episode, renders frames off the loop, and leaves no process behind."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from sa_arm.viz.live import ViewConfig, view


def _children() -> set[int]:
    me = str(os.getpid())
    out = set()
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().split(")")[-1].split()
        except OSError:
            continue
        if fields[1] == me and fields[0] != "Z":
            out.add(int(stat.parent.name))
    return out


def test_live_planar_view_renders_and_cleans_up() -> None:
    before = _children()
    info = view(ViewConfig(world="planar", scenes="obstacles", realtime=True, hold=0, max_steps=40))
    assert info["steps"] == 40 and info["outcome"] == "timeout"
    assert info["frames"] >= 10  # ~2 s of episode at up to 30 Hz
    assert info["url"].startswith("http://127.0.0.1:")
    assert _children() == before


def test_the_live_view_takes_a_plugged_in_operator(monkeypatch) -> None:
    """``--operator module:factory`` means the same as for evaluate: the user's model runs."""
    monkeypatch.syspath_prepend(str(Path(__file__).parent))
    from sa_arm.errors import InvalidCommandError, OperatorError
    from sa_arm.viz.live import make_operator

    assert type(make_operator("_bad_operator:factory", "H01", 3)).__name__ == "NaNOperator"
    with pytest.raises(OperatorError, match="lacks reset"):
        make_operator("_bad_operator:no_reset", "H01", 3)
    with pytest.raises(InvalidCommandError, match="NaN"):
        view(ViewConfig(operator="_bad_operator:factory", realtime=False, hold=0, max_steps=5))


def test_the_live_loop_gives_the_assistance_a_command_capped_at_max_speed() -> None:
    """As in batch rollouts: an operator commanding up to ~1.6 m/s (``test_operators``'s
    ``Proportional``) reaches the blend and the renderer at most MAX_SPEED fast."""
    import sys

    import numpy as np

    from sa_arm.constants import MAX_SPEED
    from sa_arm.scene import sample_scene
    from sa_arm.viz.live import run_episode
    from sa_arm.worlds.planar import PlanarWorld

    sys.path.insert(0, str(Path(__file__).parent))
    from test_operators import Proportional

    seen: list[float] = []

    class Live:  # what run_episode sets on the live scene
        world = None

    def render(live, view, a_u, out) -> None:
        seen.append(float(np.linalg.norm(a_u)))
        seen.append(float(np.linalg.norm(out.a_s[0])))

    info = run_episode(
        PlanarWorld(),
        sample_scene("open", 3),
        Proportional(0),
        "linear-aggressive",
        render,
        Live(),
        realtime=False,
    )
    assert info["outcome"] == "success"
    assert seen and max(seen) <= MAX_SPEED + 1e-12


def test_the_live_view_draws_the_intent_heatmap_of_an_intent_mode() -> None:
    """A mode that reads the intent network hands its (1, 28, 28) heatmap to the renderer, and
    the live scene turns it into the workspace texture; direct control has none to draw."""
    import numpy as np

    from sa_arm.constants import INTENT_GRID
    from sa_arm.scene import sample_scene
    from sa_arm.viz.live import LiveScene, make_operator, run_episode
    from sa_arm.worlds.planar import PlanarWorld

    scene = sample_scene("open", 3)
    world = PlanarWorld(12)
    live = LiveScene(world, scene, False, False)
    heatmaps: dict[str, list] = {}
    for mode in ("geometric-handcrafted", "direct"):
        seen: list = []
        heatmaps[mode] = seen

        def render(live, view, a_u, out, seen=seen) -> None:
            seen.append((getattr(out, "heatmap", None), live.extras(out)))

        operator = make_operator("participant", "H01", 0)
        run_episode(world, scene, operator, mode, render, live, False)
    heat, frame = heatmaps["geometric-handcrafted"][-1]
    assert heat is not None and np.asarray(heat).shape == (1, INTENT_GRID, INTENT_GRID)
    assert np.isfinite(np.asarray(heat)).all()
    assert any(kind == "object" and "heatmap" in path for kind, path, _ in frame.commands)
    assert all(h is None for h, _ in heatmaps["direct"])


def test_the_heatmap_texture_lies_above_both_place_markers() -> None:
    """Coplanar faces z-fight: the texture must lie strictly above the planar place disc's top
    and the arm's place marker (both stand on the workspace plane)."""
    from sa_arm.viz.constants import OVERLAY_LIFT, PLACE_DISC_HEIGHT
    from sa_arm.viz.overlay import Overlay
    from sa_arm.worlds.arm.constants import PLACE_MARKER_HEIGHT

    z = Overlay.heatmap_pose()[2, 3]
    assert z == OVERLAY_LIFT
    assert z > PLACE_DISC_HEIGHT + 1e-3 and z > PLACE_MARKER_HEIGHT + 1e-3
