"""Baseline goal predictors and the reach-phase metrics, on worked cases."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sa_arm.policy.intent_baselines import bayes_scores, fit_beta, nearest_scores
from sa_arm.policy.intent_metrics import (
    correct_at_fractions,
    expected_calibration_error,
    fraction_step,
    intent_metrics,
    mcnemar_exact,
)

CROSS = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])


def test_bayes_posterior_is_exp_beta_progress() -> None:
    # From S = (0, 0) to Q = (0.1, 0): progress toward (1, 0) is 1 - 0.9 = 0.1, toward (-1, 0)
    # it is 1 - 1.1 = -0.1, toward (0, +-1) it is 1 - sqrt(1.01).
    pos = np.array([[[0.0, 0.0], [0.1, 0.0]]])
    post = bayes_scores(pos, CROSS[None], beta=10.0)
    side = 10.0 * (1.0 - math.sqrt(1.01))
    want = np.exp([1.0, side, -1.0, side])
    np.testing.assert_allclose(post[0, 1], want / want.sum())
    np.testing.assert_allclose(post[0, 0], 0.25)  # no motion yet: the uniform prior
    assert post[0, 1, 0] / post[0, 1, 2] == pytest.approx(math.exp(2.0))


def test_bayes_ignores_the_path_taken_only_its_endpoints() -> None:
    # Path cost cancels between goals: a detour to the same Q gives the same posterior.
    straight = np.array([[[0.0, 0.0], [0.05, 0.0], [0.1, 0.0]]])
    detour = np.array([[[0.0, 0.0], [0.0, 0.3], [0.1, 0.0]]])
    np.testing.assert_allclose(
        bayes_scores(straight, CROSS[None], 20.0)[0, 2],
        bayes_scores(detour, CROSS[None], 20.0)[0, 2],
    )


def test_fit_beta_prefers_rational_when_motion_is_straight() -> None:
    t = np.linspace(0.0, 0.9, 10)
    pos = np.stack([t, 0 * t], -1)[None].repeat(2, 0)
    fit = fit_beta(
        pos,
        CROSS[None].repeat(2, 0),
        np.array([0, 0]),
        np.array([10, 10]),
        betas=(1.0, 10.0, 100.0),
    )
    assert fit["beta"] == 100.0  # straight at the target: the sharper the better


def test_nearest_object_along_the_ray() -> None:
    objects = np.array([[[0.1, 0.05], [0.2, 0.01], [-0.1, 0.0], [0.1, -0.03]]])
    pos = np.zeros((1, 1, 2))
    moving = nearest_scores(pos, np.array([[[0.1, 0.0]]]), objects)
    # perpendicular distances 0.05, 0.01, (behind), 0.03 m: object 1 passes closest
    assert int(moving[0, 0].argmax()) == 1
    assert moving[0, 0, 2] < moving[0, 0, 0]  # behind is never preferred
    np.testing.assert_allclose(moving.sum(-1), 1.0)
    still = nearest_scores(pos, np.zeros((1, 1, 2)), objects)
    np.testing.assert_allclose(still, 0.25)


def test_fraction_step_and_metrics_by_hand() -> None:
    assert fraction_step(0.5, 10) == 4  # steps 0..4 seen: half of 10
    assert fraction_step(0.1, 10) == 0
    assert fraction_step(0.9, 10) == 8
    assert fraction_step(0.25, 10) == 2  # ceil(2.5) - 1
    # one episode, reach of 4 steps, target 1: g* = 0, 1, 1, 0 (k = 1)
    onehot = np.eye(4)[[0, 1, 1, 0, 1]][None] * 0.5 + 0.125
    m = intent_metrics(onehot, np.array([1]), np.array([4]), window=1)
    # f = 0.5 -> step 1 (right); 0.9 -> step 3 (wrong); last change at step 3 -> 4 / 4
    assert m["accuracy"]["0.5"] == 1.0 and m["accuracy"]["0.9"] == 0.0
    assert m["last_change_fraction"] == pytest.approx(1.0)
    # confidences all 0.625; 2 of 4 right -> ECE = |0.5 - 0.625|
    assert m["ece"] == pytest.approx(0.125)


def test_ece_bins() -> None:
    conf = np.array([0.95, 0.95, 0.35, 0.35])
    ok = np.array([1, 1, 0, 1])
    # bin 9: acc 1, conf 0.95; bin 3: acc 0.5, conf 0.35 -> 0.5 * 0.05 + 0.5 * 0.15
    assert expected_calibration_error(conf, ok) == pytest.approx(0.1)


@pytest.mark.parametrize(
    ("b", "c", "p"),
    [(5, 0, 2 / 32), (3, 1, 10 / 16), (0, 0, 1.0), (2, 2, 1.0), (0, 6, 2 / 64)],
)
def test_mcnemar_exact_by_hand(b: int, c: int, p: float) -> None:
    # b episodes only the first predictor gets right, c only the second, 7 both, 4 neither.
    first = np.array([True] * b + [False] * c + [True] * 7 + [False] * 4)
    second = np.array([False] * b + [True] * c + [True] * 7 + [False] * 4)
    r = mcnemar_exact(first, second)
    assert r["first_only"] == b and r["second_only"] == c
    assert r["difference"] == pytest.approx((b - c) / first.size)
    assert r["p_value"] == pytest.approx(p)
    if b + c:  # the exact binomial test of scipy, an independent implementation
        from scipy.stats import binomtest

        assert r["p_value"] == pytest.approx(binomtest(b, b + c, 0.5).pvalue)


def test_correct_at_fractions_per_episode_by_hand() -> None:
    """Per episode, ``[g*_{t_f} = target]`` with ``t_f = ceil(f R) - 1`` of that episode's own
    reach ``R`` and ``g*`` the argmax of the window-2 sums (ties: the first object). Episode A
    (R = 10, target 2) is read at steps 0, 2, 4, 7, 8; episode B (R = 4, target 1) at steps
    0, 0, 1, 2, 3, and its steps after the reach point at object 0. Two of the readings
    (A at 0.5, B at 0.75) come out the other way without the window."""
    # (object, score) per step; every other score is 0
    a = [(2, 0.6), (0, 1.0), (0, 1.0), (2, 1.5), (3, 0.4), (2, 1.0), (1, 1.0), (1, 1.0)]
    a += [(2, 3.0), (0, 1.0)]
    b = [(1, 1.0), (3, 2.0), (1, 0.5), (1, 3.0)] + [(0, 5.0)] * 6
    scores = np.zeros((2, 10, 4))
    for e, steps in enumerate((a, b)):
        for t, (k, c) in enumerate(steps):
            scores[e, t, k] = c
    # window sums and g*: A  t0 {2: .6} 2; t2 {0: 2} 0; t4 {2: 1.5, 3: .4} 2; t7 {1: 2} 1;
    # t8 {1: 1, 2: 3} 2.  B  t0 {1: 1} 1; t1 {1: 1, 3: 2} 3; t2 {3: 2, 1: .5} 3; t3 {1: 3.5} 1
    want = {
        "0.1": [True, True],
        "0.25": [False, True],
        "0.5": [True, False],
        "0.75": [False, False],
        "0.9": [True, True],
    }
    target, reach = np.array([2, 1]), np.array([10, 4])
    ok = correct_at_fractions(scores, target, reach, 2)
    assert {f: v.tolist() for f, v in ok.items()} == want
    acc = intent_metrics(scores, target, reach, 2)["accuracy"]
    assert acc == {"0.1": 1.0, "0.25": 0.5, "0.5": 0.5, "0.75": 0.0, "0.9": 1.0}


def test_tied_scores_are_right_one_time_in_four_not_always_for_object_0() -> None:
    """Uniform scores (a baseline before the gripper moves) carry no information: over 2,000
    episodes whose target is object 0, g* must be object 0 about a quarter of the time
    (binomial sd 1 %; plain argmax gave 100 %), and with targets spread over the objects the
    accuracy is about 25 % whatever the spread. A tie left unequal by the running sums' rounding
    (4e-16) still ties; a real lead of 1e-6 wins."""
    n = 2000
    uniform = np.full((n, 3, 4), 0.25)
    reach = np.full(n, 3)
    acc = intent_metrics(uniform, np.zeros(n, dtype=int), reach, 2)["accuracy"]
    assert all(0.21 < a < 0.29 for a in acc.values())
    spread = np.arange(n) % 4
    acc = intent_metrics(uniform, spread, reach, 2)["accuracy"]
    assert all(0.21 < a < 0.29 for a in acc.values())
    rounded = uniform.copy()
    rounded[:, :, 3] += 4e-16
    ok = correct_at_fractions(rounded, np.full(n, 3), reach, 1)["0.9"]
    assert 0.21 < ok.mean() < 0.29
    lead = uniform.copy()
    lead[:, :, 3] += 1e-6
    assert correct_at_fractions(lead, np.full(n, 3), reach, 1)["0.9"].all()
