"""A pool worker ends itself when the process that started its pool is gone (Linux).

A ``forkserver`` pool's workers are children of the forkserver, not of the process that made the
pool, and every worker holds the pipes that keep the forkserver and multiprocessing's resource
tracker alive. So when that process is killed (``kill -9``, the OOM killer) nothing tells the
workers: they block for ever on the job queue or on a full result pipe, and the forkserver and
the resource tracker wait for them (measured: ``collect --workers 2`` killed, all four still
there 90 s later, re-parented to init).

:func:`exit_with` starts a daemon thread that waits on a pidfd of the pool's process and ends
the worker (``os._exit``) as soon as that process has exited; the forkserver and the resource
tracker then see their pipes close and exit by themselves. A pidfd follows the *process*, so a
pool made in a thread that later ends is not affected (``prctl(PR_SET_PDEATHSIG)`` fires on the
death of the parent *thread*, and a worker's parent is the forkserver anyway), and a recycled
pid is never mistaken for it. Where pidfds are missing (not Linux, Linux before 5.3) it does
nothing.
"""

from __future__ import annotations

import os
import select
import threading

EXIT_CODE = 1
"""Exit status of a worker whose pool's process is gone."""
THREAD_NAME = "sa-arm-lifeline"
"""Name of the watching thread."""


def exit_with(pid: int) -> bool:
    """End this process (``os._exit(EXIT_CODE)``) once process ``pid`` has exited.

    Args:
        pid: The process to outlive by no more than a scheduling delay.

    Returns:
        True if a watching thread was started, False where pidfds are unavailable (then this
        process is left as it was). If ``pid`` is already gone, this process exits at once.
    """
    pidfd_open = getattr(os, "pidfd_open", None)
    if pidfd_open is None:  # pragma: no cover - not Linux
        return False
    try:
        fd = pidfd_open(pid)
    except ProcessLookupError:
        os._exit(EXIT_CODE)
    except OSError:  # pragma: no cover - ENOSYS (kernel < 5.3), EPERM (seccomp)
        return False
    threading.Thread(target=_wait_then_exit, args=(fd,), name=THREAD_NAME, daemon=True).start()
    return True


def _wait_then_exit(pidfd: int) -> None:
    """Block until ``pidfd`` is readable (its process has exited), then end this process."""
    while True:
        readable, _, _ = select.select([pidfd], [], [])
        if readable:
            os._exit(EXIT_CODE)
