"""``evaluate-intent``'s metrics (:mod:`sa_arm.policy.intent_metrics`) on cases worked by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sa_arm.policy.intent_metrics import (
    expected_calibration_error,
    fraction_step,
    intent_metrics,
    mcnemar_exact,
)


def test_ece_bins_are_closed_on_the_left() -> None:
    # 0.5 and 0.55 share [0.5, 0.6): |mean(1, 0) - mean(0.5, 0.55)| = |0.5 - 0.525| = 0.025
    # (right-closed bins would split them: (|1 - 0.5| + |0 - 0.55|) / 2 = 0.525)
    assert expected_calibration_error(np.array([0.5, 0.55]), np.array([1, 0])) == pytest.approx(
        0.025
    )
    # 1.0 is in the last bin; 0.25 alone in [0.2, 0.3): (1/3) 0.25 + (2/3) |0.5 - 0.95|
    got = expected_calibration_error(np.array([0.25, 0.9, 1.0]), np.array([0, 1, 0]))
    assert got == pytest.approx(0.25 / 3 + 2 / 3 * 0.45)
    assert math.isnan(expected_calibration_error(np.array([]), np.array([])))


def test_the_step_seen_at_a_fraction_is_the_last_of_the_first_ceil_f_r() -> None:
    # R = 30: 10 % is 3 steps seen (0, 1, 2), not 4 (0.1 * 30 = 3.0000000000000004)
    assert [fraction_step(f, 30) for f in (0.1, 0.25, 0.5, 0.75, 0.9)] == [2, 7, 14, 22, 26]
    assert fraction_step(0.1, 5) == 0 and fraction_step(0.1, 1) == 0


def test_accuracy_and_last_change_of_hand_built_scores() -> None:
    # one episode, R = 10 reach steps then 2 more; window 1; target 2. Object 1 leads for steps
    # 0-3, object 2 from step 4 on: g* = 1,1,1,1,2,...; last change at t_c = 4: (4 + 1) / 10.
    scores = np.full((1, 12, 4), 0.1)
    scores[0, :4, 1] = 1.0
    scores[0, 4:, 2] = 1.0
    m = intent_metrics(scores, np.array([2]), np.array([10]), window=1)
    # steps seen: 10 % -> t 0, 25 % -> t 2 (ceil 2.5 = 3 steps), 50 % -> t 4, 75 % -> t 7
    assert m["accuracy"] == {"0.1": 0.0, "0.25": 0.0, "0.5": 1.0, "0.75": 1.0, "0.9": 1.0}
    assert m["last_change_fraction"] == pytest.approx(0.5)
    # confidence 1 / 1.3 on every reach step, right on 6 of 10: one bin, |0.6 - 1/1.3|
    assert m["ece"] == pytest.approx(abs(0.6 - 1 / 1.3))


def test_mcnemar_is_the_two_sided_binomial_test_on_the_discordant_pairs() -> None:
    first = np.array([1, 1, 1, 1, 1, 0, 1, 0], dtype=bool)
    second = np.array([0, 0, 0, 0, 1, 1, 1, 0], dtype=bool)
    r = mcnemar_exact(first, second)
    # b = 4, c = 1: 2 P[X <= 1], X ~ Bin(5, 1/2) = 2 (1 + 5) / 32 = 0.375
    assert (r["first_only"], r["second_only"]) == (4, 1)
    assert r["p_value"] == pytest.approx(0.375) and r["difference"] == pytest.approx(3 / 8)
    assert mcnemar_exact(first, first)["p_value"] == 1.0
