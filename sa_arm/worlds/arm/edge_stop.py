"""Jerk-limited stop of the smoothed target at the table-rectangle edge.

The velocity command towards an edge is limited to ``sqrt(2 a d)`` (``d`` the distance to the
edge), but ruckig's jerk-limited response lags a command that falls with the distance, so on
its own the target can still reach the edge at a few cm/s and be clamped there in one tick (a
step of ~25 m/s^2 in its acceleration). The controller therefore also *brakes* an axis: once
the time-optimal stop of that axis, started one tick from now in the worst case, would end at
the edge, the axis's velocity target towards that edge is set to zero and the axis leaves
ruckig's time synchronisation, so ruckig's own profile for it is that stop
(:func:`stop_distance`) and ends at rest on or before the edge. A command *away* from the edge
is never changed, so a target at rest on the edge leaves it as soon as it is commanded away.

Every stop here is along one axis, with the axis's acceleration and jerk limits ``A`` [m/s^2]
and ``J`` [m/s^3] (ruckig's limits of the smoothed target).
"""

from __future__ import annotations

import math


def stop_distance(v: float, a: float, max_accel: float, max_jerk: float) -> float:
    """Distance [m] travelled forward by the time-optimal jerk-limited stop from ``(v, a)``.

    ``v`` [m/s] and ``a`` [m/s^2] are the velocity and acceleration along the direction of
    travel (``v >= 0``; ``|a| <= max_accel``). The stop ends at zero velocity and acceleration:
    jerk ``-J`` until the acceleration is ``-a_p``, ``-a_p`` held, then jerk ``+J`` back to
    zero, with ``a_p = min(A, sqrt(J v + a^2 / 2))`` (the velocity change of the three phases
    must be ``-v``). When ``v < a^2 / (2 J)`` with ``a < 0`` the axis is already braking harder
    than needed: under jerk ``+J``, the fastest rise of the acceleration, the velocity reaches
    zero at ``t = (-a - sqrt(a^2 - 2 J v)) / J``, before the acceleration does, and the distance
    returned is the one travelled until then, ``v t + a t^2 / 2 + J t^3 / 6``. That is the
    furthest any admissible motion goes forward (no acceleration rises faster); ruckig's stop
    then comes back slightly to end at rest. Both cases agree on their boundary, and the
    distance grows with ``v`` and with ``a``.

    Returns 0 for ``v <= 0`` with ``a <= 0``. A target moving away (``v < 0``) while
    accelerating towards the edge (``a > 0``) is taken as ``v = 0``: an upper bound of how far
    forward it can go.
    """
    A, J = float(max_accel), float(max_jerk)
    if v <= 0.0 and a <= 0.0:
        return 0.0
    v = max(v, 0.0)
    if a < 0.0 and v < a * a / (2.0 * J):
        t = (-a - math.sqrt(a * a - 2.0 * J * v)) / J
        return v * t + 0.5 * a * t * t + J * t**3 / 6.0
    ap = min(A, math.sqrt(J * v + 0.5 * a * a))
    t1 = (a + ap) / J  # jerk -J: a -> -ap
    s1 = v * t1 + 0.5 * a * t1 * t1 - J * t1**3 / 6.0
    v1 = v + a * t1 - 0.5 * J * t1 * t1
    t3 = ap / J  # jerk +J: -ap -> 0
    v2 = 0.5 * J * t3 * t3  # the velocity phase 3 removes
    t2 = max(0.0, (v1 - v2) / ap) if ap > 0.0 else 0.0
    s2 = v1 * t2 - 0.5 * ap * t2 * t2
    s3 = v2 * t3 - 0.5 * ap * t3 * t3 + J * t3**3 / 6.0
    return s1 + s2 + s3


def brake_distance(v: float, a: float, dt: float, max_accel: float, max_jerk: float) -> float:
    """Distance [m] an axis may still travel towards an edge if its stop starts next tick.

    ``v`` [m/s] and ``a`` [m/s^2] are the target's velocity and acceleration towards that
    edge (negative: away from it). The tick is taken in the worst case, jerk ``+J`` for ``dt``
    [s] until the acceleration reaches ``A``, then ``A`` held, and the :func:`stop_distance`
    from where it ends is added. It grows with ``v`` and ``a``.

    The hold matters once ``J dt`` is no longer small against ``A``: with the jerk applied for
    the whole tick, at ``J`` = 1e6 m/s^3 the tick alone added ``J dt^2 / 2`` = 2 m/s to the
    velocity, every point of the rectangle was within the resulting 1 m "stop", and the target
    never moved (at 1e5 m/s^3 it stopped 1 cm short of the edge).
    """
    A, J = float(max_accel), float(max_jerk)
    t_ramp = min(dt, max(0.0, (A - a) / J))  # jerk +J while the acceleration is below A
    a1 = a + J * t_ramp
    v_ramp = v + a * t_ramp + 0.5 * J * t_ramp * t_ramp
    s_ramp = v * t_ramp + 0.5 * a * t_ramp * t_ramp + J * t_ramp**3 / 6.0
    t_hold = dt - t_ramp  # then a1 held (a1 = A, or a above A: held too, the worst case)
    v1 = v_ramp + a1 * t_hold
    ds = s_ramp + v_ramp * t_hold + 0.5 * a1 * t_hold * t_hold
    return ds + stop_distance(v1, min(a1, A), max_accel, max_jerk)


def must_brake(
    gap: float, v: float, a: float, dt: float, max_accel: float, max_jerk: float
) -> bool:
    """Whether an axis ``gap`` [m] from an edge must start its stop on this tick: its
    :func:`brake_distance` no longer fits in the gap.

    When it is false, waiting one tick is safe: whatever that tick does within the limits, the
    stop from the next state still fits (the stop distance grows with ``v`` and ``a``). So a
    target whose stop fits when it comes near an edge never passes it.
    """
    return brake_distance(v, a, dt, max_accel, max_jerk) >= gap
