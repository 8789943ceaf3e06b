"""A job for the process pool that reports the worker's thread pools (see test_parallel.py)."""

from __future__ import annotations

from typing import Any


def thread_counts(_: Any) -> dict[str, int]:
    """Threads of every loaded BLAS / OpenMP library, and torch's intra-op threads."""
    import numpy  # noqa: F401  (loads OpenBLAS, as every job does)
    import torch
    from threadpoolctl import threadpool_info

    counts = {d["internal_api"]: int(d["num_threads"]) for d in threadpool_info()}
    counts["torch"] = torch.get_num_threads()
    return counts


def loaded_modules(names: list[str]) -> list[bool]:
    """Which of ``names`` the worker had imported before this job ran (this module imports
    nothing of sa_arm, torch or mujoco)."""
    import sys

    return [name in sys.modules for name in names]
