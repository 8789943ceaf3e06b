"""Blending the person's command with the robot's: the paper's Eq. 1 and Eq. 2.

- Linear (Eq. 1): ``a_s = alpha a_r + (1 - alpha) a_u``.
- Geometric (Eq. 2): ``a_s = R(alpha theta_ur) a_u``, where ``theta_ur`` is the signed angle from
  ``a_u`` to ``a_r`` (counter-clockwise positive). The person keeps the speed ``|a_u|``; only
  the direction is assisted. ``alpha = 1`` turns ``a_u`` onto the direction of ``a_r``.

numpy and torch twins; the torch versions are differentiable in ``alpha``, ``a_u`` and ``a_r``
(the angle is ``atan2`` with degenerate inputs masked, so the gradient stays finite for zero
vectors).
Shapes: ``a_u``, ``a_r`` (..., 2) [m/s]; ``alpha`` (...) in [0, 1].
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from sa_arm.errors import InvalidCommandError

_EPS = 1e-12


def _checked(
    a_u: np.ndarray, a_r: np.ndarray, alpha: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The blend's inputs as float arrays; commands (..., 2) and alpha in [0, 1], or an error.

    Raises:
        InvalidCommandError: a command is not (..., 2) or holds NaN or inf, alpha is NaN or
            outside [0, 1], or the batch shapes do not broadcast (naming the input).
    """
    a = np.asarray(alpha, dtype=float)
    if a.size and not (float(a.min()) >= 0.0 and float(a.max()) <= 1.0):  # False for NaN
        raise InvalidCommandError(f"alpha: expected values in [0, 1], got {a.min()} .. {a.max()}")
    u, r = planar_commands({"a_u": a_u, "a_r": a_r}, finite=True, alpha=a)
    return u, r, a


def planar_commands(
    named: dict[str, Any], finite: bool = False, alpha: np.ndarray | None = None
) -> list[np.ndarray]:
    """The commands ``named`` as float arrays of shape (..., 2) whose batch shapes broadcast
    (with ``alpha``'s, if given), or an error.

    Raises:
        InvalidCommandError: naming a command of another shape, with NaN or inf (``finite``),
            or the shapes that do not broadcast.
    """
    out = {name: np.asarray(x, dtype=float) for name, x in named.items()}
    for name, x in out.items():
        if x.ndim == 0 or x.shape[-1] != 2:
            raise InvalidCommandError(f"{name}: expected shape (..., 2), got {x.shape}")
        if finite and not np.isfinite(x).all():
            raise InvalidCommandError(f"{name}: contains NaN or inf")
    shapes = {name: (x.shape, x.shape) for name, x in out.items()}
    if alpha is not None:
        shapes["alpha"] = (alpha.shape, (*alpha.shape, 1))
    try:
        np.broadcast_shapes(*(b for _, b in shapes.values()))
    except ValueError:
        *most, last = [f"{name} {s}" for name, (s, _) in shapes.items()]
        shown = f"{', '.join(most)} and {last}" if most else last
        raise InvalidCommandError(f"{shown}: batch shapes do not broadcast") from None
    return list(out.values())


def linear_blend(a_u: np.ndarray, a_r: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """Eq. 1 of the paper [m/s] (inputs checked: :func:`_checked`)."""
    return _linear(*_checked(a_u, a_r, alpha))


def _linear(a_u: np.ndarray, a_r: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """Eq. 1 on float arrays, unchecked."""
    a = alpha[..., None]
    return a * a_r + (1.0 - a) * a_u


def angle_ur(a_u: np.ndarray, a_r: np.ndarray) -> np.ndarray:
    """Signed angle ``theta_ur`` from ``a_u`` to ``a_r`` [rad] in (-pi, pi]; 0 where both
    ``|cross|`` and ``|dot|`` are below ``1e-12`` (a zero or vanishingly small vector), like
    :func:`angle_ur_torch`."""
    cross = a_u[..., 0] * a_r[..., 1] - a_u[..., 1] * a_r[..., 0]
    dot = a_u[..., 0] * a_r[..., 0] + a_u[..., 1] * a_r[..., 1]
    degenerate = (np.abs(cross) < _EPS) & (np.abs(dot) < _EPS)
    return np.where(degenerate, 0.0, np.arctan2(cross, dot))


def geometric_blend(a_u: np.ndarray, a_r: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """Eq. 2 of the paper: ``a_u`` rotated by ``alpha theta_ur`` [m/s] (inputs checked:
    :func:`_checked`)."""
    return _geometric(*_checked(a_u, a_r, alpha))


def _geometric(a_u: np.ndarray, a_r: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """Eq. 2 on float arrays, unchecked."""
    theta = alpha * angle_ur(a_u, a_r)
    c, s = np.cos(theta), np.sin(theta)
    return np.stack([c * a_u[..., 0] - s * a_u[..., 1], s * a_u[..., 0] + c * a_u[..., 1]], axis=-1)


def linear_blend_torch(a_u: torch.Tensor, a_r: torch.Tensor, alpha: torch.Tensor) -> torch.Tensor:
    """Eq. 1 in torch [m/s]."""
    a = alpha.unsqueeze(-1)
    return a * a_r + (1.0 - a) * a_u


def angle_ur_torch(a_u: torch.Tensor, a_r: torch.Tensor) -> torch.Tensor:
    """Signed angle from ``a_u`` to ``a_r`` [rad], with a finite gradient everywhere.

    ``atan2(cross, dot)``, except where both ``|cross|`` and ``|dot|`` are below ``1e-12`` (a
    vector is zero, or both are vanishingly small): there the angle is 0 with a zero gradient,
    and the masked ``atan2`` is evaluated at ``(cross, 1)`` so its gradient stays finite.
    Identical to the exact angle elsewhere.
    """
    cross = a_u[..., 0] * a_r[..., 1] - a_u[..., 1] * a_r[..., 0]
    dot = a_u[..., 0] * a_r[..., 0] + a_u[..., 1] * a_r[..., 1]
    degenerate = (cross.abs() < _EPS) & (dot.abs() < _EPS)
    safe_dot = torch.where(degenerate, torch.ones_like(dot), dot)
    return torch.where(degenerate, torch.zeros_like(dot), torch.atan2(cross, safe_dot))


def geometric_blend_torch(
    a_u: torch.Tensor, a_r: torch.Tensor, alpha: torch.Tensor
) -> torch.Tensor:
    """Eq. 2 in torch [m/s]."""
    theta = alpha * angle_ur_torch(a_u, a_r)
    c, s = torch.cos(theta), torch.sin(theta)
    return torch.stack([c * a_u[..., 0] - s * a_u[..., 1], s * a_u[..., 0] + c * a_u[..., 1]], -1)


BLENDS = {"linear": _linear, "geometric": _geometric}
"""The blends of the live loop, by name: the unchecked kernels, since the loop hands them float
arrays of commands and an alpha it has already clipped to [0, 1] (non-finite rows fall back to
direct control first). Outside it, call :func:`linear_blend` / :func:`geometric_blend`."""
TORCH_BLENDS = {"linear": linear_blend_torch, "geometric": geometric_blend_torch}
