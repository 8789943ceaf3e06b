"""Fig. 5 (completion time after each aggregation round): the two series' error bars are apart,
the legend covers no data, and the tick labels give the shared episodes the arbiters were
really trained on (they hard-coded 30 x R, and both series sat at the same x under the legend).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from sa_arm.aggregation import AggregateConfig

CAPSIZE_PT = 4.0
"""Half-width of an error bar's cap [pt] (matplotlib ``capsize``), the figure's choice."""


def _payload(rounds: list[int], arbitration: str | None = None) -> dict[str, Any]:
    rows = [{"mode": "direct", "completion_time_mean": 5.0, "completion_time_ci95": 0.5}]
    for k, base in enumerate(("learned", "learned-linear")):
        for r in rounds:
            rows.append(
                {
                    "mode": f"{base}@{r}",
                    "completion_time_mean": 4.5 + 0.1 * k,  # nearly equal: bars would overlap
                    "completion_time_ci95": 1.0,
                }
            )
    return {"results": rows, "config": {"scenes": "open", "arbitration": arbitration}}


def _figure(monkeypatch, payload: dict[str, Any], tmp_path) -> Any:
    import sa_arm.viz.study_figures as sf

    kept: list[Any] = []
    monkeypatch.setattr(sf, "_save", lambda fig, out: kept.append(fig) or out)
    sf.rounds_figure(payload, tmp_path / "fig5.png")
    (fig,) = kept
    fig.tight_layout()
    fig.canvas.draw()
    return fig


def test_series_are_apart_and_the_legend_covers_no_data(monkeypatch, tmp_path) -> None:
    import matplotlib.pyplot as plt

    fig = _figure(monkeypatch, _payload([0, 1, 2]), tmp_path)
    try:
        ax = fig.axes[0]
        bars = [c for c in ax.containers if hasattr(c, "has_yerr") and c.has_yerr]
        assert len(bars) == 2
        points = [np.column_stack(c.lines[0].get_data()) for c in bars]
        to_px = ax.transData.transform
        cap_px = CAPSIZE_PT * fig.dpi / 72
        gap = np.abs(to_px(points[0])[:, 0] - to_px(points[1])[:, 0])
        assert (gap > 2 * cap_px).all(), gap  # caps of the two series do not touch
        legend = ax.get_legend().get_window_extent()
        ends = np.vstack([np.column_stack([p[:, 0], p[:, 1] + s]) for p in points for s in (-1, 1)])
        for xy in to_px(np.vstack([*points, ends])):
            assert not legend.contains(*xy), xy
        assert not legend.overlaps(ax.get_window_extent())
    finally:
        plt.close(fig)


def test_ticks_give_the_shared_episodes_of_the_shipped_rounds(monkeypatch, tmp_path) -> None:
    """The shipped arbiters follow the aggregation recipe: round R saw R x episodes_per_round
    shared-control episodes, round 0 none (pretrained on direct control)."""
    import matplotlib.pyplot as plt

    per_round = AggregateConfig().episodes_per_round
    fig = _figure(monkeypatch, _payload([0, 1, 2, 4]), tmp_path)
    try:
        labels = [t.get_text().replace("\n", " ") for t in fig.axes[0].get_xticklabels()]
    finally:
        plt.close(fig)
    assert labels[0] == "round 0 pretrained (direct)"
    assert labels[1:] == [f"round {r} {r * per_round} shared episodes" for r in (1, 2, 4)]


@pytest.mark.parametrize(("rounds", "arbitration"), [([9], None), ([1], "/elsewhere/arbiter.pt")])
def test_a_count_that_cannot_be_known_is_not_guessed(monkeypatch, tmp_path, rounds, arbitration):
    import matplotlib.pyplot as plt

    fig = _figure(monkeypatch, _payload(rounds, arbitration), tmp_path)
    try:
        labels = [t.get_text() for t in fig.axes[0].get_xticklabels()]
    finally:
        plt.close(fig)
    assert labels == [f"round {rounds[0]}"]
