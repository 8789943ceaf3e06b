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

import numpy as np

from sa_arm.constants import WORKSPACE_SIZE

BULGES = np.array([0.12, 0.24, 0.36, 0.5, 0.65, 0.8, 1.0, 1.25])
"""Candidate bulges, as fractions of the chord length."""
_WS = np.array(WORKSPACE_SIZE)
_S = np.linspace(0.0, 1.0, 13)[1:-1]
_B0 = (1 - _S) ** 2
_B1 = 2 * _S * (1 - _S)
_B2 = _S**2


def bezier(p0: np.ndarray, c: np.ndarray, p2: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Points of the quadratic Bezier curve at ``s`` [...,] in [0, 1] [m]."""
    s = s[..., None]
    return (1 - s) ** 2 * p0 + 2 * s * (1 - s) * c + s**2 * p2


def bezier_tangent(p0: np.ndarray, c: np.ndarray, p2: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Derivative dB/ds [m]."""
    s = s[..., None]
    return 2 * (1 - s) * (c - p0) + 2 * s * (p2 - c)


def bezier_length(p0: np.ndarray, c: np.ndarray, p2: np.ndarray) -> np.ndarray:
    """Approximate arc length [m]: (2 (|c - p0| + |p2 - c|) + |p2 - p0|) / 3."""
    a = np.linalg.norm(c - p0, axis=-1)
    b = np.linalg.norm(p2 - c, axis=-1)
    chord = np.linalg.norm(p2 - p0, axis=-1)
    return (2 * (a + b) + chord) / 3


def _min_clearance(points: np.ndarray, obstacles: np.ndarray) -> np.ndarray:
    """Smallest distance of points [R, ..., P, 2] to obstacles [R, 3, 6] and the workspace edge.

    A point outside the workspace counts as negative clearance. Returns [R, ...] [m]. Computed
    slot by slot on flat (R, M) arrays (this runs inside the batched operator step).
    """
    shape = points.shape
    pts = points.reshape(shape[0], -1, 2)
    x, y = pts[..., 0], pts[..., 1]
    best = np.minimum(np.minimum(x, _WS[0] - x), np.minimum(y, _WS[1] - y))
    for k in range(obstacles.shape[1]):
        o = obstacles[:, k]
        present = o[:, 0] > 0.5
        if not present.any():
            continue
        dx = np.abs(x - o[:, 2:3])
        dy = np.abs(y - o[:, 3:4])
        sx, sy = o[:, 4:5], o[:, 5:6]
        disc = np.sqrt(dx * dx + dy * dy) - sx
        qx, qy = dx - sx, dy - sy
        box = np.sqrt(np.maximum(qx, 0.0) ** 2 + np.maximum(qy, 0.0) ** 2) + np.minimum(
            np.maximum(qx, qy), 0.0
        )
        d = np.where((o[:, 1] > 0.5)[:, None], box, disc)
        best = np.minimum(best, np.where(present[:, None], d, np.inf))
    return best.reshape(shape[:-1]).min(axis=-1)


def plan_control_point(
    p0: np.ndarray,
    p2: np.ndarray,
    obstacles: np.ndarray,
    clearance: np.ndarray,
    curvature: np.ndarray,
    left_first: np.ndarray,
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
    ends = np.stack([p0, p2], axis=1)
    need = np.minimum(clearance, 0.8 * _min_clearance(ends[:, :, None, :], obstacles).min(-1))
    need = np.maximum(need, 0.0)
    pts = (
        _B0[None, :, None] * p0[:, None]
        + _B1[None, :, None] * c[:, None]
        + _B2[None, :, None] * p2[:, None]
    )
    blocked = np.flatnonzero(_min_clearance(pts, obstacles) < need)
    if blocked.size == 0:
        return c, none
    c = c.copy()
    failed = []
    # Small bulges first; only rows they do not clear try the larger ones.
    for bulges in (BULGES[:3], BULGES):
        r = blocked
        sign = np.where(left_first[r], 1.0, -1.0)
        # Candidates ordered by |bulge|, preferred side first: (R, 2J).
        bulge = np.stack([bulges[None, :] * sign[:, None], -bulges[None, :] * sign[:, None]], -1)
        bulge = bulge.reshape(r.size, -1)
        cand = mid[r, None, :] + normal[r, None, :] * (bulge * length[r, None])[..., None]
        pts = (
            _B0[None, None, :, None] * p0[r, None, None]
            + _B1[None, None, :, None] * cand[:, :, None]
            + _B2[None, None, :, None] * p2[r, None, None]
        )
        clear = _min_clearance(pts, obstacles[r])  # (R, 2J)
        ok = clear >= need[r, None]
        cleared = ok.any(axis=1)
        best = np.where(cleared, np.argmax(ok, axis=1), np.argmax(clear, axis=1))
        c[r] = cand[np.arange(r.size), best]
        if bulges is BULGES:
            best_clear = clear[np.arange(r.size), best]
            failed.append(r[best_clear < np.minimum(MIN_SAFE_CLEARANCE, need[r])])
        blocked = r[~cleared]
        if blocked.size == 0:
            break
    return c, np.concatenate(failed) if failed else none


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
    angles :data:`VIA_ANGLES`. The shortest two-leg route ``p0 -> q -> p2`` whose first leg clears
    by ``clearance`` wins (the second leg is planned again from ``q``); failing that, the
    candidate whose first leg has the most clearance. Routes whose second leg is also clear
    (by half the clearance) are preferred.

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
    clear1 = np.where(present, _min_clearance(leg1, obstacles), -np.inf)
    clear2 = _min_clearance(leg2, obstacles)
    route = np.linalg.norm(q - p0[:, None], axis=-1) + np.linalg.norm(p2[:, None] - q, axis=-1)
    far = np.linalg.norm(q - p0[:, None], axis=-1) >= 2.0 * clearance[:, None]
    ok1 = (clear1 >= MIN_SAFE_CLEARANCE) & far
    both = ok1 & (clear2 >= MIN_SAFE_CLEARANCE)
    score = np.where(both, route, np.where(ok1, route + 1.0, np.inf))
    best = np.where(
        ok1.any(axis=1), np.argmin(score, axis=1), np.argmax(np.where(far, clear1, -np.inf), axis=1)
    )
    return q[np.arange(q.shape[0]), best]
