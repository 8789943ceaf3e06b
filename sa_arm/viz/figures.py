"""Static figures of one episode (the paper's Fig. 3): the trajectory with the a_u / a_r / a_s
arrows coloured by alpha, and alpha, intent confidence and the grasp button over time.

matplotlib's Agg backend, PNG, from an :class:`sa_arm.data.Episode`.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from sa_arm.atomic import save_figure
from sa_arm.constants import WORKSPACE_SIZE
from sa_arm.data import Episode
from sa_arm.scene import Box, Disc
from sa_arm.viz.track import track_of

ARROW_EVERY = 0.5
"""Time between drawn command arrows [s]."""
ARROW_SCALE = 0.25
"""Arrow length per command speed in the trajectory panel [m / (m/s)]."""


def plot_episode(episode: Episode, out: str | os.PathLike[str], title: str | None = None) -> Path:
    """Fig. 3 for ``episode``: trajectory panel (left) and alpha / confidence / grasp over
    time (right); written to ``out`` (PNG). Returns the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, Rectangle

    tr = track_of(episode)
    s = tr.scene
    fig = plt.figure(figsize=(10, 4.2))
    ax = fig.add_subplot(1, 2, 1)
    for obs in s.obstacles:
        if isinstance(obs, Disc):
            ax.add_patch(Circle(obs.center, obs.radius, color="0.35"))
        elif isinstance(obs, Box):
            hx, hy = obs.half_extents
            ax.add_patch(
                Rectangle((obs.center[0] - hx, obs.center[1] - hy), 2 * hx, 2 * hy, color="0.35")
            )
    for i, (p, side) in enumerate(zip(s.objects, s.object_sides)):
        ax.add_patch(
            Rectangle(
                p - side / 2,
                side,
                side,
                fill=False,
                ec="tab:red" if i == s.target else "0.4",
                lw=1.5,
            )
        )
    # matplotlib's stubs want a tuple centre; a (2,) array works the same.
    ax.add_patch(Circle(s.place, s.place_radius, color="tab:green", alpha=0.4))  # type: ignore[arg-type]
    pos = tr.position
    sc = ax.scatter(
        pos[:, 0],
        pos[:, 1],
        c=np.clip(tr.alpha, 0, 1),
        cmap="coolwarm",
        vmin=0,
        vmax=1,
        s=6,
        zorder=3,
    )
    fig.colorbar(sc, ax=ax, label="alpha")
    step = max(1, round(ARROW_EVERY / max(float(np.median(np.diff(tr.time))), 1e-9)))
    for name, color in (("a_u", "tab:blue"), ("a_r", "tab:orange"), ("a_s", "tab:green")):
        v = np.nan_to_num(getattr(tr, name)[::step]) * ARROW_SCALE
        ax.quiver(
            pos[::step, 0],
            pos[::step, 1],
            v[:, 0],
            v[:, 1],
            color=color,
            angles="xy",
            scale_units="xy",
            scale=1,
            width=0.004,
            label=name,
            zorder=4,
        )
    ax.set_xlim(0, WORKSPACE_SIZE[0])
    ax.set_ylim(0, WORKSPACE_SIZE[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(loc="upper right", fontsize=7)
    ax.set_title(title or f"{episode.attrs.get('mode', '')} ({episode.attrs.get('outcome', '')})")
    ax2 = fig.add_subplot(1, 2, 2)
    ax2.plot(tr.time, tr.alpha, color="tab:purple", label="alpha")
    if tr.scores is not None:
        ax2.plot(tr.time, np.max(tr.scores, axis=1), color="tab:olive", label="confidence")
    ax2.fill_between(
        tr.time, 0, tr.grasp.astype(float), step="mid", color="0.6", alpha=0.5, label="grasp"
    )
    ax2.set_ylim(-0.02, 1.05)
    ax2.set_xlabel("time [s]")
    ax2.legend(loc="upper right", fontsize=7)
    fig.tight_layout()
    path = save_figure(fig, out, dpi=120)
    plt.close(fig)
    return path
