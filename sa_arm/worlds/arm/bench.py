"""Timing of the arm world's control tick and decision step (``sa-arm bench`` figures).

``arm.tick_us``: one :meth:`~sa_arm.worlds.arm.world.ArmWorld.tick` (ruckig update, mink IK step
with all limits, joint targets with feed-forward, physics sub-steps) while the gripper moves in the
plane over an ``obstacles`` scene. ``arm.decision_us``: one :meth:`ArmWorld.step` (25 ticks at
500 Hz). Measured with ``time.perf_counter_ns`` after a warm-up, garbage collector left on; the
1-minute load average is reported with each figure, since the p99 of a sub-millisecond tick
mostly measures how busy the other cores are.
"""

from __future__ import annotations

import os
import time
from typing import Any

import numpy as np

from sa_arm.constants import DT
from sa_arm.scene import sample_scene
from sa_arm.worlds.arm.checks import check_count
from sa_arm.worlds.arm.world import ArmWorld

WARMUP_TICKS = 500


def _world(seed: int) -> ArmWorld:
    world = ArmWorld()
    world.reset(sample_scene("obstacles", seed))
    return world


def _stats(ns: list[int]) -> dict[str, float]:
    us = np.asarray(ns, dtype=float) / 1e3
    return {
        "median_us": float(np.median(us)),
        "p99_us": float(np.percentile(us, 99)),
        "mean_us": float(np.mean(us)),
        "n": len(ns),
        "load_avg_1min": float(os.getloadavg()[0]),
        "cpus": os.cpu_count() or 0,
    }


def bench_tick(n: int = 2000, seed: int = 0) -> dict[str, Any]:
    """Time ``n`` control ticks; returns ``{"median_us", "p99_us", "mean_us", "n"}``.

    The gripper sweeps back and forth in the plane (0.2 m/s, reversing every 0.5 s) so the IK,
    the smoothing and the collision limits do real work every tick.
    """
    n = check_count(n, "n")
    world = _world(seed)
    for _ in range(WARMUP_TICKS):
        world.tick()
    ns = []
    period = round(0.5 * world.control_rate)
    for i in range(n):
        if i % period == 0:
            sign = 1.0 if (i // period) % 2 == 0 else -1.0
            world.controller.set_velocity(np.array([0.0, 0.2 * sign, 0.0]))
        t0 = time.perf_counter_ns()
        world.tick()
        ns.append(time.perf_counter_ns() - t0)
    return _stats(ns)


def bench_decision(n: int = 200, seed: int = 0) -> dict[str, Any]:
    """Time ``n`` decision steps (each ``DT`` of control ticks); adds ``realtime_factor``
    (simulated time per wall-clock time, from the median)."""
    n = check_count(n, "n")
    world = _world(seed)
    for _ in range(10):
        world.step(np.array([0.0, 0.1]), False)
    ns = []
    for i in range(n):
        a = np.array([0.0, 0.15 if (i // 10) % 2 == 0 else -0.15])
        t0 = time.perf_counter_ns()
        world.step(a, False)
        ns.append(time.perf_counter_ns() - t0)
    out = _stats(ns)
    out["realtime_factor"] = DT / (out["median_us"] * 1e-6)
    return out


def bench_figures(n_ticks: int = 2000, n_decisions: int = 200) -> dict[str, dict[str, Any]]:
    """The arm figures of ``sa-arm bench``: ``arm.tick_us``, ``arm.decision_us``,
    ``arm.realtime_factor`` (each ``{"median", "p99", "unit", ...}``)."""
    tick = bench_tick(n_ticks)
    decision = bench_decision(n_decisions)
    return {
        "arm.tick_us": {
            "median": tick["median_us"],
            "p99": tick["p99_us"],
            "unit": "us",
            "n": tick["n"],
            "load_avg_1min": tick["load_avg_1min"],
            "doc": "ruckig + mink IK + joint targets + 2 mj_step",
        },
        "arm.decision_us": {
            "median": decision["median_us"],
            "p99": decision["p99_us"],
            "unit": "us",
            "n": decision["n"],
            "doc": "one ArmWorld.step: 25 control ticks at 500 Hz",
        },
        "arm.realtime_factor": {
            "median": decision["realtime_factor"],
            "p99": DT / (decision["p99_us"] * 1e-6),
            "unit": "x",
            "doc": "simulated time / wall-clock time of decision steps",
        },
    }
