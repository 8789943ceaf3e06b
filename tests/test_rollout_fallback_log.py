"""The rollouts log a fallback to direct control once per episode, not once per step.

``_safe`` (planar and arm rollouts, the live loop) logged one warning per step of a fallback:
``oracle-geometric`` with a motion policy giving NaN from step 20 wrote 77 identical lines for
one planar episode (measured).
"""

from __future__ import annotations

import json
import logging
from types import SimpleNamespace

import numpy as np

from sa_arm.rollout import _safe

A_U = np.array([[0.1, 0.0], [0.0, 0.1], [0.05, 0.05]])
"""The person's commands of 3 episodes [m/s]."""


def _out(bad_rows: list[int]) -> SimpleNamespace:
    a_s = np.full((3, 2), 0.2)
    a_s[bad_rows] = np.nan
    return SimpleNamespace(a_s=a_s, alpha=np.full(3, 0.5), fallback=np.zeros(3, dtype=bool))


def test_each_episode_is_logged_at_its_first_fallback_step(caplog) -> None:
    logged = np.zeros(3, dtype=bool)
    schedule = {0: [], 1: [1], 2: [1], 3: [0, 1], 4: [0, 1, 2], 5: [0, 1, 2]}  # step: NaN rows
    with caplog.at_level(logging.WARNING, logger="sa_arm.rollout"):
        for step, rows in schedule.items():
            out = _safe(_out(rows), A_U, logged, step)
            want = np.isin(np.arange(3), rows)
            np.testing.assert_array_equal(out.fallback, want)
            np.testing.assert_array_equal(out.alpha, np.where(want, 0.0, 0.5))
            np.testing.assert_array_equal(out.a_s[want], A_U[want])
    lines = [r.getMessage() for r in caplog.records]
    assert len(lines) == 3  # rows 1, 0 and 2 each start falling back once
    assert "at step 1 in 1 episode(s) (rows [1])" in lines[0]
    assert "at step 3 in 1 episode(s) (rows [0])" in lines[1]
    assert "at step 4 in 1 episode(s) (rows [2])" in lines[2]


def test_an_evaluation_logs_its_fallback_once(tmp_path, caplog, monkeypatch) -> None:
    import sa_arm.policy.motion as motion
    from sa_arm.cli import main

    act = motion.MotionPolicy.act
    calls = {"n": 0}

    def nan_from_step_20(self, *args, **kwargs):
        calls["n"] += 1
        a_r = act(self, *args, **kwargs)
        return np.full_like(a_r, np.nan) if calls["n"] >= 40 else a_r

    monkeypatch.setattr(motion.MotionPolicy, "act", nan_from_step_20)
    out = tmp_path / "evaluate.json"
    argv = ["evaluate", "--modes", "oracle-geometric", "--episodes", "2", "--backend", "serial"]
    with caplog.at_level(logging.WARNING, logger="sa_arm.rollout"):
        assert main([*argv, "--json", str(out)]) == 0
    (row,) = json.loads(out.read_text())["results"]
    assert row["fallback_episodes"] == 2
    lines = [r.getMessage() for r in caplog.records if r.name == "sa_arm.rollout"]
    assert len(lines) == 1 and "in 2 episode(s) (rows [0, 1])" in lines[0], lines
