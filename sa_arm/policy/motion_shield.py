"""Clearance shield of the motion policy: never command a speed into an obstacle that cannot be
braked before contact.

An MLP imitating an optimizer that detours left or right of an obstacle averages the two near the
decision boundary, i.e. heads straight at it. The shield removes, per obstacle, the part of the
command's inward normal component that the planar world could not brake before the surface:
with distance ``d`` [m] and outward normal ``n``, the inward speed allowed next step is
``s = sqrt(2 A max(d - D_MIN, 0))``; through the world's first-order response
``v' = v + k (u - v)`` that bounds the command's inward component by
``min(s, v_in + (s - v_in) / k)``. The tangential component is kept, so the gripper slides
around the obstacle and leaves the ambiguous region. Obstacles farther than :data:`D_ACTIVE` are
untouched. numpy and torch twins (the torch one is differentiable almost everywhere).
"""

from __future__ import annotations

import math

import numpy as np
import torch

from sa_arm.expert.problem import RESPONSE_GAIN
from sa_arm.geometry import OBSTACLE_FEATURES

BRAKE = 1.0
"""Deceleration the shield plans with [m/s^2] (half the world's limit: margin for the lag)."""
D_MIN = 0.008
"""Distance to a surface at which the allowed inward speed reaches zero [m]."""
D_ACTIVE = 0.06
"""The shield ignores obstacles farther than this [m]."""


def _sdf_grad_np(p: np.ndarray, obstacles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    rel = p[..., None, :] - obstacles[..., 2:4]
    size = obstacles[..., 4:6]
    is_box = obstacles[..., 1] > 0.5
    rn = np.sqrt(np.sum(rel * rel, axis=-1))
    d_disc = rn - size[..., 0]
    g_disc = rel / np.maximum(rn, 1e-9)[..., None]
    q = np.abs(rel) - size
    sgn = np.where(rel >= 0, 1.0, -1.0)
    qp = np.maximum(q, 0.0)
    qn = np.sqrt(np.sum(qp * qp, axis=-1))
    d_box = qn + np.minimum(np.max(q, axis=-1), 0.0)
    x_major = q[..., 0] >= q[..., 1]
    g_in = sgn * np.stack([x_major, ~x_major], axis=-1)
    g_box = np.where((qn > 0)[..., None], sgn * qp / np.maximum(qn, 1e-9)[..., None], g_in)
    d = np.where(is_box, d_box, d_disc)
    g = np.where(is_box[..., None], g_box, g_disc)
    return np.where(obstacles[..., 0] > 0.5, d, np.inf), g


def _shield_one(p: np.ndarray, v: np.ndarray, u: np.ndarray, obstacles: np.ndarray) -> np.ndarray:
    """:func:`shield_np` for one state (plain floats: a few microseconds)."""
    px, py = float(p[0]), float(p[1])
    vx, vy = float(v[0]), float(v[1])
    ux, uy = float(u[0]), float(u[1])
    for row in obstacles.tolist():
        present, is_box, cx, cy, sx, sy = row
        if present <= 0.5:
            continue
        rx, ry = px - cx, py - cy
        bound = math.hypot(sx, sy) if is_box > 0.5 else sx
        if math.hypot(rx, ry) - bound >= D_ACTIVE:
            continue
        if is_box > 0.5:
            qx, qy = abs(rx) - sx, abs(ry) - sy
            gx, gy = math.copysign(1.0, rx), math.copysign(1.0, ry)
            if qx > 0 or qy > 0:
                ox, oy = max(qx, 0.0), max(qy, 0.0)
                d = math.hypot(ox, oy)
                nx, ny = gx * ox / d, gy * oy / d
            else:
                d = max(qx, qy)
                nx, ny = (gx, 0.0) if qx >= qy else (0.0, gy)
        else:
            r = max(math.hypot(rx, ry), 1e-9)
            d = r - sx
            nx, ny = rx / r, ry / r
        if d >= D_ACTIVE:
            continue
        s = math.sqrt(2.0 * BRAKE * max(d - D_MIN, 0.0))
        v_in = -(vx * nx + vy * ny)
        c_max = min(s, v_in + (s - v_in) / RESPONSE_GAIN)
        excess = -(ux * nx + uy * ny) - c_max
        if excess > 0:
            ux += excess * nx
            uy += excess * ny
    return np.array([ux, uy])


def shield_np(p: np.ndarray, v: np.ndarray, u: np.ndarray, obstacles: np.ndarray) -> np.ndarray:
    """Shielded commands [..., 2] [m/s] (see module docstring); inputs broadcast together."""
    if p.shape == (2,) and v.shape == (2,) and u.shape == (2,) and obstacles.ndim == 2:
        return _shield_one(p, v, u, obstacles)
    d, n = _sdf_grad_np(p, obstacles)
    if not np.any(d < D_ACTIVE):
        return u
    u = np.array(u, dtype=float, copy=True)
    for k in range(obstacles.shape[-2]):
        nk = n[..., k, :]
        dk = d[..., k]
        s = np.sqrt(2.0 * BRAKE * np.maximum(np.minimum(dk, D_ACTIVE) - D_MIN, 0.0))
        v_in = -np.sum(v * nk, axis=-1)
        c_max = np.minimum(s, v_in + (s - v_in) / RESPONSE_GAIN)
        excess = -np.sum(u * nk, axis=-1) - c_max
        fix = np.where((dk < D_ACTIVE) & (excess > 0), excess, 0.0)
        u = u + fix[..., None] * nk
    return u


NEAR_SLACK = 1e-5
"""Relative widening of the reach tested by :func:`near_planes` [-]: covers the float32
rounding of the distances (~1e-7 relative), so the preselection never drops a pair the shield
would change; extra pairs cost time only (the shield is the identity on them)."""


def _sdf_grad_torch(
    rel: torch.Tensor, obstacles: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """Signed distance (...) [m] and outward normal (..., 2) from gripper-minus-centre vectors
    ``rel`` (..., 2) [m] to obstacles (..., 6) (present or not)."""
    size = obstacles[..., 4:6]
    is_box = obstacles[..., 1:2] > 0.5
    rn = rel.norm(dim=-1).clamp_min(1e-9)
    d_disc = rn - size[..., 0]
    g_disc = rel / rn[..., None]
    q = rel.abs() - size
    sgn = torch.where(rel >= 0, 1.0, -1.0)
    qp = q.clamp_min(0.0)
    qn = qp.norm(dim=-1)
    d_box = qn + torch.amax(q, dim=-1).clamp_max(0.0)
    x_major = (q[..., 0] >= q[..., 1]).to(rel.dtype)
    g_in = sgn * torch.stack([x_major, 1.0 - x_major], dim=-1)
    g_box = torch.where((qn > 0)[..., None], sgn * qp / qn.clamp_min(1e-9)[..., None], g_in)
    d = torch.where(is_box[..., 0], d_box, d_disc)
    n = torch.where(is_box, g_box, g_disc)
    return d, n


def _inward_limit(v: torch.Tensor, n: torch.Tensor, d: torch.Tensor) -> torch.Tensor:
    """Largest inward command component (...) [m/s] the world can brake before the surface,
    for velocities (..., 2) [m/s], outward normals (..., 2) and distances (...) [m]."""
    s = torch.sqrt(2.0 * BRAKE * (d.clamp_max(D_ACTIVE) - D_MIN).clamp_min(0.0) + 1e-12)
    v_in = -(v * n).sum(-1)
    return torch.minimum(s, v_in + (s - v_in) / RESPONSE_GAIN)


def _brake(
    u: torch.Tensor, n: torch.Tensor, c_max: torch.Tensor, active: torch.Tensor
) -> torch.Tensor:
    """Commands (..., 2) [m/s] with the inward excess over ``c_max`` removed where ``active``."""
    excess = -(u * n).sum(-1) - c_max
    active = active & (excess > 0)
    return u + torch.where(active, excess, torch.zeros_like(excess))[..., None] * n


def shield_torch(
    p: torch.Tensor, v: torch.Tensor, u: torch.Tensor, obstacles: torch.Tensor
) -> torch.Tensor:
    """Torch twin of :func:`shield_np`."""
    d, n = _sdf_grad_torch(p[..., None, :] - obstacles[..., 2:4], obstacles)
    present = obstacles[..., 0] > 0.5
    for k in range(obstacles.shape[-2]):
        nk = n[..., k, :]
        dk = d[..., k]
        c_max = _inward_limit(v, nk, dk)
        u = _brake(u, nk, c_max, present[..., k] & (dk < D_ACTIVE))
    return u


def near_planes(p: torch.Tensor, obstacles: torch.Tensor) -> torch.Tensor:
    """Mask (K, B) of the present obstacles whose surface may be within :data:`D_ACTIVE` of the
    gripper, in the planar layout: positions (2, B) [m], obstacles (6, K, B) (one contiguous
    row over the batch per feature and slot).

    A conservative bound: the centre distance is compared with the disc radius or the box
    half-diagonal plus :data:`D_ACTIVE`, widened by :data:`NEAR_SLACK`, in squares. Every
    (obstacle, row) pair on which :func:`shield_torch` acts is in the mask.
    """
    return torch.from_numpy(_near_np(p.numpy(), obstacles.numpy()))


def _near_np(p: np.ndarray, o: np.ndarray) -> np.ndarray:
    """:func:`near_planes` on numpy arrays (numpy's per-call cost is a third of torch's)."""
    rx = o[2] - p[0]
    ry = o[3] - p[1]
    sx, sy = o[4], o[5]
    # Disc radius or box half-diagonal, squared.
    bound2 = sy * sy
    bound2 *= o[1] > 0.5
    bound2 += sx * sx
    reach = np.sqrt(bound2, out=bound2)
    reach += D_ACTIVE
    reach *= 1.0 + NEAR_SLACK
    reach *= reach
    rx *= rx
    ry *= ry
    rx += ry
    near = rx < reach
    near &= o[0] > 0.5
    return near


def _sdf_grad_xy(
    rx: np.ndarray, ry: np.ndarray, o: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`_sdf_grad_torch` on x / y planes (numpy): gripper-minus-centre (P,) [m] and
    obstacle rows (6, P); returns distance (P,) [m] and outward normal components (P,), (P,)."""
    sx, sy = o[4], o[5]
    is_box = o[1] > 0.5
    rn = np.sqrt(rx * rx + ry * ry)
    np.maximum(rn, 1e-9, out=rn)
    qx = np.abs(rx) - sx
    qy = np.abs(ry) - sy
    gx = np.where(rx >= 0, 1.0, -1.0).astype(rx.dtype)
    gy = np.where(ry >= 0, 1.0, -1.0).astype(ry.dtype)
    qpx = np.maximum(qx, 0.0)
    qpy = np.maximum(qy, 0.0)
    qn = np.sqrt(qpx * qpx + qpy * qpy)
    d_box = qn + np.minimum(np.maximum(qx, qy), 0.0)
    outside = qn > 0
    x_major = qx >= qy
    qn_safe = np.maximum(qn, 1e-9)
    nbx = np.where(outside, gx * qpx / qn_safe, gx * x_major)
    nby = np.where(outside, gy * qpy / qn_safe, gy * ~x_major)
    d = np.where(is_box, d_box, rn - sx)
    nx = np.where(is_box, nbx, rx / rn)
    ny = np.where(is_box, nby, ry / rn)
    return d, nx, ny


def shield_planes_(
    p: torch.Tensor, v: torch.Tensor, u: torch.Tensor, obstacles: torch.Tensor
) -> torch.Tensor:
    """:func:`shield_torch` in place in the planar layout, only on the (obstacle, row) pairs
    of :func:`near_planes` (the shield is the identity on the others).

    Positions (2, B) [m], velocities (2, B) [m/s], commands ``u`` (2, B) [m/s], obstacles
    (6, K, B), contiguous CPU tensors (no autograd). The formulas of :func:`shield_torch` on
    x / y components of a compact gather of the pairs, obstacle by obstacle in the same order,
    evaluated by numpy on views of the tensors' memory: equal to :func:`shield_torch` to
    float32 rounding. Returns ``u``.
    """
    _shield_planes_np(p.numpy(), v.numpy(), u.numpy(), obstacles.numpy())
    return u


def _shield_planes_np(p: np.ndarray, v: np.ndarray, u: np.ndarray, o: np.ndarray) -> None:
    """:func:`shield_planes_` on numpy arrays, ``u`` changed in place."""
    n = p.shape[1]
    near = _near_np(p, o)
    counts = near.sum(axis=1)
    flat = np.flatnonzero(near)  # k * B + row, obstacle-major
    if flat.size == 0:
        return
    rows = flat % n
    oo = o.reshape(OBSTACLE_FEATURES, -1)[:, flat]  # (6, P)
    pp = p[:, rows]
    vv = v[:, rows]
    d, nx, ny = _sdf_grad_xy(pp[0] - oo[2], pp[1] - oo[3], oo)
    s = np.minimum(d, D_ACTIVE)
    s -= D_MIN
    np.maximum(s, 0.0, out=s)
    s *= 2.0 * BRAKE
    s += 1e-12
    np.sqrt(s, out=s)
    v_in = -(vv[0] * nx + vv[1] * ny)
    c_max = np.minimum(s, v_in + (s - v_in) / RESPONSE_GAIN)
    active = d < D_ACTIVE
    start = 0
    for count in counts.tolist():
        if count:
            pairs = slice(start, start + count)
            r = rows[pairs]
            kx, ky = nx[pairs], ny[pairs]
            ux, uy = u[0, r], u[1, r]
            excess = -(ux * kx + uy * ky) - c_max[pairs]
            fix = np.where(active[pairs] & (excess > 0), excess, 0.0).astype(u.dtype)
            ux += fix * kx
            uy += fix * ky
            u[0, r] = ux
            u[1, r] = uy
            start += count
