"""A process pool run that is killed (SIGKILL) leaves no process behind: its workers, the
forkserver and the resource tracker all exit within seconds (they stayed for minutes)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.skipif(
    not hasattr(os, "pidfd_open") or not Path("/proc/self/stat").exists(),
    reason="needs Linux pidfds and /proc",
)

TESTS = Path(__file__).parent
GONE_WITHIN = 10.0
"""Time [s] the pool's processes have to exit after their parent is killed."""


def _stat(pid: int) -> tuple[int, str, int] | None:
    """(parent pid, state, start time [clock ticks]) of ``pid`` from /proc, None if gone."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except (FileNotFoundError, ProcessLookupError):
        return None
    return int(fields[1]), fields[0], int(fields[19])


def _descendants(pid: int) -> dict[int, int]:
    """Every live descendant of ``pid``: pid -> start time, from the parent pids in /proc."""
    stats = {int(p.name): _stat(int(p.name)) for p in Path("/proc").iterdir() if p.name.isdigit()}
    found: dict[int, int] = {}
    todo = [pid]
    while todo:
        parent = todo.pop()
        for child, st in stats.items():
            if st is not None and st[0] == parent and st[1] != "Z":
                found[child] = st[2]
                todo.append(child)
    return found


def _alive(pid: int, start: int) -> bool:
    st = _stat(pid)
    return st is not None and st[1] != "Z" and st[2] == start  # same start: not a reused pid


def test_killed_pool_run_leaves_no_process(tmp_path: Path) -> None:
    script = (
        "import sys\n"
        f"sys.path.insert(0, {str(TESTS)!r})\n"
        "from _pool_probe import hold\n"
        "from sa_arm.parallel import map_jobs\n"
        "if __name__ == '__main__':\n"
        f"    map_jobs(hold, [{str(tmp_path)!r}] * 4, backend='process', workers=2, "
        "progress=False)\n"
    )
    run = subprocess.Popen([sys.executable, "-c", script], cwd=tmp_path)
    try:
        deadline = time.monotonic() + 120  # the forkserver imports torch and mujoco
        while len(list(tmp_path.iterdir())) < 2:  # both workers are inside a job
            assert run.poll() is None, "the pool run ended early"
            assert time.monotonic() < deadline, "the workers never started a job"
            time.sleep(0.1)
        workers = {int(p.name) for p in tmp_path.iterdir()}
        before = _descendants(run.pid)
        assert workers <= set(before), (workers, before)
        assert len(before) >= 3, before  # the workers and the forkserver at least
    finally:
        run.send_signal(signal.SIGKILL)
        run.wait()
    deadline = time.monotonic() + GONE_WITHIN
    while any(_alive(p, s) for p, s in before.items()) and time.monotonic() < deadline:
        time.sleep(0.1)
    left = {p for p, s in before.items() if _alive(p, s)}
    for pid in left:
        os.kill(pid, signal.SIGKILL)
    assert not left, f"processes of the killed run still alive after {GONE_WITHIN} s: {left}"
