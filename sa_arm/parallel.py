"""Execution backends: run independent jobs on a local process pool or on a Ray cluster.

Jobs are pure functions of their arguments (each carries its own seed), so every backend gives
bit-identical results; results come back in job order. The job decomposition never depends on
the number of workers.
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from multiprocessing.context import BaseContext
from typing import Any, TypeVar

from sa_arm.errors import UnknownNameError

T = TypeVar("T")
R = TypeVar("R")

BACKENDS = ("process", "ray", "serial")


def default_workers() -> int:
    """Worker count: ``SA_ARM_WORKERS`` if set, else the CPUs this process may use."""
    env = os.environ.get("SA_ARM_WORKERS")
    if env:
        return max(1, int(env))
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - non-Linux
        return max(1, os.cpu_count() or 1)


def _progress(total: int, desc: str, enabled: bool) -> Any:
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=desc, disable=not enabled, leave=False, dynamic_ncols=True)


WORKER_THREADS_ENV = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
"""Thread-count variables set to 1 in workers, for any process they start."""


WORKER_PRELOAD = (
    "torch",
    "sa_arm.rollout",
    "sa_arm.arm_rollout",
    "sa_arm.worlds.arm.world",
    "sa_arm.policy.shared_modes",
)
"""Modules the forkserver imports once, so that every pool's workers start with them loaded
(torch, mujoco, mink and the policies) instead of importing them again: a process pool's start
fell from seconds to tens of milliseconds. Importing runs no BLAS or OpenMP work, so forking
after it is safe; each worker still limits its own threads in :func:`_init_worker`."""


def _init_worker(pool_pid: int | None = None) -> None:
    """One BLAS / OpenMP / torch thread per worker: the pool supplies the parallelism.

    numpy is already imported when a forkserver or Ray worker gets here, so environment
    variables no longer reach its OpenBLAS (measured: 2 threads per worker on a 2-core machine,
    i.e. 4 threads on 2 cores); ``threadpoolctl`` limits the loaded libraries themselves.

    Args:
        pool_pid: The process that made the pool (a process pool's worker): the worker exits
            once it is gone (:func:`sa_arm.lifeline.exit_with`), so a killed run leaves no
            worker, forkserver or resource tracker behind. None for a Ray worker.
    """
    if pool_pid is not None:
        from sa_arm.lifeline import exit_with

        exit_with(pool_pid)
    for name in WORKER_THREADS_ENV:
        os.environ[name] = "1"
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)
    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:  # pragma: no cover
        pass


MAIN_GUARD = (
    "The process backend's workers import your __main__ script: if you call sa_arm from a "
    'script, put the calls under `if __name__ == "__main__":`, or pass backend="serial"'
)


@contextlib.contextmanager
def one_thread() -> Iterator[None]:
    """Run the block with the threads of a pool worker (:func:`_init_worker`): one BLAS /
    OpenMP thread and one torch thread; restored afterwards.

    The networks' float sums depend on the thread count (in the ~8th digit of alpha and path),
    so a job run in this process gives the bits it gives in a worker.
    """
    import torch  # the job may load a network: its threads must be set before
    from threadpoolctl import threadpool_limits

    before = torch.get_num_threads()
    try:
        with threadpool_limits(1):
            torch.set_num_threads(1)
            yield
    finally:
        torch.set_num_threads(before)


def imap_jobs(
    fn: Callable[[T], R],
    jobs: Sequence[T],
    backend: str = "process",
    workers: int | None = None,
    desc: str = "jobs",
    progress: bool = True,
) -> Iterator[R]:
    """Yield ``fn(job)`` for every job, in job order, as results arrive.

    Args:
        fn: A picklable, module-level function.
        jobs: Its arguments, one per job.
        backend: ``process`` (local process pool), ``ray`` (``ray.init()`` on the local machine
            unless ``RAY_ADDRESS`` names a cluster), or ``serial`` (this process).
        workers: Pool size (default :func:`default_workers`).
        desc: Progress-bar label.
        progress: Show a progress bar on stderr.

    The ``process`` backend starts workers that import the caller's ``__main__`` script (as
    ``__mp_main__``, like every ``forkserver`` or ``spawn`` pool), so a script must make its
    calls under ``if __name__ == "__main__":``.

    Raises:
        UnknownNameError: an unknown backend.
        ValueError: ``workers`` below 1.
        RuntimeError: a process pool is started while a worker imports the caller's script (no
            ``__main__`` guard), or a worker of the pool died.
    """
    if backend not in BACKENDS:
        raise UnknownNameError("backend", backend, BACKENDS)
    if workers is not None and workers < 1:
        raise ValueError(f"workers: expected at least 1, got {workers}")
    workers = workers or default_workers()
    bar = _progress(len(jobs), desc, progress)
    try:
        if backend == "serial" or (backend == "process" and (workers == 1 or len(jobs) <= 1)):
            for job in jobs:
                with one_thread():  # as in a worker, so results do not depend on the backend
                    result = fn(job)
                yield result
                bar.update(1)
        elif backend == "process":
            import multiprocessing as mp

            if getattr(sys.modules.get("__main__"), "__name__", "") == "__mp_main__":
                raise RuntimeError(MAIN_GUARD)

            ctx: BaseContext
            if os.name == "posix":
                server = mp.get_context("forkserver")
                server.set_forkserver_preload(list(WORKER_PRELOAD))  # no effect once it runs
                ctx = server
            else:  # pragma: no cover - Windows
                ctx = mp.get_context("spawn")
            with ProcessPoolExecutor(
                workers, mp_context=ctx, initializer=_init_worker, initargs=(os.getpid(),)
            ) as pool:
                try:
                    for result in pool.map(fn, jobs):
                        yield result
                        bar.update(1)
                except BrokenProcessPool as exc:
                    raise RuntimeError(f"a worker process died ({exc}). {MAIN_GUARD}") from exc
        else:
            yield from _ray_map(fn, jobs, workers, bar)
    finally:
        bar.close()


def map_jobs(
    fn: Callable[[T], R],
    jobs: Sequence[T],
    backend: str = "process",
    workers: int | None = None,
    desc: str = "jobs",
    progress: bool = True,
) -> list[R]:
    """List form of :func:`imap_jobs`."""
    return list(imap_jobs(fn, jobs, backend, workers, desc, progress))


def _ray_map(fn: Callable[[T], R], jobs: Sequence[T], workers: int, bar: Any) -> Iterator[R]:
    try:
        import ray
    except ImportError:
        raise ImportError(
            "the ray backend needs the [ray] extra: pip install 'sa-arm[ray]'"
        ) from None
    started_here = False
    if not ray.is_initialized():
        address = os.environ.get("RAY_ADDRESS")
        if address:
            ray.init(address=address, log_to_driver=False)
        else:
            ray.init(
                num_cpus=workers,
                include_dashboard=False,
                log_to_driver=False,
                _node_ip_address="127.0.0.1",
            )
        started_here = True
    try:
        remote = ray.remote(num_cpus=1)(_ray_call)
        refs = [remote.remote(fn, job) for job in jobs]
        for ref in refs:
            yield ray.get(ref)
            bar.update(1)
    finally:
        if started_here:
            ray.shutdown()


def _ray_call(fn: Callable[[Any], Any], job: Any) -> Any:
    _init_worker()
    return fn(job)
