"""Planar geometry: angles, rotations, signed distances and swept-point contact.

All functions broadcast over leading dimensions and work on float64 numpy arrays. Obstacles are
given in the fixed-size encoding of :func:`sa_arm.scene.Scene.obstacle_array`: one row per slot
``[present, is_box, cx, cy, sx, sy]`` where a disc has radius ``sx`` (``sy == sx``) and an
axis-aligned box has half-extents ``(sx, sy)``; all lengths in metres.
"""

from __future__ import annotations

import numpy as np

OBSTACLE_FEATURES = 6
"""Width of one obstacle slot: present, is_box, cx, cy, sx, sy."""

_TINY = 1e-300


def wrap_angle(angle: np.ndarray | float) -> np.ndarray:
    """Wrap angles to [-pi, pi) [rad]."""
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi


def signed_angle(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Signed angle from ``u`` to ``v`` [rad], in (-pi, pi]; counter-clockwise positive.

    ``atan2(u x v, u . v)``. Zero vectors give 0 (atan2(0, 0) = 0).
    """
    u = np.asarray(u, dtype=float)
    v = np.asarray(v, dtype=float)
    cross = u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]
    dot = u[..., 0] * v[..., 0] + u[..., 1] * v[..., 1]
    return np.arctan2(cross, dot)


def rotate(v: np.ndarray, theta: np.ndarray | float) -> np.ndarray:
    """Rotate 2-D vectors ``v`` [..., 2] counter-clockwise by ``theta`` [rad]."""
    v = np.asarray(v, dtype=float)
    c = np.cos(theta)
    s = np.sin(theta)
    x = c * v[..., 0] - s * v[..., 1]
    y = s * v[..., 0] + c * v[..., 1]
    return np.stack([x, y], axis=-1)


def sdf_disc(p: np.ndarray, center: np.ndarray, radius: np.ndarray | float) -> np.ndarray:
    """Signed distance from points ``p`` [..., 2] to a disc [m]; negative inside."""
    return np.linalg.norm(np.asarray(p) - center, axis=-1) - radius


def sdf_box(p: np.ndarray, center: np.ndarray, half: np.ndarray) -> np.ndarray:
    """Signed distance from points ``p`` [..., 2] to an axis-aligned box [m]; negative inside."""
    q = np.abs(np.asarray(p) - center) - half
    outside = np.linalg.norm(np.maximum(q, 0.0), axis=-1)
    inside = np.minimum(np.max(q, axis=-1), 0.0)
    return outside + inside


def sdf_obstacles(p: np.ndarray, obstacles: np.ndarray) -> np.ndarray:
    """Signed distance from points to every obstacle slot [m].

    Args:
        p: Points [..., 2] [m].
        obstacles: Encoded obstacles [..., K, 6] (see module docstring).

    Returns:
        Distances [..., K]; ``+inf`` for empty slots.
    """
    p = np.asarray(p, dtype=float)[..., None, :]
    present = obstacles[..., 0] > 0.5
    is_box = obstacles[..., 1] > 0.5
    rel = p - obstacles[..., 2:4]
    size = obstacles[..., 4:6]
    disc = np.sqrt(rel[..., 0] ** 2 + rel[..., 1] ** 2) - size[..., 0]
    q = np.abs(rel) - size
    qx, qy = q[..., 0], q[..., 1]
    outside = np.sqrt(np.maximum(qx, 0.0) ** 2 + np.maximum(qy, 0.0) ** 2)
    box = outside + np.minimum(np.maximum(qx, qy), 0.0)
    dist = np.where(is_box, box, disc)
    return np.where(present, dist, np.inf)


def scene_sdf(p: np.ndarray, obstacles: np.ndarray) -> np.ndarray:
    """Signed distance to the nearest obstacle [m] (``+inf`` without obstacles)."""
    d = sdf_obstacles(p, obstacles)
    if d.shape[-1] == 0:
        return np.full(d.shape[:-1], np.inf)
    return d.min(axis=-1)


def sdf_gradient(p: np.ndarray, obstacles: np.ndarray, eps: float = 1e-6) -> np.ndarray:
    """Gradient of :func:`scene_sdf` by central differences [..., 2] (unit-free)."""
    p = np.asarray(p, dtype=float)
    ex = np.array([eps, 0.0])
    ey = np.array([0.0, eps])
    gx = (scene_sdf(p + ex, obstacles) - scene_sdf(p - ex, obstacles)) / (2 * eps)
    gy = (scene_sdf(p + ey, obstacles) - scene_sdf(p - ey, obstacles)) / (2 * eps)
    return np.stack([gx, gy], axis=-1)


def toi_disc(
    px: np.ndarray,
    py: np.ndarray,
    dx: np.ndarray,
    dy: np.ndarray,
    cx: np.ndarray,
    cy: np.ndarray,
    r: np.ndarray,
) -> np.ndarray:
    """First contact of segments ``p -> p + d`` with discs (flat arrays) [fraction or inf].

    Solves ``|m + t d|^2 = r^2`` with ``m = p - c`` for the smallest root in [0, 1]. A start on
    or inside the disc that moves further in (``m . d < 0``) gives 0.
    """
    mx = px - cx
    my = py - cy
    a = dx * dx + dy * dy
    b = mx * dx + my * dy
    c = mx * mx + my * my - r * r
    disc = b * b - a * c
    with np.errstate(invalid="ignore", divide="ignore"):
        t = (-b - np.sqrt(np.maximum(disc, 0.0))) / np.where(a > 0, a, 1.0)
    hit = (a > 0) & (disc >= 0) & (t <= 1.0) & ((t >= 0) | ((c <= 0) & (b < 0)))
    return np.where(hit, np.maximum(t, 0.0), np.inf)


def toi_box(
    px: np.ndarray,
    py: np.ndarray,
    dx: np.ndarray,
    dy: np.ndarray,
    cx: np.ndarray,
    cy: np.ndarray,
    hx: np.ndarray,
    hy: np.ndarray,
) -> np.ndarray:
    """First contact of segments ``p -> p + d`` with axis-aligned boxes (flat arrays).

    Slab method. A start on or inside the box that moves further in along the axis of least
    penetration gives 0.
    """
    mx = px - cx
    my = py - cy
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        sx = np.where(np.abs(dx) < _TINY, _TINY, dx)
        sy = np.where(np.abs(dy) < _TINY, _TINY, dy)
        ax = (-hx - mx) / sx
        bx = (hx - mx) / sx
        ay = (-hy - my) / sy
        by = (hy - my) / sy
    t_near = np.maximum(np.minimum(ax, bx), np.minimum(ay, by))
    t_far = np.minimum(np.maximum(ax, bx), np.maximum(ay, by))
    qx = np.abs(mx) - hx
    qy = np.abs(my) - hy
    inside = (qx <= 0) & (qy <= 0)
    moving_in = np.where(qx >= qy, mx * dx < 0, my * dy < 0)
    hit = np.where(inside, moving_in, (t_near <= t_far) & (t_near >= 0) & (t_near <= 1.0))
    return np.where(hit, np.clip(t_near, 0.0, 1.0), np.inf)


def time_of_impact(p0: np.ndarray, delta: np.ndarray, obstacles: np.ndarray) -> np.ndarray:
    """First contact of the segment ``p0 -> p0 + delta`` with each obstacle slot.

    Exact swept-point test (ray against circle; slab method against boxes), so a fast gripper
    cannot tunnel through a thin obstacle. A start point on or inside an obstacle that moves
    further in gives 0; one that moves out gives no contact.

    Args:
        p0: Segment starts [..., 2] [m].
        delta: Segment displacements [..., 2] [m].
        obstacles: Encoded obstacles [..., K, 6].

    Returns:
        Fraction ``t`` in [0, 1] of the segment at first contact, [..., K]; ``inf`` for none.
    """
    p0 = np.asarray(p0, dtype=float)[..., None, :]
    d = np.asarray(delta, dtype=float)[..., None, :]
    shape = np.broadcast_shapes(p0.shape[:-1], d.shape[:-1], obstacles.shape[:-1])
    p0 = np.broadcast_to(p0, (*shape, 2))
    d = np.broadcast_to(d, (*shape, 2))
    obs = np.broadcast_to(obstacles, (*shape, obstacles.shape[-1]))
    args = (p0[..., 0], p0[..., 1], d[..., 0], d[..., 1], obs[..., 2], obs[..., 3])
    t = np.where(
        obs[..., 1] > 0.5,
        toi_box(*args, obs[..., 4], obs[..., 5]),
        toi_disc(*args, obs[..., 4]),
    )
    return np.where(obs[..., 0] > 0.5, t, np.inf)
