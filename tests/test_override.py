"""The stall override (modes ``NAME+override``): timing worked by hand on a stuck gripper."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from sa_arm.constants import DT
from sa_arm.policy.base import AssistOutput
from sa_arm.policy.override import DETECT_TIME, HOLD_TIME, StallOverride
from sa_arm.worlds.base import Phase


class _FullAuthorityNowhere:
    """alpha = 1 and a robot command of zero: the linear blend's stall."""

    def reset(self, obs, targets=None):
        self.n = len(obs.position)

    def step(self, obs, a_u):
        n = len(a_u)
        z = np.zeros((n, 2))
        return AssistOutput(a_s=z, alpha=np.ones(n), a_r=z, scores=None, fallback=np.zeros(n, bool))


def _run(positions, a_u, phases=None):
    phases = phases or [Phase.REACH] * len(positions)
    mode = StallOverride(_FullAuthorityNowhere())
    mode.reset(SimpleNamespace(position=positions[0], phase=np.array([int(phases[0])])))
    return [
        mode.step(SimpleNamespace(position=p, phase=np.array([int(ph)])), a_u)
        for p, ph in zip(positions, phases)
    ]


def test_a_stuck_gripper_hands_authority_back_for_the_hold_time() -> None:
    detect, hold = round(DETECT_TIME / DT), round(HOLD_TIME / DT)
    assert (detect, hold) == (20, 40)  # 1 s and 2 s at the 20 Hz decision rate
    a_u = np.array([[0.1, 0.0]])
    steps = 100
    outs = _run([np.zeros((1, 2))] * steps, a_u)  # never moves
    active = np.array([bool(o.override[0]) for o in outs])
    # step k (1-based) has been still k steps: the 20th starts a 40-step hold; still stuck
    # when it ends, so the next hold starts at once
    assert not active[: detect - 1].any() and active[detect - 1 :].all()
    for o, on in zip(outs, active):
        if on:
            assert o.alpha[0] == 0.0 and np.array_equal(o.a_s, a_u)
        else:
            assert o.alpha[0] == 1.0 and np.array_equal(o.a_s, np.zeros((1, 2)))


def test_a_moving_or_resting_gripper_is_never_overridden() -> None:
    moving = [np.array([[0.01 * k, 0.0]]) for k in range(60)]  # 1 cm a step
    assert not any(o.override[0] for o in _run(moving, np.array([[0.1, 0.0]])))
    still = [np.zeros((1, 2))] * 60
    assert not any(o.override[0] for o in _run(still, np.array([[0.01, 0.0]])))  # resting


def test_assistance_resumes_after_the_hold_once_the_gripper_has_moved() -> None:
    detect, hold = round(DETECT_TIME / DT), round(HOLD_TIME / DT)
    # stuck until the override starts, then moved by the person at 1 cm a step
    positions = [np.zeros((1, 2))] * detect
    positions += [np.array([[0.01 * k, 0.0]]) for k in range(1, hold + 6)]
    active = [bool(o.override[0]) for o in _run(positions, np.array([[0.1, 0.0]]))]
    assert active[detect - 1 : detect - 1 + hold] == [True] * hold
    assert active[detect - 1 + hold :] == [False] * (len(positions) - detect - hold + 1)


def test_a_primitive_holding_the_gripper_is_no_stall() -> None:
    detect = round(DETECT_TIME / DT)
    # 30 steps of a grasp primitive (the world holds the gripper), then carrying, stuck
    phases = [Phase.GRASP] * 30 + [Phase.CARRY] * detect
    active = [
        bool(o.override[0])
        for o in _run([np.zeros((1, 2))] * len(phases), np.array([[0.1, 0.0]]), phases)
    ]
    assert active == [False] * (30 + detect - 1) + [True]  # counted from the primitive's end


@pytest.mark.parametrize("world", ["planar"])
def test_override_modes_run_and_report_the_override_time(world: str) -> None:
    from sa_arm.modes import check_mode
    from sa_arm.rollout import make_jobs, run_rollouts
    from sa_arm.scene import sample_scenes
    from sa_arm.study import episode_specs

    assert check_mode("learned-linear+override") == "learned-linear+override"
    specs = episode_specs(sample_scenes("open", 4, 3), 4, 0, "train")
    res = run_rollouts(
        make_jobs(world, "learned-linear+override", specs), backend="serial", progress=False
    )
    assert all(r.attrs["success"] for r in res)
    assert all(0.0 <= r.attrs["override_time"] <= r.attrs["completion_time"] for r in res)
