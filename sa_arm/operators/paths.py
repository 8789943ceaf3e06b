"""A person's private path: a quadratic Bezier curve that bends around obstacles.

People do not move along straight lines around obstacles; they make smooth curved paths that
keep a personal clearance (Morasso 1981; Flash & Hogan 1985 via-point movements). The path from
``p0`` to ``p2`` is ``B(s) = (1-s)^2 p0 + 2 s (1-s) c + s^2 p2``. The control point is
``c = (p0 + p2) / 2 + h n``, with ``n`` the left normal of the chord and ``h`` the bulge. In free
space ``h`` is a small personal curvature; when the chord comes closer than the clearance to an
obstacle, the smallest bulge from :data:`BULGES` (times the chord length) on either side that
clears is taken, the side preferred by the person winning ties.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from sa_arm.constants import WORKSPACE_SIZE

BULGES = np.array([0.12, 0.24, 0.36, 0.5, 0.65, 0.8, 1.0, 1.25])
"""Candidate bulges, as fractions of the chord length."""
_WS = np.array(WORKSPACE_SIZE)
_S = np.linspace(0.0, 1.0, 13)[1:-1]
_B0 = (1 - _S) ** 2
_B1 = 2 * _S * (1 - _S)
_B2 = _S**2
_ORDERED_BULGES = np.stack([BULGES, -BULGES], axis=-1).reshape(-1)
"""Candidate bulges ordered by size, the preferred side (+) first."""


def bezier(p0: np.ndarray, c: np.ndarray, p2: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Points of the quadratic Bezier curve at ``s`` [...,] in [0, 1] [m]."""
    s = s[..., None]
    return (1 - s) ** 2 * p0 + 2 * s * (1 - s) * c + s**2 * p2


def bezier_tangent(p0: np.ndarray, c: np.ndarray, p2: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Derivative dB/ds [m]."""
    s = s[..., None]
    return 2 * (1 - s) * (c - p0) + 2 * s * (p2 - c)


def bezier_planes(p0: np.ndarray, c: np.ndarray, p2: np.ndarray, s: np.ndarray) -> np.ndarray:
    """:func:`bezier` on x/y planes: points (2, N) [m] at ``s`` (N,); the same values."""
    return (1 - s) ** 2 * p0 + 2 * s * (1 - s) * c + s**2 * p2


def bezier_tangent_planes(
    p0: np.ndarray, c: np.ndarray, p2: np.ndarray, s: np.ndarray
) -> np.ndarray:
    """:func:`bezier_tangent` on x/y planes (2, N) [m]; the same values."""
    return 2 * (1 - s) * (c - p0) + 2 * s * (p2 - c)


def bezier_length(p0: np.ndarray, c: np.ndarray, p2: np.ndarray) -> np.ndarray:
    """Approximate arc length [m]: (2 (|c - p0| + |p2 - c|) + |p2 - p0|) / 3."""
    a = np.linalg.norm(c - p0, axis=-1)
    b = np.linalg.norm(p2 - c, axis=-1)
    chord = np.linalg.norm(p2 - p0, axis=-1)
    return (2 * (a + b) + chord) / 3


class ObstacleTerms(NamedTuple):
    """Obstacle slots in a form that one distance formula serves for discs and boxes.

    With ``q = |p - centre| - half`` per axis, the distance of a point to a slot is
    ``|max(q, 0)| + min(max(qx, qy), 0) - offset``: a box has ``half`` its half-extents and
    ``offset`` 0; a disc has ``half`` 0 and ``offset`` its radius (the box terms then reduce to
    ``|p - centre|``, exactly); an empty slot has ``offset = -inf`` (distance ``+inf``). The
    values are bit-identical to :func:`sa_arm.geometry.sdf_obstacles`. Every field is
    (R, K, 1), to broadcast against points (R, 1, M).

    Attributes:
        cx: Centre x [m].
        cy: Centre y [m].
        hx: Box half-width, 0 for discs and empty slots [m].
        hy: Box half-height, 0 for discs and empty slots [m].
        offset: Disc radius, 0 for boxes, ``-inf`` for empty slots [m].
    """

    cx: np.ndarray
    cy: np.ndarray
    hx: np.ndarray
    hy: np.ndarray
    offset: np.ndarray

    @staticmethod
    def of(obstacles: np.ndarray) -> ObstacleTerms:
        """Terms of obstacle encodings (R, K, 6)."""
        present = obstacles[:, :, 0:1] > 0.5
        box = present & (obstacles[:, :, 1:2] > 0.5)
        centre = np.where(present, obstacles[:, :, 2:4], 0.0)
        half = np.where(box, obstacles[:, :, 4:6], 0.0)
        offset = np.where(present, np.where(box, 0.0, obstacles[:, :, 4:5]), -np.inf)
        return ObstacleTerms(
            centre[..., 0:1], centre[..., 1:2], half[..., 0:1], half[..., 1:2], offset
        )

    def take(self, rows: np.ndarray) -> ObstacleTerms:
        """The terms of ``rows`` only."""
        return ObstacleTerms(*(a[rows] for a in self))


def obstacle_distance(x: np.ndarray, y: np.ndarray, terms: ObstacleTerms) -> np.ndarray:
    """Distance of points (coordinates x, y: (R, M)) to each obstacle slot, (R, K, M) [m].

    Negative inside; ``+inf`` for empty slots.
    """
    qx = np.subtract(x[:, None], terms.cx)
    np.abs(qx, out=qx)
    qx -= terms.hx
    qy = np.subtract(y[:, None], terms.cy)
    np.abs(qy, out=qy)
    qy -= terms.hy
    dist = np.maximum(qx, 0.0)
    dist *= dist
    out_y = np.maximum(qy, 0.0)
    out_y *= out_y
    dist += out_y
    np.sqrt(dist, out=dist)
    np.maximum(qx, qy, out=qx)
    np.minimum(qx, 0.0, out=qx)
    dist += qx
    dist -= terms.offset
    return dist


def _min_clearance(x: np.ndarray, y: np.ndarray, terms: ObstacleTerms) -> np.ndarray:
    """Smallest distance of points to obstacles and the workspace edge [m].

    Args:
        x: Point x coordinates (R, P, G): P points along each of G paths per row [m].
        y: Point y coordinates, the same shape [m].
        terms: The obstacles of the R rows.

    Returns:
        The smallest clearance along each path, (R, G) [m]; a point outside the workspace
        counts as negative clearance.
    """
    shape = x.shape
    x = x.reshape(shape[0], -1)
    y = y.reshape(shape[0], -1)
    d = obstacle_distance(x, y, terms).min(axis=1)
    np.minimum(d, np.minimum(np.minimum(x, _WS[0] - x), np.minimum(y, _WS[1] - y)), out=d)
    return d.reshape(shape).min(axis=1)


def plan_control_point(
    p0: np.ndarray,
    p2: np.ndarray,
    obstacles: np.ndarray,
    clearance: np.ndarray,
    curvature: np.ndarray,
    left_first: np.ndarray,
    terms: ObstacleTerms | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Control points of the paths ``p0 -> p2`` for R rows.

    Args:
        p0: Starts (R, 2) [m].
        p2: Ends (R, 2) [m].
        obstacles: Obstacle encodings (R, 3, 6).
        clearance: Clearance each row wants from obstacles (R,) [m]; lowered to 80 % of the
            start's and end's own clearance where those are closer.
        curvature: Free-space bulge of each row (R,), as a fraction of the chord length.
        left_first: Whether each row passes on the left when both sides are as short (R,).
        terms: ``ObstacleTerms.of(obstacles)``, if the caller has it already.

    Returns:
        Control points (R, 2) [m], and the indices of the rows for which no candidate clears
        (their control point is the candidate with the largest clearance; see
        :func:`plan_via_point`).
    """
    chord = p2 - p0
    length = np.linalg.norm(chord, axis=-1)
    normal = np.stack([-chord[:, 1], chord[:, 0]], axis=-1) / np.maximum(length, 1e-9)[:, None]
    mid = 0.5 * (p0 + p2)
    c = mid + normal * (curvature * length)[:, None]
    none = np.zeros(0, dtype=np.int64)
    if not (obstacles[:, :, 0] > 0.5).any():
        return c, none
    if terms is None:
        terms = ObstacleTerms.of(obstacles)
    # The start, the end and the free-space path, in one pass: (R, 2 + S) per coordinate.
    # (Points are built on x and y planes: the same values, without broadcasting over a
    # trailing axis of 2.)
    xy = []
    for a in range(2):
        pts = np.empty((p0.shape[0], 2 + _S.size))
        pts[:, 0] = p0[:, a]
        pts[:, 1] = p2[:, a]
        pts[:, 2:] = _B0 * p0[:, a, None] + _B1 * c[:, a, None] + _B2 * p2[:, a, None]
        xy.append(pts[:, None])
    clear = _min_clearance(xy[0], xy[1], terms)
    need = np.minimum(clearance, 0.8 * clear[:, :2].min(-1))
    need = np.maximum(need, 0.0)
    blocked = np.flatnonzero(clear[:, 2:].min(-1) < need)
    if blocked.size == 0:
        return c, none
    c = c.copy()
    # The candidates in order of |bulge|, preferred side first: (R, 2J). The smallest that
    # clears wins; where none clears, the one with the most clearance. The smallest
    # _FIRST_CANDIDATES are evaluated for every row, the rest only for rows none of those
    # clears: the same choice as evaluating all at once (clearance is per candidate).
    r = blocked
    bulge = _ORDERED_BULGES * np.where(left_first[r], 1.0, -1.0)[:, None]
    bulge *= length[r, None]
    cand = [mid[r, a, None] + normal[r, a, None] * bulge for a in range(2)]  # (R, 2J) each
    need = need[r]
    rows_terms = terms.take(r)
    clear = np.empty(bulge.shape)
    first = slice(0, _FIRST_CANDIDATES)
    clear[:, first] = _candidate_clearance(p0[r], p2[r], cand, first, rows_terms)
    ok = clear >= need[:, None]
    open_rows = np.flatnonzero(~ok[:, first].any(axis=1))
    if open_rows.size:
        rest = slice(_FIRST_CANDIDATES, None)
        sub = [a[open_rows] for a in cand]
        clear[open_rows, rest] = _candidate_clearance(
            p0[r[open_rows]], p2[r[open_rows]], sub, rest, rows_terms.take(open_rows)
        )
        ok[open_rows, rest] = clear[open_rows, rest] >= need[open_rows, None]
    else:
        clear[:, _FIRST_CANDIDATES:] = -np.inf  # never read: a first candidate clears
    best = np.where(ok.any(axis=1), np.argmax(ok, axis=1), np.argmax(clear, axis=1))
    i = np.arange(r.size)
    c[r, 0] = cand[0][i, best]
    c[r, 1] = cand[1][i, best]
    return c, r[clear[i, best] < np.minimum(MIN_SAFE_CLEARANCE, need)]


_FIRST_CANDIDATES = 6
"""Candidates of :func:`plan_control_point` evaluated for every blocked row (the rest lazily)."""


def _candidate_clearance(
    p0: np.ndarray, p2: np.ndarray, cand: list[np.ndarray], cols: slice, terms: ObstacleTerms
) -> np.ndarray:
    """Clearance (R, G) [m] of the curves ``p0 -> cand[a][:, cols] -> p2`` for R rows."""
    b0, b1, b2 = _B0[:, None], _B1[:, None], _B2[:, None]
    xy = [
        b0 * p0[:, a, None, None] + b1 * cand[a][:, None, cols] + b2 * p2[:, a, None, None]
        for a in range(2)
    ]  # (R, S, G) each
    return _min_clearance(xy[0], xy[1], terms)


MIN_SAFE_CLEARANCE = 0.006
"""Where no curve keeps the person's clearance, the clearest is taken if it keeps this [m]."""
VIA_ANGLES = np.linspace(0.0, 2 * np.pi, 12, endpoint=False)
"""Directions of the candidate via points around each obstacle [rad]."""
_SEG = np.linspace(0.0, 1.0, 10)[1:-1]


def plan_via_point(
    p0: np.ndarray, p2: np.ndarray, obstacles: np.ndarray, clearance: np.ndarray
) -> np.ndarray:
    """A via point for paths that no single curve clears (R rows).

    Candidates lie around each obstacle's bounding circle, ``1.5 x clearance`` out, at the
    angles :data:`VIA_ANGLES`, and at least ``2 x clearance`` from ``p0``. The shortest two-leg
    route ``p0 -> q -> p2`` whose first leg clears every obstacle by :data:`MIN_SAFE_CLEARANCE`
    wins, routes whose straight second leg clears by it too first (the second leg is planned
    again from ``q``); failing that, the candidate whose first leg has the most clearance.

    Returns:
        Via points (R, 2) [m].
    """
    centre = obstacles[:, :, 2:4]
    bound = np.where(
        obstacles[:, :, 1] > 0.5,
        np.hypot(obstacles[:, :, 4], obstacles[:, :, 5]),
        obstacles[:, :, 4],
    )
    radius = bound + 1.5 * clearance[:, None]
    ring = np.stack([np.cos(VIA_ANGLES), np.sin(VIA_ANGLES)], axis=-1)
    q = centre[:, :, None, :] + radius[:, :, None, None] * ring[None, None]  # (R, 3, A, 2)
    q = q.reshape(q.shape[0], -1, 2)
    present = np.repeat(obstacles[:, :, 0] > 0.5, VIA_ANGLES.size, axis=1)
    seg = _SEG[None, None, :, None]
    leg1 = p0[:, None, None, :] + (q[:, :, None, :] - p0[:, None, None, :]) * seg
    leg1 = np.concatenate([leg1, q[:, :, None, :]], axis=2)
    leg2 = q[:, :, None, :] + (p2[:, None, None, :] - q[:, :, None, :]) * seg
    terms = ObstacleTerms.of(obstacles)
    leg1 = leg1.transpose(0, 2, 1, 3)  # (R, points, candidates, 2)
    leg2 = leg2.transpose(0, 2, 1, 3)
    clear1 = np.where(present, _min_clearance(leg1[..., 0], leg1[..., 1], terms), -np.inf)
    clear2 = _min_clearance(leg2[..., 0], leg2[..., 1], terms)
    route = np.linalg.norm(q - p0[:, None], axis=-1) + np.linalg.norm(p2[:, None] - q, axis=-1)
    far = np.linalg.norm(q - p0[:, None], axis=-1) >= 2.0 * clearance[:, None]
    ok1 = (clear1 >= MIN_SAFE_CLEARANCE) & far
    both = ok1 & (clear2 >= MIN_SAFE_CLEARANCE)
    score = np.where(both, route, np.where(ok1, route + 1.0, np.inf))
    best = np.where(
        ok1.any(axis=1), np.argmin(score, axis=1), np.argmax(np.where(far, clear1, -np.inf), axis=1)
    )
    return q[np.arange(q.shape[0]), best]
