"""Stopping the smoothed target at the edge of the table rectangle within its limits.

In velocity mode the target tracks the commanded velocity. Near an edge it must come to rest
on the edge without breaking the acceleration and jerk limits. Limiting the commanded speed
to ``sqrt(2 a d)`` is not enough: ruckig's jerk-limited response lags a command that falls
with the distance, and the target reached the edge at about 0.05 m/s. Clamping it there was a
one-tick step of about 28 m/s^2.

So each planar axis switches to ruckig's *position* interface, with the edge as its goal, as
soon as a jerk-limited stop (deceleration :data:`~sa_arm.worlds.arm.constants.
EDGE_BRAKE_ACCEL`, jerk limit ``J``) started one tick later would no longer end before the edge
(:func:`must_brake`). It stays there while the command points at that edge. The stop is then
ruckig's own, exact within the limits, and ends at rest on the edge.

:func:`stop_distance` is the length of the time-optimal jerk-limited stop from velocity ``v``
and acceleration ``a`` (both signed along the motion), with deceleration limit ``D``:

1. jerk ``-J`` for ``t1 = (a + p) / J``, until the deceleration is ``p``;
2. deceleration ``p`` for ``t2``;
3. jerk ``+J`` for ``t3 = p / J``, ending at rest with zero acceleration;

with ``p = D`` and ``t2 = (v1 - D^2 / (2 J)) / D`` (``v1`` the speed after phase 1) when that
``t2`` is non-negative, else ``t2 = 0`` and ``p = sqrt((2 J v + a^2) / 2)``, the peak that
makes the velocity lost in phases 1 and 3 equal ``v``. If the deceleration already exceeds
that peak, the speed reaches zero during phase 3 and the distance is the one travelled until
then.
"""

from __future__ import annotations

import math


def stop_distance(v: float, a: float, decel: float, jerk: float) -> float:
    """Distance [m] to rest of the time-optimal jerk-limited stop (module docstring).

    Args:
        v: Speed along the motion [m/s] (>= 0; negative counts as 0).
        a: Acceleration along the motion [m/s^2] (negative: already braking).
        decel: Deceleration limit ``D`` [m/s^2] (> 0).
        jerk: Jerk limit ``J`` [m/s^3] (> 0).
    """
    v = max(v, 0.0)
    if v == 0.0 and a <= 0.0:
        return 0.0
    peak = decel
    t1 = (a + peak) / jerk
    v1 = v + a * t1 - 0.5 * jerk * t1 * t1
    t2 = (v1 - peak * peak / (2.0 * jerk)) / peak
    if t2 < 0.0:
        t2 = 0.0
        peak = math.sqrt((2.0 * jerk * v + a * a) / 2.0)
        if peak < -a:  # braking harder than needed: at rest before the deceleration is gone
            t = (-a - math.sqrt(max(a * a - 2.0 * jerk * v, 0.0))) / jerk
            return v * t + 0.5 * a * t * t + jerk * t**3 / 6.0
        t1 = (a + peak) / jerk
        v1 = v + a * t1 - 0.5 * jerk * t1 * t1
    t3 = peak / jerk
    d1 = v * t1 + 0.5 * a * t1 * t1 - jerk * t1**3 / 6.0
    d2 = v1 * t2 - 0.5 * peak * t2 * t2
    v2 = v1 - peak * t2
    d3 = v2 * t3 - 0.5 * peak * t3 * t3 + jerk * t3**3 / 6.0
    return d1 + d2 + d3


def must_brake(
    distance: float, v: float, a: float, dt: float, accel: float, decel: float, jerk: float
) -> bool:
    """Whether the stop must begin now: after one more tick ``dt`` [s] of velocity tracking
    (at worst the acceleration grows by ``jerk dt`` up to ``accel``), a stop with deceleration
    ``decel`` would no longer end within ``distance`` [m] of the edge.

    Args:
        distance: Distance to the edge along the motion [m].
        v: Speed toward the edge [m/s].
        a: Acceleration toward the edge [m/s^2].
        dt: Tick [s].
        accel: Acceleration limit of velocity tracking [m/s^2].
        decel: Deceleration of the stop [m/s^2].
        jerk: Jerk limit [m/s^3].
    """
    a_next = min(a + jerk * dt, accel)
    v_next = v + 0.5 * (a + a_next) * dt
    travelled = max(0.5 * (v + v_next) * dt, 0.0)
    return travelled + stop_distance(v_next, a_next, decel, jerk) >= distance
