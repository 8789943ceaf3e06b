"""The arm's public functions refuse counts and heights that leave nothing to run or measure.

Before, ``check_kinematics(0)`` and ``(-3)`` reported errors of 0.0 over "-3 configurations" (a
vacuous pass), ``tracking_evaluation(-1)`` a result of "-1 scenes", ``reachability_check``
with ``n_per_side=0`` or no heights failed in ``min()`` of an empty list, ``bench_tick(0)`` and
``bench_shared_arm(0)`` with an IndexError, and ``ArmWorld(max_steps=1.5)`` ran 1 step
(``max_steps=nan``: "cannot convert float NaN to integer", not naming the argument)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sa_arm.arm_bench import bench_shared_arm
from sa_arm.worlds.arm import (
    ArmWorld,
    bench_decision,
    bench_tick,
    check_kinematics,
    reachability_check,
    tracking_evaluation,
)
from sa_arm.worlds.arm.checks import check_count


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda: check_kinematics(0), "n_configurations"),
        (lambda: check_kinematics(-3), "n_configurations"),
        (lambda: tracking_evaluation(0), "n_scenes"),
        (lambda: tracking_evaluation(-1), "n_scenes"),
        (lambda: reachability_check(n_per_side=1), "n_per_side"),
        (lambda: reachability_check(n_per_side=3, heights=()), "heights"),
        (lambda: reachability_check(n_per_side=3, heights=(0.1, -0.05)), "heights"),
        (lambda: reachability_check(n_per_side=3, heights=(math.nan,)), "heights"),
        (lambda: bench_tick(0), "n"),
        (lambda: bench_decision(-2), "n"),
        (lambda: bench_shared_arm(0), "n"),
        (lambda: ArmWorld(max_steps=0), "max_steps"),
        (lambda: ArmWorld(max_steps=1.5), "max_steps"),
        (lambda: ArmWorld(max_steps=math.nan), "max_steps"),
        (lambda: ArmWorld(max_steps="3"), "max_steps"),
        (lambda: ArmWorld(max_steps=True), "max_steps"),
    ],
)
def test_a_count_or_height_with_nothing_to_run_is_refused_by_name(call, name: str) -> None:
    with pytest.raises(ValueError, match=rf"^{name}: expected"):
        call()


def test_whole_numbers_of_any_type_are_taken() -> None:
    assert check_count(np.int64(3), "n") == 3
    assert check_count(4.0, "n") == 4
    assert ArmWorld(max_steps=np.int32(7)).max_steps == 7


def test_the_smallest_valid_counts_run() -> None:
    assert check_kinematics(1)["configurations"] == 1
    out = reachability_check(n_per_side=2, heights=(0.1,))
    assert out["points"] == 4 and out["reached"] == 4  # the rectangle's corners at hover height
