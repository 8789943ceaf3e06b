"""Benchmarks of the expert and the motion policy, for ``sa-arm bench``.

Figures (each ``{"median", "p99", "unit"}``; a rate's p99 is the rate at the 99th-percentile
call time, the slow tail, as in :func:`sa_arm.bench.rate_figure`):

- ``expert.optimize_ms``: one trajectory (horizon 60 at DT, three obstacles, random start state
  over the workspace, goal an object or the place location) [ms], on this process's core;
- ``motion.infer_us``: one batch-1 :meth:`MotionPolicy.act` call, numpy in and out [us];
- ``motion.batch_states_per_s``: states per second of batched inference,
  :meth:`MotionNet.infer <sa_arm.policy.motion.MotionNet.infer>` on batches of 4096, one
  thread (``threads``: 1) [1/s];
- ``motion.batch_states_per_s_2threads``: the same call with ``workers=2``, the two halves of
  each batch on two Python threads, i.e. the machine's two cores (``threads``: 2) [1/s]; on a
  machine whose other core is busy it can be slower than the one-thread figure;
- ``motion.forward_states_per_s``: the same batches through the differentiable
  :meth:`MotionNet.forward <sa_arm.policy.motion.MotionNet.forward>` under
  ``torch.inference_mode`` (the same run's baseline for the figures above) [1/s].

The three batched figures are timed in turn in one loop, so they see the same machine load;
all are float32 (``infer`` equals ``forward`` to float32 rounding).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from sa_arm.bench import rate_figure
from sa_arm.expert.optimizer import SolverConfig, optimize_trajectory
from sa_arm.expert.sampling import sample_goal, sample_start
from sa_arm.scene import Scene, sample_scene


def _figure(samples: list[float] | np.ndarray, unit: str) -> dict[str, Any]:
    a = np.asarray(samples, dtype=float)
    return {"median": float(np.median(a)), "p99": float(np.percentile(a, 99)), "unit": unit}


def bench_optimizer(problems: int = 200, seed: int = 0) -> dict[str, dict[str, Any]]:
    """Time :func:`optimize_trajectory` on problems in scenes with three obstacles."""
    cfg = SolverConfig()
    rng = np.random.default_rng(seed)
    scenes: list[Scene] = []
    s = 0
    while len(scenes) < 40:
        scene = sample_scene("obstacles", 900_000 + s)
        s += 1
        if len(scene.obstacles) == 3:
            scenes.append(scene)
    times, converged = [], 0
    for i in range(problems):
        scene = scenes[i % len(scenes)]
        p0, v0 = sample_start(rng, scene, cfg.problem)
        goal, _ = sample_goal(rng, scene)
        t0 = time.perf_counter()
        r = optimize_trajectory(p0, v0, goal, scene.obstacle_array(), cfg)
        times.append((time.perf_counter() - t0) * 1e3)
        converged += r.converged
    fig = _figure(times, "ms")
    fig["converged_fraction"] = converged / problems
    return {"expert.optimize_ms": fig}


def _default_checkpoint() -> Path:
    from sa_arm.policy.defaults import checkpoint_dir

    return checkpoint_dir() / "motion_obstacles.pt"


def bench_motion(
    checkpoint: str | None = None,
    calls: int = 5000,
    batch: int = 4096,
    repeats: int = 50,
    threads: int = 1,
) -> dict[str, dict[str, Any]]:
    """Time batch-1 numpy inference and batched torch inference of the shipped motion policy.

    Both include the clearance shield. ``threads`` torch intra-op threads for the batched
    passes (on a shared machine one thread was faster than two); the two-thread figure uses
    ``MotionNet.infer(workers=2)`` on top of them.
    """
    import torch

    previous = torch.get_num_threads()
    torch.set_num_threads(threads)

    from sa_arm.policy.motion import MotionNet, MotionPolicy

    net = MotionNet.load(checkpoint or _default_checkpoint())
    policy = MotionPolicy(net)
    rng = np.random.default_rng(0)
    obstacles = sample_scene("obstacles", 900_001).obstacle_array()
    p = rng.uniform(0.0, 0.4, (calls, 2))
    v = rng.uniform(-0.2, 0.2, (calls, 2))
    g = rng.uniform(0.0, 0.4, (calls, 2))
    for i in range(100):
        policy.act(p[i], v[i], g[i], obstacles)
    single = []
    for i in range(calls):
        t0 = time.perf_counter()
        policy.act(p[i], v[i], g[i], obstacles)
        single.append((time.perf_counter() - t0) * 1e6)
    pt = torch.rand(batch, 2) * 0.4
    vt = torch.rand(batch, 2) * 0.2
    gt = torch.rand(batch, 2) * 0.4
    ot = torch.as_tensor(obstacles, dtype=torch.float32).expand(batch, 3, 6)
    rates, rates2, forward = [], [], []  # per-call times [us]
    with torch.inference_mode():
        net(pt, vt, gt, ot)
        net.infer(pt, vt, gt, ot)
        net.infer(pt, vt, gt, ot, workers=2)
        for _ in range(repeats):  # alternate, so all see the same machine load
            t0 = time.perf_counter()
            net.infer(pt, vt, gt, ot)
            rates.append((time.perf_counter() - t0) * 1e6)
            t0 = time.perf_counter()
            net.infer(pt, vt, gt, ot, workers=2)
            rates2.append((time.perf_counter() - t0) * 1e6)
            t0 = time.perf_counter()
            net(pt, vt, gt, ot)
            forward.append((time.perf_counter() - t0) * 1e6)
    torch.set_num_threads(previous)
    return {
        "motion.infer_us": _figure(single, "us"),
        "motion.batch_states_per_s": {
            **rate_figure(np.array(rates), batch, "1/s"),
            "batch": batch,
            "threads": threads,
        },
        "motion.batch_states_per_s_2threads": {
            **rate_figure(np.array(rates2), batch, "1/s"),
            "batch": batch,
            "threads": 2 * threads,
        },
        "motion.forward_states_per_s": {
            **rate_figure(np.array(forward), batch, "1/s"),
            "batch": batch,
            "threads": threads,
        },
    }
