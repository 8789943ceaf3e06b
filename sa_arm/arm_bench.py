"""Benchmark of the whole shared-control loop on the arm: networks at the decision rate and the
control ticks in between (``arm.shared_*`` figures of ``sa-arm bench``)."""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from sa_arm.bench import figure, probe_us
from sa_arm.constants import DT


def _decisions(control_rate: float, n: int, mode: str) -> tuple[np.ndarray, np.ndarray]:
    """Wall time of ``n`` decisions [us], and :func:`probe_us` after each [us]."""
    from sa_arm.modes import ModeConfig, build_mode
    from sa_arm.operators.participant import SimulatedParticipants
    from sa_arm.operators.population import participants
    from sa_arm.scene import eval_scene_set
    from sa_arm.worlds.arm.world import ArmWorld
    from sa_arm.worlds.base import PlanarView

    scene = eval_scene_set("open")[0]
    world = ArmWorld(control_rate=control_rate)
    assist = build_mode(mode, ModeConfig("open"))
    out: list[float] = []
    probe: list[float] = []
    while len(out) < n:
        view_one = world.reset(scene)
        view = PlanarView.stack([view_one])
        person = SimulatedParticipants([participants("heldout")[0]])
        person.reset([scene], [len(out)])
        assist.reset(PlanarView.stack([world.assistance_view(view_one)]))
        done = False
        while not done and len(out) < n:
            t0 = time.perf_counter_ns()
            a_u, press = person.act(view)
            shared = assist.step(PlanarView.stack([world.assistance_view(view_one)]), a_u)
            result = world.step(shared.a_s[0], bool(press[0]))
            out.append((time.perf_counter_ns() - t0) / 1e3)
            probe.append(probe_us())
            view_one = result.view
            view = PlanarView.stack([view_one])
            done = result.done
    return np.array(out), np.array(probe)


def bench_shared_arm(n: int = 150, mode: str = "learned-linear") -> dict[str, dict[str, Any]]:
    """One decision (operator + intent + motion + arbitration + blend + the control ticks of
    ``DT``) at 500 Hz and at 1 kHz control, and the real-time factors."""
    from sa_arm.worlds.arm.checks import check_count

    n = check_count(n, "n")
    figs: dict[str, dict[str, Any]] = {}
    for rate, tag in ((500.0, "500hz"), (1000.0, "1khz")):
        us, probe = _decisions(rate, n, mode)
        decision = figure(us, "us", probe, control_rate_hz=rate, mode=mode)
        figs[f"arm.shared_decision_{tag}_us"] = decision
        figs[f"arm.shared_realtime_factor_{tag}"] = {
            "median": DT / (np.median(us) * 1e-6),
            "p99": DT / (np.percentile(us, 99) * 1e-6),
            "unit": "x",
            "probe_us": decision["probe_us"],
            "doc": f"simulated / wall time of shared-control decisions at {rate:.0f} Hz ticks",
        }
    return figs
