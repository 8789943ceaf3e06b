"""Intent heatmap sequences over one episode, like the top row of the paper's Fig. 2.

Each panel shows the predicted 28 x 28 goal likelihood over the workspace at one step, with the
objects (the hidden target outlined), the place location (its zone's radius when given),
obstacles, the gripper's path so far, and the goal with its confidence: while reaching the
predicted object ``g*`` and the intent network's confidence; while carrying the place location
with confidence :data:`~sa_arm.viz.constants.CARRY_CONFIDENCE`, the goal the shared policy uses
then (the network's object scores do not matter in the carry). Step times are ``t * DT``
(:data:`sa_arm.constants.DT`, the worlds' decision period). Rendered with matplotlib's Agg
backend to a PNG, no display needed.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from sa_arm.atomic import save_figure
from sa_arm.constants import DT, WORKSPACE_SIZE
from sa_arm.viz.constants import CARRY_CONFIDENCE
from sa_arm.worlds.base import Phase


def episode_heatmaps(predictor: Any, s: Any, row: int = 0) -> dict[str, np.ndarray]:
    """Run a stateful predictor over episode ``row`` of sequences ``s``.

    Args:
        predictor: An :class:`sa_arm.policy.intent_predictor.IntentPredictor`.
        s: :class:`sa_arm.policy.intent_data.IntentSequences`.
        row: Which episode.

    Returns:
        ``heatmap`` (T, G, G), ``scores`` (T, 4), ``g_star`` (T,), ``confidence`` (T,).
    """
    n = int(s.lengths[row])
    predictor.reset(1)
    out: dict[str, list[np.ndarray]] = {"heatmap": [], "scores": [], "g_star": [], "confidence": []}
    for t in range(n):
        st = predictor.step(
            s.position[row, t],
            s.velocity[row, t],
            s.a_u[row, t],
            s.objects[row, t],
            s.place[row],
            s.obstacles[row],
            s.held[row, t : t + 1],
            s.sides[row],
            return_heatmap=True,
        )
        out["heatmap"].append(st.heatmap[0])
        out["scores"].append(st.scores[0])
        out["g_star"].append(st.g_star[0])
        out["confidence"].append(st.confidence[0])
    return {k: np.asarray(v) for k, v in out.items()}


def default_steps(s: Any, row: int = 0, panels: int = 6) -> list[int]:
    """Panel steps: evenly over the reach (from 10 % on), then one in the carry."""
    reach = int(s.reach_lengths[row])
    steps = [round(f * (reach - 1)) for f in np.linspace(0.1, 1.0, panels - 1)]
    carry = np.flatnonzero(s.phase[row, : s.lengths[row]] == int(Phase.CARRY))
    steps.append(int(carry[len(carry) // 2]) if carry.size else int(s.lengths[row]) - 1)
    return steps


OBJECT_NAMES = "ABCD"
"""Panel labels of objects 0 ... 3."""


def panel_title(run: dict[str, np.ndarray], s: Any, row: int, t: int) -> str:
    """Title of the panel of step ``t``: its time [s], the goal and its confidence."""
    if int(s.phase[row, t]) >= int(Phase.CARRY):
        goal = f"goal = place ({CARRY_CONFIDENCE:.2f})"
    else:
        goal = f"g* = {OBJECT_NAMES[int(run['g_star'][t])]} ({run['confidence'][t]:.2f})"
    return f"t = {DT * t:.2f} s  {goal}"


def plot_heatmap_sequence(
    predictor: Any,
    s: Any,
    path: str | os.PathLike[str],
    row: int = 0,
    steps: Sequence[int] | None = None,
    title: str | None = None,
    place_radius: float | None = None,
) -> Path:
    """Write a PNG of heatmaps at ``steps`` of episode ``row`` (default :func:`default_steps`).

    Args:
        place_radius: Radius of the place zone [m] (the scene's ``place_radius``), drawn as a
            circle; None draws the place as a cross (the sequences do not record it).
    """
    fig = heatmap_sequence_figure(predictor, s, row, steps, title, place_radius)
    import matplotlib.pyplot as plt

    out = save_figure(fig, path, dpi=110)
    plt.close(fig)
    return out


def heatmap_sequence_figure(
    predictor: Any,
    s: Any,
    row: int = 0,
    steps: Sequence[int] | None = None,
    title: str | None = None,
    place_radius: float | None = None,
) -> Any:
    """The matplotlib figure of :func:`plot_heatmap_sequence` (the caller closes it)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, Rectangle

    run = episode_heatmaps(predictor, s, row)
    steps = list(steps) if steps is not None else default_steps(s, row)
    w, h = WORKSPACE_SIZE
    fig, axes = plt.subplots(1, len(steps), figsize=(2.6 * len(steps), 2.9), squeeze=False)
    for ax, t in zip(axes[0], steps):
        heat = run["heatmap"][t]
        ax.imshow(
            heat.T,
            origin="lower",
            extent=(0, w, 0, h),
            cmap="viridis",
            vmin=0.0,
            vmax=max(float(heat.max()), 1e-6),
            interpolation="nearest",
        )
        for k in range(4):
            c, side = s.objects[row, t, k], s.sides[row, k]
            target = k == s.target[row]
            ax.add_patch(
                Rectangle(
                    c - side / 2,
                    side,
                    side,
                    fill=False,
                    lw=2.0 if target else 0.8,
                    ec="red" if target else "white",
                )
            )
            ax.text(
                c[0], c[1] + side * 0.7, OBJECT_NAMES[k], color="white", fontsize=7, ha="center"
            )
        if place_radius is not None:
            ax.add_patch(Circle(s.place[row], place_radius, fill=False, ec="lime", lw=1.2))
        else:
            ax.plot(*s.place[row], "+", color="lime", ms=8, mew=1.5)
        for o in s.obstacles[row]:
            if o[0] < 0.5:
                continue
            if o[1] > 0.5:
                ax.add_patch(Rectangle(o[2:4] - o[4:6], 2 * o[4], 2 * o[5], fc="0.6", ec="0.3"))
            else:
                ax.add_patch(Circle(o[2:4], o[4], fc="0.6", ec="0.3"))
        trail = s.position[row, : t + 1]
        ax.plot(trail[:, 0], trail[:, 1], color="cyan", lw=1.0)
        ax.plot(*trail[-1], "o", color="cyan", ms=4)
        ax.set_title(panel_title(run, s, row, t), fontsize=8)
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_xlim(0, w)
        ax.set_ylim(0, h)
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    return fig


def heatmap_figure(
    checkpoint: str,
    path: str | os.PathLike[str],
    scenes: str = "open",
    episode: int = 0,
    seed: int = 1,
) -> Path:
    """One held-out direct-control episode on the evaluation scenes, as a heatmap sequence."""
    from sa_arm.policy.intent_eval import direct_sequences
    from sa_arm.policy.intent_predictor import IntentPredictor
    from sa_arm.scene import eval_scene_set

    scene_set = eval_scene_set(scenes)
    scene = scene_set[episode % len(scene_set)]  # episode i runs scene i (sa_arm.study)
    s = direct_sequences(
        scenes, episode + 1, seed, "heldout", scenes=scene_set, backend="serial", progress=False
    )
    if not np.allclose(s.place[episode], scene.place):
        raise RuntimeError(f"heatmap figure: episode {episode} is not on scene {episode}")
    pred = IntentPredictor.from_checkpoint(checkpoint)
    title = f"{pred.name} on a held-out {scenes} episode (target outlined red)"
    return plot_heatmap_sequence(
        pred, s, path, row=episode, title=title, place_radius=float(scene.place_radius)
    )
