"""How late each world takes up a change of the planar command: the response lag [ms].

python tools/response_lag.py [--jerk 30 100 1000]

The gripper runs at ``v0`` along x until it is steady, then the command steps to ``v1``. The
lag is the distance it falls behind a gripper that would follow the new command at once,
divided by the change: ``tau = (x0 + v1 T - x(T)) / (v1 - v0)`` after ``T`` = :data:`WINDOW`
[s] (the response has settled by then). For the planar world's first-order response (time
constant ``tau_v``, per-step gain ``g = 1 - exp(-DT / tau_v)``) and a change within its
per-step acceleration limit, ``tau = DT (1 - g) / g``; for ruckig's time-optimal jerk-limited
ramp, half its duration, ``(dv / a + a / j) / 2`` (``2 sqrt(dv / j) / 2`` when ``a`` is not
reached), plus the arm's tracking. Both worlds are stepped through their ``step`` (the arm:
ruckig, mink and physics); the path stays clear of the workspace edge, where the arm brakes
(checked).
"""

from __future__ import annotations

import argparse

import numpy as np

from sa_arm.constants import DT, MAX_SPEED, WORKSPACE_SIZE
from sa_arm.scene import Scene
from sa_arm.worlds.arm.constants import EDGE_BRAKE_ACCEL, EE_MAX_JERK
from sa_arm.worlds.base import World

CHANGES = ((0.0, 0.05), (0.0, 0.1), (0.0, 0.2), (0.0, MAX_SPEED), (-MAX_SPEED, MAX_SPEED))
"""(v0, v1) pairs along x [m/s]: steps from rest, and a full reversal."""
SETTLE = 0.45
"""Time at v0 before the change [s] (both worlds are at v0 by then)."""
WINDOW = 0.6
"""Time after the change over which the lag is measured [s] (both have settled at v1)."""
EDGE_ZONE = MAX_SPEED**2 / (2 * EDGE_BRAKE_ACCEL)
"""Distance from the workspace edge within which the arm brakes a command towards it [m]:
the measured path must stay out of it, or the arm would be braking, not responding."""


def _scene(x0: float) -> Scene:
    """An empty scene with the gripper at ``(x0, 0.2)`` and the objects out of its way."""
    objects = np.array([[0.05, 0.05], [0.35, 0.05], [0.05, 0.35], [0.35, 0.35]])
    return Scene(objects, np.full(4, 0.04), 0, np.array([0.2, 0.36]), np.array([x0, 0.2]))


def lag(world: World, v0: float, v1: float) -> float:
    """The response lag [s] of ``world`` (a planar or arm world) to the change ``v0 -> v1``.

    Raises:
        RuntimeError: the path came within :data:`EDGE_ZONE` of the workspace edge.
    """
    # the path a gripper following at once would take, plus ~0.1 s of overshoot at each speed,
    # centred in the workspace
    offsets = [0.0, v0 * (SETTLE + 0.1), v0 * SETTLE + v1 * (WINDOW + 0.1)]
    x0 = 0.5 * WORKSPACE_SIZE[0] - 0.5 * (min(offsets) + max(offsets))
    view = world.reset(_scene(x0))
    xs = []
    for _ in range(round(SETTLE / DT)):
        view = world.step(np.array([v0, 0.0]), False).view
        xs.append(float(view.position[0]))
    start = xs[-1]
    for _ in range(round(WINDOW / DT)):
        view = world.step(np.array([v1, 0.0]), False).view
        xs.append(float(view.position[0]))
    if min(xs) < EDGE_ZONE or max(xs) > WORKSPACE_SIZE[0] - EDGE_ZONE:
        raise RuntimeError(f"{v0} -> {v1} m/s: the path left [{EDGE_ZONE}, 0.4 - {EDGE_ZONE}] m")
    return (start + v1 * WINDOW - xs[-1]) / (v1 - v0)


def main() -> None:
    from sa_arm.worlds.arm.world import ArmWorld
    from sa_arm.worlds.planar import PlanarWorld

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--jerk", type=float, nargs="+", default=[EE_MAX_JERK, 100.0, 1000.0])
    args = parser.parse_args()
    arms = {j: ArmWorld(ee_max_jerk=j) for j in args.jerk}
    print(
        "| change [m/s] | planar [ms] | " + " | ".join(f"arm, jerk {j:g} [ms]" for j in arms) + " |"
    )
    print("|---" * (2 + len(arms)) + "|")
    for v0, v1 in CHANGES:
        cells = [lag(PlanarWorld(), v0, v1)] + [lag(w, v0, v1) for w in arms.values()]
        print(f"| {v0:+.2f} -> {v1:+.2f} | " + " | ".join(f"{1e3 * c:.1f}" for c in cells) + " |")


if __name__ == "__main__":
    main()
