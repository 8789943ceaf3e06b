"""``summarize``'s completion-time figures for 0, 1 and 2 successes, worked by hand."""

from __future__ import annotations

import math
from typing import Any

import pytest

from sa_arm.evaluation import markdown_table, summarize


def _ep(ok: bool, time: float) -> dict[str, Any]:
    return {
        "outcome": "success" if ok else "timeout",
        "success": ok,
        "completion_time": time,
        "path_length": 0.5,
        "disagreement_deg_mean": 10.0,
        "alpha_mean": 0.5,
        "still_time_at_end": 0.0,
    }


def test_no_one_and_two_successes() -> None:
    none = summarize([_ep(False, 30.0)] * 2, "planar", "open", "direct")
    assert none["success_rate"] == 0.0
    assert all(
        math.isnan(none[k])
        for k in ("completion_time_mean", "completion_time_ci95", "completion_time_p90")
    )
    one = summarize([_ep(True, 4.0), _ep(False, 30.0)], "planar", "open", "direct")
    assert one["completion_time_mean"] == 4.0 and math.isnan(one["completion_time_ci95"])
    assert one["completion_time_p90"] == 4.0  # the failure's 30 s is not a completion time
    two = summarize([_ep(True, 4.0), _ep(True, 6.0), _ep(False, 30.0)], "planar", "open", "d")
    # sd sqrt(2), n 2: t_{0.975, 1} = 12.706204736174698 (tables) times sqrt(2) / sqrt(2)
    assert two["completion_time_ci95"] == pytest.approx(12.706204736174698)
    assert two["completion_time_median"] == 5.0
    assert two["completion_time_p90"] == pytest.approx(4.0 + 0.9 * 2.0)  # rank 0.9 (n - 1)
    same = summarize([_ep(True, 5.0)] * 2, "planar", "open", "direct")
    assert same["completion_time_ci95"] == 0.0
    table = markdown_table([none, one, same])
    assert "| 0.0 % | - |" in table and "| 50.0 % | 4.00 |" in table
    assert "| 100.0 % | 5.00 ± 0.00 |" in table
