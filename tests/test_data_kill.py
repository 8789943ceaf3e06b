"""A writer killed with SIGKILL at any moment leaves every committed episode readable."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from _data_writer_proc import make_episode

from sa_arm.data import EpisodeFile

SCRIPT = Path(__file__).with_name("_data_writer_proc.py")
STEPS = 200  # steps per episode: ~60 kB each, so commits take visible time

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="SIGKILL is POSIX")


def _start(path: Path, n: int, *extra: int) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, str(SCRIPT), str(path), str(n), str(STEPS), *map(str, extra)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _committed(line: str) -> int:
    assert line.startswith("committed "), line
    return int(line.split()[1])


def _kill(proc: subprocess.Popen[str]) -> None:
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=10)
    assert proc.returncode == -signal.SIGKILL


def _check_file(path: Path, at_least: int) -> int:
    """The file validates and holds exactly episodes 0..m-1 intact; returns m (>= at_least)."""
    if at_least == 0 and not path.exists():
        return 0  # killed before its first commit: a new file appears only when committed
    with EpisodeFile(path) as f:
        assert f.validate() == []
        m = len(f)
        assert m >= at_least
        assert f.names == [f"demo_{i}" for i in range(m)]
        for i, ep in enumerate(f):
            assert ep == make_episode(i, STEPS), f"episode {i} differs"
        assert f.total == m * STEPS
    return m


def test_sigkill_at_random_moments_keeps_committed_episodes(tmp_path: Path) -> None:
    path = tmp_path / "episodes.hdf5"
    rng = np.random.default_rng(0)
    n_total = 40
    seen = 0
    for extra_commits in (0, 1, 3, 2, 5):
        proc = _start(path, n_total)
        assert proc.stdout is not None
        start = last = _committed(proc.stdout.readline())  # writer open: resumed count
        assert start == seen
        while last < start + extra_commits:
            last = _committed(proc.stdout.readline())
        time.sleep(rng.uniform(0.0, 0.03))  # land anywhere: between or inside commits
        _kill(proc)
        seen = _check_file(path, at_least=last)
    proc = _start(path, n_total)  # resume to the end: no episode lost or duplicated
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    assert _check_file(path, at_least=n_total) == n_total
    assert not list(tmp_path.glob(".*.tmp")), "stale temporary files were not removed"


def test_sigkill_in_the_middle_of_an_hdf5_write(tmp_path: Path) -> None:
    path = tmp_path / "episodes.hdf5"
    proc = _start(path, 10, 4)  # stalls half-way through writing demo_4 into the temp file
    assert proc.stdout is not None
    lines = [proc.stdout.readline().strip() for _ in range(6)]
    assert lines[-1] == "stalled", lines
    temps = list(tmp_path.glob(".episodes.hdf5.*.tmp"))
    assert len(temps) == 1 and temps[0].stat().st_size > 0
    _kill(proc)
    assert _check_file(path, at_least=4) == 4  # demo_4 was never committed
    proc = _start(path, 6)  # the next writer resumes and removes the dead writer's temp file
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    assert _check_file(path, at_least=6) == 6
    assert not temps[0].exists()
    assert not os.path.exists(tmp_path / ".episodes.hdf5.lock")
