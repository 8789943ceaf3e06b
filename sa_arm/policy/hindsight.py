"""The hindsight arbitration value: the paper's Eq. 3.

In hindsight the true goal is known, so the optimal action ``a_h = pi_r(state, true goal)`` can
be computed. The hindsight ``alpha`` is the fraction of the angle from ``a_u`` to ``a_r`` that
geometric blending (Eq. 2) must rotate ``a_u`` by for ``a_s`` to point along ``a_h``::

    alpha = theta_uh / theta_ur          if a_h lies in the cone between a_u and a_r,
    alpha = 0                            if a_h is outside, nearer the a_u edge,
    alpha = 1                            if a_h is outside, nearer the a_r edge,

with ``theta_uh = acos(a_u^ . a_h^)`` and ``theta_ur = acos(a_u^ . a_r^)``. Inside the cone the
signed angles give the same ratio; they also tell the side.

The paper's two clipped cases are ``theta_uh = theta_rh - theta_ur`` (``a_u`` lies between
``a_h`` and ``a_r``: alpha 0) and ``theta_uh = theta_ur + theta_rh`` (``a_r`` lies between: alpha
1), with the text "we clip alpha when a_h is outside of this range". One outside case fits
neither equation: ``a_h`` in the opposite cone (the three unsigned angles sum to 2 pi). Read
literally it falls to the ratio, which can exceed 1 or land anywhere in [0, 1] (``a_u`` at 0 deg,
``a_r`` at 150, ``a_h`` at 260: 0.667, though turning ``a_u`` toward ``a_r`` only moves it away
from ``a_h``). Here it is clipped like the others, to the nearer edge: the alpha in [0, 1] whose
``a_s`` points closest to ``a_h``. In practice the case does not occur: none of the 14,200
labelled steps of the 220 episodes of an `open` aggregation run (``sa-arm report``'s
``loss_runs/aggregate_open_action_geometric``, relabelled with the shipped networks, 2026-12-18)
has ``a_h`` in the opposite cone, and the literal reading gives the same alpha on every one.

Degenerate steps get no target (``valid`` is False) rather than an invented one, and are masked
from the loss: a zero ``a_u``, ``a_r`` or ``a_h`` (no direction), and ``a_u`` parallel to ``a_r``
(``|theta_ur| < min_angle``: every alpha gives the same ``a_s``).
"""

from __future__ import annotations

import numpy as np

from sa_arm.policy.blend import angle_ur, planar_commands

MIN_SPEED = 1e-4
"""Commands slower than this have no direction [m/s]."""
MIN_ANGLE = np.radians(1.0)
"""Below this angle between ``a_u`` and ``a_r`` alpha is undefined [rad]."""


def hindsight_alpha(
    a_u: np.ndarray,
    a_r: np.ndarray,
    a_h: np.ndarray,
    min_speed: float = MIN_SPEED,
    min_angle: float = MIN_ANGLE,
) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 3 of the paper, with its clipped cases and degenerate inputs masked.

    Args:
        a_u: User commands (..., 2) [m/s].
        a_r: Robot commands for the predicted goal (..., 2) [m/s].
        a_h: Hindsight commands for the true goal (..., 2) [m/s].
        min_speed: Slower vectors have no direction [m/s].
        min_angle: Smaller ``|theta_ur|`` leaves alpha undefined [rad].

    Returns:
        ``(alpha, valid)``: alpha in [0, 1] (0 where invalid) and the validity mask.
    """
    a_u, a_r, a_h = planar_commands({"a_u": a_u, "a_r": a_r, "a_h": a_h})
    t_ur = angle_ur(a_u, a_r)
    t_uh = angle_ur(a_u, a_h)
    t_rh = angle_ur(a_r, a_h)
    valid = (
        (np.linalg.norm(a_u, axis=-1) > min_speed)
        & (np.linalg.norm(a_r, axis=-1) > min_speed)
        & (np.linalg.norm(a_h, axis=-1) > min_speed)
        & (np.abs(t_ur) >= min_angle)
    )
    safe = np.where(np.abs(t_ur) < 1e-12, 1.0, t_ur)
    ratio = t_uh / safe
    inside = (ratio >= 0.0) & (ratio <= 1.0)
    # Outside the cone: clip to the nearer edge (0 at a_u, 1 at a_r).
    nearer_u = np.abs(t_uh) <= np.abs(t_rh)
    alpha = np.where(inside, ratio, np.where(nearer_u, 0.0, 1.0))
    return np.where(valid, alpha, 0.0), valid


def hindsight_alpha_linear(
    a_u: np.ndarray, a_r: np.ndarray, a_h: np.ndarray, min_speed: float = MIN_SPEED
) -> tuple[np.ndarray, np.ndarray]:
    """The linear-blend analogue of Eq. 3 (beyond the paper).

    The alpha whose linear blend (Eq. 1) comes closest to the hindsight action,
    ``argmin_alpha || alpha a_r + (1 - alpha) a_u - a_h ||^2 = ((a_h - a_u) . (a_r - a_u)) /
    || a_r - a_u ||^2``, clipped to [0, 1]. Undefined (masked) where ``a_r = a_u`` (every alpha
    gives the same command) or ``a_h`` is zero.

    Returns:
        ``(alpha, valid)``.
    """
    a_u, a_r, a_h = planar_commands({"a_u": a_u, "a_r": a_r, "a_h": a_h})
    d = a_r - a_u
    dd = np.sum(d * d, axis=-1)
    valid = (dd > min_speed**2) & (np.linalg.norm(a_h, axis=-1) > min_speed)
    alpha = np.sum((a_h - a_u) * d, axis=-1) / np.where(valid, dd, 1.0)
    return np.where(valid, np.clip(alpha, 0.0, 1.0), 0.0), valid
