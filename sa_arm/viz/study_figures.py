"""Figures of the studies: the paper's Fig. 4 and Fig. 5, and the transfer figure (PNG).

All read the JSON payloads of ``sa-arm evaluate`` (with per-episode columns) and
``sa-arm transfer``; none runs an experiment.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from sa_arm.atomic import save_figure


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig: Any, out: str | os.PathLike[str]) -> Path:
    fig.tight_layout()
    path = save_figure(fig, out, dpi=120)
    _plt().close(fig)
    return path


def _times(payload: dict[str, Any], mode: str) -> list[float]:
    ep = payload["episodes"][mode]
    return [t for t, ok in zip(ep["completion_time"], ep["success"]) if ok]


def completion_boxplots(
    panels: Sequence[tuple[str, dict[str, Any]]], modes: Sequence[str], out: str | os.PathLike[str]
) -> Path:
    """Fig. 4: completion-time box plots of ``modes``, one panel per (title, evaluate payload)."""
    plt = _plt()
    fig, axes = plt.subplots(1, len(panels), figsize=(4.2 * len(panels), 3.8), sharey=True)
    axes = [axes] if len(panels) == 1 else list(axes)
    for ax, (title, payload) in zip(axes, panels):
        present = [m for m in modes if m in payload["episodes"]]
        ax.boxplot([_times(payload, m) for m in present], showfliers=False)
        ax.set_xticks(range(1, len(present) + 1), present, rotation=20, ha="right")
        ax.set_title(title)
        ax.grid(axis="y", alpha=0.3)
    axes[0].set_ylabel("completion time [s] (successful episodes)")
    return _save(fig, out)


SERIES_OFFSET = 0.12
"""Horizontal distance [rounds] between the series of Fig. 5 at one round (error bars apart)."""
ROUND_SERIES = (("learned", "learned (geometric)"), ("learned-linear", "learned-linear"))
"""The ``learned@R`` series of Fig. 5: mode base name and legend label."""


def _round_label(r: int, episodes: set[int | None]) -> str:
    """Tick label of round ``r``; the shared-episode count only when every series agrees."""
    n = next(iter(episodes)) if len(episodes) == 1 else None
    if n is None:
        return f"round {r}"
    return f"round {r}\npretrained\n(direct)" if n == 0 else f"round {r}\n{n} shared\nepisodes"


def rounds_figure(payload: dict[str, Any], out: str | os.PathLike[str]) -> Path:
    """Fig. 5: completion time (mean, 95 % CI) of ``learned@R`` after each aggregation round.

    The series are offset by :data:`SERIES_OFFSET` so their error bars do not overlap; the
    legend sits below the axes, off the data; each round's tick gives the shared-control
    episodes its arbiters were trained on, read from their checkpoints
    (:func:`sa_arm.viz.round_episodes.shared_episodes`).
    """
    from sa_arm.viz.round_episodes import shared_episodes

    plt = _plt()
    rows = {r["mode"]: r for r in payload["results"]}
    fig, ax = plt.subplots(figsize=(6.0, 4.4))
    series = []
    for base, label in ROUND_SERIES:
        rounds = sorted(
            (int(m.split("@")[1]), m, r)
            for m, r in rows.items()
            if "@" in m and m.split("@")[0] == base
        )
        if rounds:
            series.append((label, rounds))
    episodes: dict[int, set[int | None]] = {}
    for j, (label, rounds) in enumerate(series):
        shift = (j - (len(series) - 1) / 2) * SERIES_OFFSET
        xs = [r + shift for r, _, _ in rounds]
        ys = [row["completion_time_mean"] for _, _, row in rounds]
        es = [row["completion_time_ci95"] or 0.0 for _, _, row in rounds]
        ax.errorbar(xs, ys, yerr=es, marker="o", capsize=4, label=label)
        for r, mode, _ in rounds:
            episodes.setdefault(r, set()).add(shared_episodes(payload, mode))
    ticks = sorted(episodes)
    ax.set_xticks(ticks, [_round_label(r, episodes[r]) for r in ticks], fontsize=8)
    if "direct" in rows:
        d = rows["direct"]["completion_time_mean"]
        ax.axhline(d, color="0.4", ls="--", label=f"direct control ({d:.2f} s)")
    ax.set_xlabel("aggregation round")
    ax.set_ylabel("completion time [s] (mean, 95 % CI)")
    ax.set_title("Completion time after each aggregation round")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.32), ncol=3, fontsize=8, frameon=False)
    ax.grid(alpha=0.3)
    return _save(fig, out)


def transfer_figure(payload: dict[str, Any], out: str | os.PathLike[str]) -> Path:
    """Planar against arm per mode: success and completion time without primitives."""
    plt = _plt()
    rows = payload["results"]
    modes = [r["mode"] for r in rows]
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.6))
    width = 0.38
    x = range(len(modes))
    for k, (key, label) in enumerate(
        (("success_rate", "success rate"), ("completion_time_excl_primitives_mean", "time* [s]"))
    ):
        ax = axes[k]
        for j, world in enumerate(("planar", "arm")):
            vals = [r[world][key] for r in rows]
            vals = [
                v if v is not None and not (isinstance(v, float) and math.isnan(v)) else 0
                for v in vals
            ]
            ax.bar([i + (j - 0.5) * width for i in x], vals, width, label=world)
        ax.set_xticks(list(x), modes, rotation=15, ha="right")
        ax.set_ylabel(label)
        ax.grid(axis="y", alpha=0.3)
    axes[0].set_ylim(0.0, 1.22)  # room above the bars, which reach 1.0, for the legend
    axes[0].legend(loc="upper center", ncol=2)
    axes[1].set_title("*without the grasp and place phases", fontsize=8)
    return _save(fig, out)
