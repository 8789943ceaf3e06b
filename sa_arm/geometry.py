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
    present = obstacles[..., 0] > 0.5
    is_box = obstacles[..., 1] > 0.5
    m = p0 - obstacles[..., 2:4]
    size = obstacles[..., 4:6]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        # Disc: |m + t d|^2 = r^2.
        a = d[..., 0] ** 2 + d[..., 1] ** 2
        b = m[..., 0] * d[..., 0] + m[..., 1] * d[..., 1]
        c = m[..., 0] ** 2 + m[..., 1] ** 2 - size[..., 0] ** 2
        disc_ = b * b - a * c
        t_disc = (-b - np.sqrt(np.maximum(disc_, 0.0))) / np.where(a > 0, a, 1.0)
        hit_disc = (a > 0) & (disc_ >= 0) & (t_disc <= 1.0) & ((t_disc >= 0) | ((c <= 0) & (b < 0)))
        t_disc = np.where(hit_disc, np.maximum(t_disc, 0.0), np.inf)
        # Box: slab intersection.
        d_safe = np.where(np.abs(d) < _TINY, _TINY, d)
        t1 = (-size - m) / d_safe
        t2 = (size - m) / d_safe
        t_near = np.minimum(t1, t2).max(axis=-1)
        t_far = np.maximum(t1, t2).min(axis=-1)
        inside = np.all(np.abs(m) <= size, axis=-1)
        # Inside (or on the surface): blocked only when moving further in.
        q = np.abs(m) - size
        axis_out = np.argmax(q, axis=-1)
        mo = np.take_along_axis(m, axis_out[..., None], axis=-1)[..., 0]
        do = np.take_along_axis(d, axis_out[..., None], axis=-1)[..., 0]
        moving_in = mo * do < 0
        hit_box = np.where(
            inside, moving_in, (t_near <= t_far) & (t_far >= 0) & (t_near <= 1.0) & (t_near >= 0)
        )
        t_box = np.where(hit_box, np.clip(t_near, 0.0, 1.0), np.inf)
    t = np.where(is_box, t_box, t_disc)
    return np.where(present, t, np.inf)
