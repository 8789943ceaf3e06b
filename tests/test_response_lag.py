"""tools/response_lag.py against the closed forms of the two worlds' responses to a command step."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import pytest

from sa_arm.constants import DT, MAX_ACCEL, VELOCITY_TIME_CONSTANT


def _tool():
    path = Path(__file__).resolve().parents[1] / "tools" / "response_lag.py"
    spec = importlib.util.spec_from_file_location("response_lag", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_planar_lag_is_the_first_order_response_of_a_step_within_the_acceleration_limit():
    from sa_arm.worlds.planar import PlanarWorld

    g = 1.0 - math.exp(-DT / VELOCITY_TIME_CONSTANT)
    # v' = v + g (v_cmd - v) per step, the step's displacement v' DT: the deficit sums to
    # dv DT (1 - g) / g (0.05 m/s: the first step's change 0.023 m/s is within MAX_ACCEL DT)
    assert _tool().lag(PlanarWorld(), 0.0, 0.05) == pytest.approx(DT * (1 - g) / g, abs=1e-4)


@pytest.mark.parametrize("jerk", [30.0, 200.0])
def test_arm_lag_is_half_of_ruckigs_time_optimal_ramp(jerk: float):
    """From rest to 0.2 m/s: ``(dv / a + a / j) / 2`` when ``a`` is reached (``j >= a^2 / dv``),
    ``sqrt(dv / j)`` when it is not; plus at most a few ms of tracking and sampling."""
    from sa_arm.worlds.arm.world import ArmWorld

    dv = 0.2
    ramp = (
        dv / MAX_ACCEL + MAX_ACCEL / jerk if jerk >= MAX_ACCEL**2 / dv else 2 * math.sqrt(dv / jerk)
    )
    measured = _tool().lag(ArmWorld(ee_max_jerk=jerk), 0.0, dv)
    assert ramp / 2 <= measured <= ramp / 2 + 0.003
