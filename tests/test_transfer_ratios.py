"""``transfer``'s ratios from hand-built episodes whose successes differ between the worlds."""

from __future__ import annotations

from typing import Any

import pytest

from sa_arm.transfer_eval import markdown, transfer_row


def _ep(i: int, ok: bool, t: float, primitives: float) -> dict[str, Any]:
    return {
        "index": i,
        "success": ok,
        "outcome": "success" if ok else "timeout",
        "completion_time": t + primitives,
        "completion_time_planar": t,
        "primitive_time": primitives,
        "path_length": 0.5,
        "disagreement_deg_mean": 1.0,
        "alpha_mean": 0.5,
        "still_time_at_end": 0.0,
    }


def test_the_time_ratio_is_over_the_episodes_both_worlds_completed() -> None:
    planar = [_ep(0, True, 4.0, 0.4), _ep(1, True, 5.0, 0.4), _ep(2, True, 6.0, 0.4)]
    planar.append(_ep(3, False, 30.0, 0.0))
    arm = [_ep(0, True, 4.4, 3.5), _ep(1, False, 30.0, 0.0), _ep(2, True, 6.6, 3.5)]
    arm.append(_ep(3, True, 5.0, 3.5))
    r = transfer_row("m", planar, arm, "open")
    # by hand: 3/4 successes in both worlds; both completed episodes 0 and 2, planar
    # (4 + 6) / 2 = 5.0 s and arm (4.4 + 6.6) / 2 = 5.5 s: ratio 1.1; each world's own
    # successes: planar 5.0 s, arm (4.4 + 6.6 + 5.0) / 3 = 5.333 s
    assert r["success_ratio"] == 1.0 and r["paired_episodes"] == 2
    assert r["completion_time_ratio"] == pytest.approx(1.1)
    assert r["completion_time_ratio_paired_mean"] == pytest.approx(1.1)
    assert r["arm"]["completion_time_excl_primitives_mean"] == pytest.approx(16.0 / 3.0)
    assert r["arm"]["primitive_time_mean"] == pytest.approx(3.5)
    table = markdown([r])
    assert "| 75.0 % | 75.0 % | 1.000 | 5.00 | 5.33 | 1.100 | 3.50 |" in table
    assert "episodes both worlds completed" in table  # why 1.100 is not 5.33 / 5.00
