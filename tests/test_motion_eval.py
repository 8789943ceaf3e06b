"""Closed-loop evaluation against policies whose outcome is known without the code."""

from __future__ import annotations

import numpy as np

from sa_arm.policy.motion_eval import evaluate_motion


class _Still:
    def act(self, position, velocity, goal, obstacles):
        return np.zeros_like(np.asarray(position, dtype=float))


class _Pursuit:
    """Proportional pursuit of the goal: in free space it always arrives, at rest."""

    def act(self, position, velocity, goal, obstacles):
        d = np.asarray(goal) - np.asarray(position)
        return 2.0 * d


def test_standing_still_never_succeeds():
    out = evaluate_motion(_Still(), "open", episodes=6, seed=0)
    assert out["success_rate"] == 0.0
    assert out["penetrations"] == 0


def test_pursuit_in_free_space_always_succeeds_without_contact():
    out = evaluate_motion(_Pursuit(), "open", episodes=6, seed=0)
    assert out["success_rate"] == 1.0
    assert out["contact_rate"] == 0.0
    assert np.isfinite(out["path_ratio_mean"])


def test_no_episodes_is_refused_naming_it():
    """episodes=0 or -2 died in numpy's 'need at least one array to stack' (measured)."""
    import pytest

    for bad in (0, -2, True):
        with pytest.raises(ValueError, match=rf"episodes: expected a whole number >= 1, got {bad}"):
            evaluate_motion(_Still(), "open", episodes=bad)
