"""The live loop falls back to direct control on NaN, and its summary records it.

``run_episode`` (``sa-arm view``) fell back correctly in the shared modes (alpha = 0 from the
step a network gave NaN, logged) but its summary held only steps, outcome and wall time: a
learned arbiter giving NaN from its 20th step on left no trace in the printed result (measured,
planar and arm). In the other modes with networks (``autonomy``, ``hindsight*``, ``oracle-*``)
a motion policy giving NaN stopped the loop with "a_s: contains NaN or inf" (measured, planar
and arm), where the batch rollouts fall back.
"""

from __future__ import annotations

import numpy as np
import pytest

import sa_arm.policy.arbitration as arbitration
import sa_arm.viz.live as live
from sa_arm.modes import ModeConfig
from sa_arm.scene import sample_scene

ONSET = 20
"""The arbiter's call (1-based) from which it gives NaN; step ONSET - 1 (0-based) [steps]."""


class _Live:  # what run_episode sets on the live scene
    world = None


def _run(world: str, mode: str = "learned") -> tuple[dict, list[tuple[bool, float]]]:
    seen: list[tuple[bool, float]] = []

    def render(live_scene, view, a_u, out) -> None:
        seen.append((bool(out.fallback[0]), float(out.alpha[0])))
        if out.fallback[0]:
            np.testing.assert_array_equal(out.a_s[0], a_u)  # the person's command, as is

    info = live.run_episode(
        live.make_world(world, 300),
        sample_scene("open", 3),
        live.make_operator("participant", "H01", 0),
        mode,
        render,
        _Live(),
        realtime=False,
    )
    return info, seen


@pytest.mark.parametrize("world", ["planar", "arm"])
def test_a_network_turning_nan_mid_episode_is_in_the_summary(world: str, monkeypatch) -> None:
    step = arbitration.StatefulArbiter.step
    calls = {"n": 0}

    def nan_from_onset(self, features):
        calls["n"] += 1
        alpha = step(self, features)
        return np.full_like(alpha, np.nan) if calls["n"] >= ONSET else alpha

    monkeypatch.setattr(arbitration.StatefulArbiter, "step", nan_from_onset)
    info, seen = _run(world)
    assert info["steps"] == len(seen) > ONSET
    assert [f for f, _ in seen] == [False] * (ONSET - 1) + [True] * (len(seen) - ONSET + 1)
    assert all(a == 0.0 for _, a in seen[ONSET - 1 :])
    assert info["fallback"] is True
    assert info["fallback_from_step"] == ONSET - 1
    assert info["fallback_steps"] == len(seen) - ONSET + 1
    assert "fallback_reason" not in info


def test_a_mode_that_could_not_be_built_names_the_reason(tmp_path, monkeypatch) -> None:
    missing = tmp_path / "no_arbiter.pt"
    monkeypatch.setattr(
        live, "ModeConfig", lambda scenes: ModeConfig(scenes, {"arbitration": str(missing)})
    )
    info, seen = _run("planar")
    assert all(f and a == 0.0 for f, a in seen)
    assert info["fallback"] is True and info["fallback_from_step"] == 0
    assert info["fallback_steps"] == info["steps"]
    assert str(missing) in info["fallback_reason"]


def test_no_fallback_is_recorded_as_none() -> None:
    info, _ = _run("planar")
    assert info["fallback"] is False and info["fallback_steps"] == 0
    assert info["fallback_from_step"] is None


@pytest.mark.parametrize("mode", ["autonomy", "hindsight", "oracle-geometric"])
@pytest.mark.parametrize("world", ["planar", "arm"])
def test_a_motion_policy_turning_nan_falls_back_in_every_mode(
    mode: str, world: str, monkeypatch
) -> None:
    import sa_arm.policy.motion as motion

    act = motion.MotionPolicy.act
    calls = {"n": 0}

    def nan_from_onset(self, *args, **kwargs):
        calls["n"] += 1
        a_r = act(self, *args, **kwargs)
        return np.full_like(a_r, np.nan) if calls["n"] >= 2 * ONSET else a_r

    monkeypatch.setattr(motion.MotionPolicy, "act", nan_from_onset)
    info, seen = _run(world, mode)
    first = info["fallback_from_step"]
    assert info["fallback"] is True and 0 < first < info["steps"]
    assert [f for f, _ in seen] == [False] * first + [True] * (len(seen) - first)
    assert all(a == 0.0 for _, a in seen[first:])
