"""The smoothed target of the grasp and place primitives (ruckig's position mode) keeps its
configured limits, measured by finite differences of the target over a scripted episode.

The velocity mode's limits are checked in ``test_arm_controller.py`` and
``test_arm_edge_stop.py``; this covers the primitives' descents, lifts and centring moves."""

from __future__ import annotations

import numpy as np
import pytest

from sa_arm.scene import sample_scene
from sa_arm.worlds.arm.constants import (
    EE_MAX_ACCEL,
    EE_MAX_JERK,
    EE_MAX_SPEED,
    VERTICAL_ACCEL,
    VERTICAL_SPEED,
)
from sa_arm.worlds.arm.tracking import run_scripted_episode
from sa_arm.worlds.arm.world import ArmWorld
from sa_arm.worlds.base import Outcome, Phase

_PHASE, _IK_FAILED, _TARGET = 1, 2, slice(7, 10)
"""Columns of ``ArmWorld.records`` (``ArmWorld._record``)."""


@pytest.mark.parametrize("jerk", [EE_MAX_JERK, 100.0])
def test_primitive_target_within_speed_acceleration_and_jerk(jerk: float) -> None:
    world = ArmWorld(record=True, ee_max_jerk=jerk)
    outcome, rec, _ = run_scripted_episode(world, sample_scene("obstacles", 1))
    assert outcome == Outcome.SUCCESS
    rate = world.control_rate
    p = rec[:, _TARGET]
    v = np.diff(p, axis=0) * rate
    a = np.diff(v, axis=0) * rate
    j = np.diff(a, axis=0) * rate
    # a finite difference over ticks k-3 .. k, all in a primitive and none an IK restart
    phase = rec[:, _PHASE]
    in_primitive = (phase == Phase.GRASP) | (phase == Phase.PLACE)
    ok = in_primitive & (rec[:, _IK_FAILED] < 0.5)
    window = ok[3:] & ok[2:-1] & ok[1:-2] & ok[:-3]
    assert window.sum() > 1000  # the primitives of one pick and place: > 2 s of ticks
    vmax = np.array([EE_MAX_SPEED, EE_MAX_SPEED, VERTICAL_SPEED])
    amax = np.array([EE_MAX_ACCEL, EE_MAX_ACCEL, VERTICAL_ACCEL])
    tol = 1 + 1e-6
    assert np.all(np.abs(v[2:][window]) <= vmax * tol)
    assert np.all(np.abs(a[1:][window]) <= amax * tol)
    assert np.all(np.abs(j[window]) <= jerk * tol)
    # the limits are reached, so the check is not vacuous (descents at the vertical limits)
    assert np.abs(v[2:][window][:, 2]).max() == pytest.approx(VERTICAL_SPEED, rel=1e-3)
    assert np.abs(a[1:][window][:, 2]).max() == pytest.approx(VERTICAL_ACCEL, rel=1e-3)
    assert np.abs(j[window]).max() == pytest.approx(jerk, rel=1e-3)
