"""A job for the process pool that announces its worker and then blocks (see
test_parallel_orphans.py)."""

from __future__ import annotations

import os
import time
from pathlib import Path

HOLD = 120.0
"""Time [s] a job blocks: far longer than the test waits for the workers to go."""


def hold(folder: str) -> int:
    """Write this worker's pid to ``folder/<pid>``, then sleep :data:`HOLD` s."""
    (Path(folder) / str(os.getpid())).write_text("")
    time.sleep(HOLD)
    return os.getpid()
