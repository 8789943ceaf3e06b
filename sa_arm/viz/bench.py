"""Does a live arm view slow the control loop? ``bench_view`` measures it.

The same arm episode (an ``obstacles`` scene, a simulated participant in direct control, paced
to real time as in ``sa-arm view``) runs twice in one process: headless, then with the live
view (loopback meshcat server, :class:`~sa_arm.viz.render_worker.RenderWorker`, frames at
:data:`~sa_arm.viz.constants.FPS`). Every control tick (:meth:`ArmWorld.tick`: ruckig + mink +
joint targets + physics sub-steps) is timed with ``time.perf_counter_ns``; the episodes are
deterministic, so both runs do the same ticks.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from sa_arm.scene import sample_scene
from sa_arm.viz.constants import FPS
from sa_arm.viz.live import LiveScene, Throttle, make_operator, run_episode

SCENE_SEED = 3
MAX_STEPS = 200
"""Decision steps per benchmark episode at most (10 s)."""


def _timed_world(ns: list[int]) -> Any:
    from sa_arm.worlds.arm.world import ArmWorld

    world = ArmWorld(max_steps=MAX_STEPS)
    tick = world.tick

    def timed() -> Any:
        t0 = time.perf_counter_ns()
        report = tick()
        ns.append(time.perf_counter_ns() - t0)
        return report

    world.tick = timed  # type: ignore[method-assign]
    return world


def _stats(ns: list[int], **extra: Any) -> dict[str, Any]:
    us = np.asarray(ns, dtype=float) / 1e3
    return {
        "median": float(np.median(us)),
        "p99": float(np.percentile(us, 99)),
        "mean": float(np.mean(us)),
        "unit": "us",
        "n": len(ns),
        **extra,
    }


def _episode(render: bool, realtime: bool) -> tuple[list[int], dict[str, Any]]:
    from sa_arm.viz.render_worker import RenderWorker
    from sa_arm.viz.server import MeshcatServer

    scene = sample_scene("obstacles", SCENE_SEED)
    ns: list[int] = []
    world = _timed_world(ns)
    world.reset(scene)
    operator = make_operator("participant", "H01", 0)
    if not render:
        info = run_episode(world, scene, operator, "direct", None, None, realtime)
        return ns[:], info
    with MeshcatServer() as server:
        vis = server.visualizer()
        live = LiveScene(world, scene, collision=False, debug_target=False)
        live.setup(vis)
        worker = RenderWorker(server.zmq_url)
        try:
            throttle = Throttle(worker, FPS)
            ns.clear()
            info = run_episode(world, scene, operator, "direct", throttle, live, realtime)
            info.update(frames=worker.submitted, dropped=worker.dropped)
        finally:
            worker.close()
    return ns[:], info


def bench_view(realtime: bool = True) -> dict[str, dict[str, Any]]:
    """``{"arm.view_tick_us": …, "arm.headless_tick_us": …, "arm.view_tick_ratio": …}``,
    each ``{"median", "p99", "unit", ...}``, measured in the same run.

    Args:
        realtime: Pace both episodes to wall-clock time (as ``sa-arm view`` does).
    """
    headless_ns, headless = _episode(render=False, realtime=realtime)
    view_ns, live = _episode(render=True, realtime=realtime)
    head = _stats(headless_ns, doc="ArmWorld.tick, no viewer", steps=headless["steps"])
    view = _stats(
        view_ns,
        doc=f"ArmWorld.tick with the live view rendering at {FPS:g} Hz",
        steps=live["steps"],
        frames=live["frames"],
        dropped=live["dropped"],
    )
    return {
        "arm.view_tick_us": view,
        "arm.headless_tick_us": head,
        "arm.view_tick_ratio": {
            "median": view["median"] / head["median"],
            "p99": view["p99"] / head["p99"],
            "unit": "x",
            "doc": "view / headless tick time (target <= 1.10)",
        },
    }


if __name__ == "__main__":
    import json

    print(json.dumps(bench_view(), indent=1))
