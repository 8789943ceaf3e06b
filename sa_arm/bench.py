"""``sa-arm bench``: speed figures, each measured in the same run as its baseline.

Every figure is ``{"median", "p99", "unit"}``; timings use ``time.perf_counter_ns`` after a
warm-up. A machine baseline (a fixed numpy workload, ``baseline.numpy_us``) is measured in the
same run, so figures from noisy machines can be compared as ratios to it. The headline
figures also carry ``probe_us``: a short fixed workload (:func:`speed_probe`) timed among their
own calls, because the machine's speed changes within a run (``machine.probe``: the spread).
BLAS libraries run one thread (:data:`BENCH_BLAS_THREADS`, recorded under ``machine``).
Subsystems add figures through :data:`PROVIDERS` (module paths of functions returning figure
dicts); a provider whose module is not there (not built yet) is skipped and listed under
``"skipped"``.
"""

from __future__ import annotations

import importlib
import os
import platform
import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from sa_arm import __version__
from sa_arm.errors import CheckpointError, UnknownNameError

Figure = dict[str, Any]


def timed(fn: Callable[[], Any], repeats: int, warmup: int = 10) -> np.ndarray:
    """Wall-clock time of each of ``repeats`` calls of ``fn`` [us]."""
    for _ in range(warmup):
        fn()
    out = np.empty(repeats)
    for i in range(repeats):
        t0 = time.perf_counter_ns()
        fn()
        out[i] = (time.perf_counter_ns() - t0) / 1e3
    return out


PROBE_EVERY = 50
"""Calls of the timed function between two :func:`speed_probe` timings [-]."""
PROBE_SPREAD_WARN = 1.25
"""Ratio of the slowest to the fastest figure's probe above which ``sa-arm bench`` warns that
the machine's speed changed during the run [-]."""
_PROBE_A = np.random.default_rng(1).standard_normal((64, 64))


def speed_probe() -> None:
    """A fixed ~20 us numpy workload (a 64 x 64 product and two small element-wise calls).

    Timed between blocks of a figure's calls (:func:`timed_with_probe`): on the shared 2-core
    machines the speed of the whole machine changes by up to 2x from one second to the next
    (the probe and an intent step measured 18 / 145 us and 27 / 290 us in alternating
    seconds), so a figure is read against the probe measured at the same moments.
    """
    y = _PROBE_A @ _PROBE_A
    np.tanh(y[0], out=y[1])
    y[2] += y[1]


def probe_us(repeats: int = 3) -> float:
    """The fastest of ``repeats`` back-to-back :func:`speed_probe` calls [us]: the first one
    after other work runs on a cold cache, and measures that rather than the machine."""
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter_ns()
        speed_probe()
        best = min(best, (time.perf_counter_ns() - t0) / 1e3)
    return best


def timed_with_probe(
    fn: Callable[[], Any], repeats: int, warmup: int = 10, every: int = PROBE_EVERY
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`timed`, with :func:`probe_us` measured before every ``every`` calls [us].

    Returns:
        ``(samples, probe)``: the ``repeats`` call times and the probe times [us].
    """
    for _ in range(warmup):
        fn()
    blocks, probe = [], []
    for start in range(0, repeats, every):
        probe.append(probe_us())
        blocks.append(timed(fn, min(every, repeats - start), warmup=0))
    return np.concatenate(blocks), np.array(probe)


def figure(samples: np.ndarray, unit: str, probe: np.ndarray | None = None, **extra: Any) -> Figure:
    """``{"median", "p99", "unit", **extra}``; with ``probe`` (the :func:`probe_us` times
    measured among the samples) also ``probe_us``, their median [us]."""
    out: Figure = {
        "median": float(np.median(samples)),
        "p99": float(np.percentile(samples, 99)),
        "unit": unit,
    }
    if probe is not None and len(probe):
        out["probe_us"] = float(np.median(probe))
    out.update(extra)
    return out


def probe_spread(figures: dict[str, Figure]) -> dict[str, float] | None:
    """Fastest and slowest ``probe_us`` over the figures that carry one, and their ratio."""
    probes = [f["probe_us"] for f in figures.values() if "probe_us" in f]
    if not probes:
        return None
    return {"min_us": min(probes), "max_us": max(probes), "ratio": max(probes) / min(probes)}


def rate_figure(per_call_us: np.ndarray, items: int, unit: str) -> Figure:
    """Items per second from per-call times; p99 is the rate at the 99th-percentile time."""
    return {
        "median": items / (np.median(per_call_us) * 1e-6),
        "p99": items / (np.percentile(per_call_us, 99) * 1e-6),
        "unit": unit,
        "n": items,
    }


def baseline_figures() -> dict[str, Figure]:
    x = np.random.default_rng(0).standard_normal((1024, 2))

    def work() -> None:
        for _ in range(50):
            np.sqrt(x[:, 0] ** 2 + x[:, 1] ** 2)

    return {"baseline.numpy_us": figure(timed(work, 200), "us", doc="50 hypot over 1024 rows")}


def planar_figures(n: int = 1024, steps: int = 80, repeats: int = 5) -> dict[str, Figure]:
    """Batched operators + world with obstacles on, and one unbatched step."""
    from sa_arm.operators.participant import SimulatedParticipants
    from sa_arm.operators.population import participants
    from sa_arm.scene import sample_scenes
    from sa_arm.worlds.planar import PlanarWorldBatch

    scenes = sample_scenes("obstacles", n, 123)
    people = participants("train")
    params = [people[i % len(people)] for i in range(n)]
    per_step = []
    for r in range(repeats):
        world = PlanarWorldBatch(scenes)
        ops = SimulatedParticipants(params)
        ops.reset(scenes, [r * n + i for i in range(n)])
        view = world.view()
        for _ in range(steps):  # episodes last ~100 steps: all rows are running throughout
            t0 = time.perf_counter_ns()
            a_u, press = ops.act(view)
            view, _, _ = world.step(a_u, press)
            per_step.append((time.perf_counter_ns() - t0) / 1e3)
    batch = np.array(per_step[10:])
    single_world = PlanarWorldBatch(scenes[:1])
    single_ops = SimulatedParticipants(params[:1])
    single_ops.reset(scenes[:1], [0])
    state = {"view": single_world.view()}

    def one() -> None:
        a_u, press = single_ops.act(state["view"])
        state["view"], done, _ = single_world.step(a_u, press)
        if done[0]:
            single_world.reset()
            single_ops.reset(scenes[:1], [0])
            state["view"] = single_world.view()

    return {
        "planar.batch_steps_per_s": rate_figure(batch, n, "operator+world steps/s"),
        "planar.batch_step_us": figure(batch, "us", n=n),
        "planar.step_us": figure(timed(one, 2000), "us"),
    }


PROVIDERS: tuple[str, ...] = (
    "sa_arm.bench:baseline_figures",
    "sa_arm.bench:planar_figures",
    "sa_arm.expert.bench:bench_optimizer",
    "sa_arm.expert.bench:bench_motion",
    "sa_arm.policy.intent_bench:bench_intent",
    "sa_arm.policy.shared_bench:bench_shared",
    "sa_arm.worlds.arm.bench:bench_figures",
    "sa_arm.arm_bench:bench_shared_arm",
    "sa_arm.viz.bench:bench_view",
)


BENCH_BLAS_THREADS = 1
"""BLAS (OpenBLAS / MKL) threads during ``sa-arm bench`` [-]."""


def run_bench(only: str | None = None, progress: bool = False) -> dict[str, Any]:
    """Run every provider (or those :func:`selected_providers` picks); returns the payload.
    With ``progress``, a line on stderr as each provider starts and one with its time."""
    from threadpoolctl import threadpool_limits

    figures: dict[str, Figure] = {}
    skipped: dict[str, str] = {}
    # One BLAS thread, as the figures are per core: a second OpenBLAS thread only spins on the
    # other core after each call (and the providers set torch's threads themselves).
    with threadpool_limits(BENCH_BLAS_THREADS, user_api="blas"):
        _run_providers(only, figures, skipped, progress)
    machine = {
        "python": platform.python_version(),
        "platform": platform.platform(),
        "cpus": os.cpu_count(),
        "blas_threads": BENCH_BLAS_THREADS,
        "numpy": np.__version__,
        "sa_arm": __version__,
        "time": time.strftime("%Y-%m-%dT%H:%M:%S"),
        "probe": probe_spread(figures),
    }
    return {"figures": figures, "machine": machine, "skipped": skipped}


BASELINE_PROVIDER = PROVIDERS[0]
"""Always run: every figure is read against the baseline measured in the same run."""


def selected_providers(only: str | None) -> list[str]:
    """The providers to run: those whose path after ``sa_arm.`` contains ``only`` (all if
    ``None``), always with the baseline first.

    Raises:
        sa_arm.errors.UnknownNameError: ``only`` selects no provider.
    """
    if not only:
        return list(PROVIDERS)
    chosen = [p for p in PROVIDERS if only in p.removeprefix("sa_arm.")]
    if not chosen:
        names = tuple(p.removeprefix("sa_arm.") for p in PROVIDERS)
        raise UnknownNameError("bench --only", only, names)
    return [BASELINE_PROVIDER] + [p for p in chosen if p != BASELINE_PROVIDER]


def _run_providers(
    only: str | None, figures: dict[str, Figure], skipped: dict[str, str], progress: bool
) -> None:
    chosen = selected_providers(only)
    for i, spec in enumerate(chosen, 1):
        if progress:
            print(f"bench [{i}/{len(chosen)}] {spec} ...", file=sys.stderr, flush=True)
        t0 = time.perf_counter()
        _run_provider(spec, figures, skipped)
        if progress:
            print(
                f"bench [{i}/{len(chosen)}] {spec}: {time.perf_counter() - t0:.0f} s",
                file=sys.stderr,
                flush=True,
            )


def _run_provider(spec: str, figures: dict[str, Figure], skipped: dict[str, str]) -> None:
    """Add the figures of one provider (``module:function``), or its reason under ``skipped``."""
    module, _, attr = spec.partition(":")
    try:
        fn = getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError) as exc:
        skipped[spec] = f"not available: {exc}"
        return
    try:
        figures.update(fn())
    except CheckpointError as exc:
        skipped[spec] = f"needs a checkpoint: {exc}"
