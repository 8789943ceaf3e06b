"""The process-pool workers run one BLAS / OpenMP / torch thread each."""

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
