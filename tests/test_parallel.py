"""The process-pool workers run one BLAS / OpenMP / torch thread each, and start preloaded."""

from __future__ import annotations

import sys

from sa_arm.parallel import map_jobs

sys.path.insert(0, __file__.rsplit("/", 1)[0])


def test_pool_workers_use_one_thread_per_library() -> None:
    from _thread_probe import thread_counts

    jobs = [0, 1, 2, 3]
    for counts in map_jobs(thread_counts, jobs, backend="process", workers=2, progress=False):
        assert counts["torch"] == 1
        # threadpoolctl reads the thread count from the loaded libraries themselves.
        assert counts, "no thread pool reported"
        assert all(n == 1 for n in counts.values()), counts


def test_pool_workers_start_with_the_preloaded_modules() -> None:
    """Workers fork from a forkserver that imported :data:`WORKER_PRELOAD` once (and with it
    torch and mujoco), so no pool pays those imports again."""
    from _thread_probe import loaded_modules

    from sa_arm.parallel import WORKER_PRELOAD

    # _init_worker imports torch itself; these it does not
    names = [n for n in WORKER_PRELOAD if n != "torch"] + ["mujoco", "mink", "sa_arm.policy.motion"]
    jobs = [names, names]
    for loaded in map_jobs(loaded_modules, jobs, backend="process", workers=2, progress=False):
        assert loaded == [True] * len(names), dict(zip(names, loaded))
