"""Static figures of episodes (the paper's Fig. 3): the trajectory with the a_u / a_r / a_s
arrows coloured by alpha, and over time alpha (cyan), the grabbed state (light green), the intent
confidence (purple) and the baseline *timid* arbitration (orange, Dragan & Srinivasa 2013).

- Confidence is the one the hand-crafted arbiters read (:func:`sa_arm.policy.shared.
  window_confidence`): the normalised window score of ``g*``, ``max_i S_i / sum_i S_i`` over the
  last ``k`` steps (in [1/4, 1] with four objects), and 1 from the carry on, where the goal is
  certain (:func:`episode_signals`).
- The timid baseline is ``linear-timid``'s rule of that confidence,
  ``alpha = ramp(confidence; 0.6, 0.9)`` (:mod:`sa_arm.policy.arbiters`): the assistance it
  would give in the same states.
- A red strip at the bottom marks the reach steps where ``g*`` is not the hidden target.

matplotlib's Agg backend, PNG, from :class:`sa_arm.data.Episode` records.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sa_arm.atomic import save_figure
from sa_arm.constants import WORKSPACE_SIZE
from sa_arm.data import Episode
from sa_arm.scene import Box, Disc
from sa_arm.viz.track import Track, track_of

ARROW_EVERY = 0.5
"""Time between drawn command arrows [s]."""
ARROW_SCALE = 0.25
"""Arrow length per command speed in the trajectory panel [m / (m/s)]."""
CARRY = 2
"""The carry phase (:class:`sa_arm.worlds.base.Phase`); from it on the goal is certain."""


@dataclass(frozen=True)
class EpisodeSignals:
    """The time signals of Fig. 3 for one episode (T steps).

    Attributes:
        confidence: The hand-crafted arbiters' confidence (T,), NaN without recorded scores.
        timid_alpha: ``linear-timid``'s alpha of that confidence (T,).
        grabbed: An object is held (T,).
        wrong: A reach step whose ``g*`` is not the hidden target (T,).
    """

    confidence: np.ndarray
    timid_alpha: np.ndarray
    grabbed: np.ndarray
    wrong: np.ndarray


def episode_signals(track: Track, window: int = 1) -> EpisodeSignals:
    """Confidence, timid alpha, grabbed state and wrong-``g*`` steps of a recorded episode.

    Args:
        track: The episode (:func:`sa_arm.viz.track.track_of`).
        window: ``k`` of ``g*`` [steps], the intent network's stored window (1 for the
            shipped checkpoints).
    """
    from sa_arm.policy.arbiters import TIMID, ramp
    from sa_arm.policy.intent_readout import predict_goal

    if window < 1:
        raise ValueError(f"window: expected at least 1 step, got {window}")
    n = len(track)
    carry = np.asarray(track.phase) >= CARRY
    if track.scores is None:
        g = np.full(n, -1)
        conf = np.full(n, np.nan)
    else:
        g, conf = predict_goal(track.scores, window)
        conf = np.where(carry, 1.0, conf)
    reach = np.asarray(track.phase) == 0
    wrong = reach & (g >= 0) & (g != track.scene.target)
    return EpisodeSignals(
        confidence=conf,
        timid_alpha=np.where(np.isfinite(conf), ramp(np.nan_to_num(conf), *TIMID), np.nan),
        grabbed=np.asarray(track.held) >= 0,
        wrong=wrong,
    )


def _draw_trajectory(ax: Any, fig: Any, tr: Track, title: str) -> None:
    from matplotlib.patches import Circle, Rectangle

    s = tr.scene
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
    ax.set_title(title, fontsize=9)


def _draw_signals(ax: Any, tr: Track, window: int) -> None:
    sig = episode_signals(tr, window)
    t = tr.time
    ax.fill_between(
        t, 0, 1, where=sig.grabbed, step="mid", color="#b8e6b0", alpha=0.7, lw=0, label="grabbed"
    )
    ax.fill_between(
        t, -0.04, 0.0, where=sig.wrong, step="mid", color="tab:red", lw=0, label="g* wrong"
    )
    ax.plot(t, tr.alpha, color="tab:cyan", lw=1.6, label="alpha")
    if np.isfinite(sig.confidence).any():
        ax.plot(t, sig.confidence, color="tab:purple", lw=1.0, label="confidence")
        ax.plot(t, sig.timid_alpha, color="tab:orange", lw=1.0, label="timid (baseline)")
    ax.set_ylim(-0.05, 1.05)
    ax.set_xlabel("time [s]")
    ax.legend(loc="center right", fontsize=7)


def plot_episodes(
    episodes: Sequence[tuple[str, Episode]], out: str | os.PathLike[str], window: int = 1
) -> Path:
    """Fig. 3 for several episodes, one row each: trajectory panel (left) and alpha, grabbed
    state, confidence and the timid baseline over time (right); written to ``out`` (PNG).

    Args:
        episodes: ``(title, episode)`` pairs, e.g. the same episode spec run with the arbiter
            after round 1 and after round 4, as in the paper.
        out: PNG path.
        window: ``k`` of ``g*`` [steps] for the confidence (:func:`episode_signals`).

    Returns:
        The path written.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not episodes:
        raise ValueError("episodes: expected at least one (title, episode) pair")
    fig = plt.figure(figsize=(10, 4.2 * len(episodes)))
    for row, (title, episode) in enumerate(episodes):
        tr = track_of(episode)
        _draw_trajectory(fig.add_subplot(len(episodes), 2, 2 * row + 1), fig, tr, title)
        _draw_signals(fig.add_subplot(len(episodes), 2, 2 * row + 2), tr, window)
    fig.tight_layout()
    path = save_figure(fig, out, dpi=120)
    plt.close(fig)
    return path


def plot_episode(
    episode: Episode, out: str | os.PathLike[str], title: str | None = None, window: int = 1
) -> Path:
    """Fig. 3 for one episode (:func:`plot_episodes` with one row). Returns the path."""
    name = title or f"{episode.attrs.get('mode', '')} ({episode.attrs.get('outcome', '')})"
    return plot_episodes([(name, episode)], out, window)
