"""Wilcoxon's signed-rank p (:mod:`sa_arm.signed_rank`) against sign flips counted by hand."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from sa_arm.signed_rank import signed_rank_p


def _by_enumeration(d: list[float]) -> float:
    """Two-sided p of W+ over all 2^n sign assignments of the mid-ranks of the non-zero |d|."""
    d = [x for x in d if x != 0]
    a = sorted(abs(x) for x in d)
    rank = {v: (a.index(v) + 1 + len(a) - a[::-1].index(v)) / 2 for v in a}  # mid-ranks
    r = [rank[abs(x)] for x in d]
    mu = sum(r) / 2
    w = sum(ri for ri, x in zip(r, d) if x > 0)
    hits = sum(
        abs(sum(ri for ri, s in zip(r, signs) if s) - mu) >= abs(w - mu) - 1e-12
        for signs in itertools.product((0, 1), repeat=len(r))
    )
    return hits / 2 ** len(r)


@pytest.mark.parametrize(
    "d",
    [
        [0.05, 0.05, 0.1, 0.1, 0.1, -0.05, 0.15, 0.2, 0.2, -0.1, 0.25, 0.05],  # ties
        [0.0, 0.0, 0.1, -0.1, 0.2, 0.3, 0.3, 0.0, -0.05, 0.4, 0.1],  # zeros and ties
        [1.0, -2.0, 3.0, 4.0, 5.0, -6.0, 7.0],  # neither
    ],
)
def test_p_is_the_share_of_sign_flips_at_least_as_extreme(d: list[float]) -> None:
    assert signed_rank_p(d) == pytest.approx(_by_enumeration(d), rel=1e-12)


def test_zeros_are_dropped_and_one_sign_gives_two_over_two_to_the_n() -> None:
    # 15 equal differences of one sign beside 15 zeros: 2 of the 2^15 assignments are as extreme
    # (scipy 1.17's default gives 5.6e-4 here, the normal approximation)
    assert signed_rank_p([0.05] * 15 + [0.0] * 15) == pytest.approx(2 / 2**15, rel=1e-12)
    assert signed_rank_p([0.0, 0.0, 0.05]) == 1.0  # one non-zero difference: either sign
    assert math.isnan(signed_rank_p([0.0, 0.0])) and math.isnan(signed_rank_p([]))


def test_large_samples_use_the_tie_corrected_normal_approximation() -> None:
    d = np.random.default_rng(0).integers(-3, 5, 600).astype(float)  # > EXACT_MAX non-zero
    nz = d[d != 0]
    n = nz.size
    _, t = np.unique(np.abs(nz), return_counts=True)
    ranks = {v: (np.sum(np.abs(nz) < v) + 1 + np.sum(np.abs(nz) <= v)) / 2 for v in set(np.abs(nz))}
    w = sum(ranks[abs(x)] for x in nz if x > 0)
    sd = math.sqrt(n * (n + 1) * (2 * n + 1) / 24 - (t**3 - t).sum() / 48)
    z = (w - n * (n + 1) / 4) / sd
    assert signed_rank_p(d) == pytest.approx(math.erfc(abs(z) / math.sqrt(2)), rel=1e-9)
