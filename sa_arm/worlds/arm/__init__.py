"""The Baxter arm world: MuJoCo physics, mink IK and ruckig smoothing, presented in the plane.

Public names (imported lazily, so registering the gymnasium environment stays cheap):

- :class:`ArmWorld` -- the :class:`~sa_arm.worlds.base.World` on the arm (``world.py``);
- :func:`check_kinematics` -- MuJoCo vs. Pinocchio cross-check (``kinematics_check.py``);
- :func:`reachability_check` -- IK over a grid of the table rectangle (``reachability.py``);
- :func:`achievable_speed` -- the task-space speed the joints can follow along a direction
  (``speed_limit.py``);
- :func:`tracking_evaluation` -- scripted pick-and-place tracking figures (``tracking.py``);
- :func:`bench_tick`, :func:`bench_decision`, :func:`bench_figures` -- timings (``bench.py``);
- :func:`robot_mjcf` -- the generated Baxter MJCF (``build.py``).
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "ArmWorld": "sa_arm.worlds.arm.world",
    "check_kinematics": "sa_arm.worlds.arm.kinematics_check",
    "reachability_check": "sa_arm.worlds.arm.reachability",
    "achievable_speed": "sa_arm.worlds.arm.speed_limit",
    "tracking_evaluation": "sa_arm.worlds.arm.tracking",
    "bench_tick": "sa_arm.worlds.arm.bench",
    "bench_decision": "sa_arm.worlds.arm.bench",
    "bench_figures": "sa_arm.worlds.arm.bench",
    "robot_mjcf": "sa_arm.worlds.arm.build",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'sa_arm.worlds.arm' has no attribute {name!r}")
