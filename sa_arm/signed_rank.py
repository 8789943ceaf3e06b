"""Wilcoxon's signed-rank test of paired differences, exact and independent of scipy's version.

Choices (those of :func:`signed_rank_p`, the ``wilcoxon_p`` of every paired table):

- **zeros**: zero differences are dropped before ranking (Wilcoxon's own rule, scipy's
  ``zero_method="wilcox"``); the test is on the ``n`` non-zero differences. The number of pairs
  reported beside it still counts the zeros.
- **ties**: equal absolute differences share their mid-rank.
- **alternative**: two-sided.
- **null distribution**: exact, conditional on the ranks observed: each of the ``2^n`` sign
  assignments of the ranks is equally likely, and ``p = P(|W+ - E W+| >= |w+ - E W+|)``,
  counted on the doubled ranks (whole numbers, as mid-ranks are halves), so it needs no
  approximation with zeros or ties. Above :data:`EXACT_MAX` non-zero differences the normal
  approximation with the tie correction (no continuity correction) is used.

``scipy.stats.wilcoxon``'s default (``method="auto"``) depends on the data (as read in scipy
1.17; it is not pinned here): exact without zeros or ties, a permutation test for ``n <= 13``
with them, the normal approximation otherwise (e.g. 5.6e-4 where the exact p is 6.1e-5 for 15
pairs of the same sign beside 15 zeros).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy import stats

EXACT_MAX = 500
"""Largest number of non-zero differences tested with the exact null distribution (its cost
grows as ``n^3``: ~0.35 s at 500)."""


def signed_rank_p(differences: Sequence[float] | np.ndarray) -> float:
    """Two-sided p-value of Wilcoxon's signed-rank test of ``differences`` (see the module
    docstring); NaN when no difference is non-zero. Round the differences first if equal ones
    may differ in their last bits."""
    d = np.asarray(differences, dtype=float)
    d = d[d != 0]
    n = d.size
    if n == 0:
        return math.nan
    doubled = np.rint(2.0 * stats.rankdata(np.abs(d))).astype(np.int64)
    total = int(doubled.sum())
    w2 = int(doubled[d > 0].sum())  # 2 W+
    if n > EXACT_MAX:
        return _normal_p(d, w2 / 2.0)
    dist = np.zeros(total + 1)
    dist[0] = 1.0
    top = 0
    for r in doubled:  # distribution of 2 W+ over the sign assignments, one rank at a time
        r = int(r)
        shifted = dist[: top + 1].copy()
        dist[: top + 1] *= 0.5
        dist[r : r + top + 1] += 0.5 * shifted
        top += r
    k = np.arange(total + 1)
    extreme = np.abs(2 * k - total) >= abs(2 * w2 - total)
    return float(min(1.0, dist[extreme].sum()))


def _normal_p(d: np.ndarray, w_plus: float) -> float:
    """Normal approximation of the two-sided p of ``W+ = w_plus`` (tie-corrected variance)."""
    n = d.size
    _, counts = np.unique(np.abs(d), return_counts=True)
    var = n * (n + 1) * (2 * n + 1) / 24.0 - float(np.sum(counts**3 - counts)) / 48.0
    if var <= 0:
        return math.nan
    z = (w_plus - n * (n + 1) / 4.0) / math.sqrt(var)
    return float(2.0 * stats.norm.sf(abs(z)))
