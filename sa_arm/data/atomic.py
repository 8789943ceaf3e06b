"""Crash-safe file replacement (copy, modify, fsync, rename) and a single-writer lock.

HDF5 is not crash-safe when a file is modified in place: a process killed while writing can
leave a file no reader can open. So a file is never modified in place. :func:`replacing` copies
it to a temporary file next to it, lets the caller modify the copy, flushes it to disk and then
renames it onto the target with :func:`os.replace` (atomic on POSIX and Windows). At any moment,
including after SIGKILL or power loss with ``fsync=True``, the target is either the old or the
new complete file. A killed writer may leave a temporary ``.<name>.<pid>.<hex>.tmp`` file; the
next writer of the same file removes it.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import uuid
from collections.abc import Iterator
from pathlib import Path

from sa_arm.data.errors import WriterBusyError

try:
    import fcntl
except ImportError:  # pragma: no cover - Windows: no advisory lock
    fcntl = None  # type: ignore[assignment]


def temp_path(path: Path) -> Path:
    """A fresh temporary path in the same directory as ``path`` (same file system)."""
    return path.with_name(f".{path.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp")


def remove_stale_temps(path: Path) -> list[Path]:
    """Delete temporary files left next to ``path`` by killed writers; returns those removed.

    Only call this while holding the :class:`WriterLock` of ``path``.
    """
    removed = []
    for p in path.parent.glob(f".{path.name}.*.tmp"):
        with contextlib.suppress(FileNotFoundError):
            p.unlink()
            removed.append(p)
    return removed


def fsync_path(path: Path) -> None:
    """Flush a file's (or a directory's) contents to disk."""
    flags = (os.O_RDONLY | getattr(os, "O_DIRECTORY", 0)) if path.is_dir() else os.O_RDONLY
    try:
        fd = os.open(path, flags)
    except OSError:  # pragma: no cover - e.g. directories on Windows
        return
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover - some file systems refuse fsync on directories
        pass
    finally:
        os.close(fd)


@contextlib.contextmanager
def replacing(path: Path, *, fsync: bool = True, copy: bool = True) -> Iterator[Path]:
    """Yield a temporary copy of ``path`` (absent if ``path`` is); on success, put it in place.

    Args:
        path: The target file.
        copy: Start from a copy of ``path``; if False the temporary file starts absent (the
            caller writes a whole new file).
        fsync: Flush the new file and the directory to disk before and after the rename
            (survives power loss, not only process death).

    On an exception inside the block the temporary file is removed and the target untouched.
    """
    tmp = temp_path(path)
    try:
        if copy and path.exists():
            shutil.copyfile(path, tmp)
        yield tmp
        if fsync:
            fsync_path(tmp)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        raise
    if fsync:
        fsync_path(path.parent)


class WriterLock:
    """An exclusive advisory lock (``flock``) on ``.<name>.lock`` next to the file.

    The OS drops the lock when its process dies, so a killed writer never blocks the next one.

    Raises:
        WriterBusyError: on :meth:`acquire`, if another writer holds the lock.
    """

    def __init__(self, path: Path) -> None:
        self.path = path.with_name(f".{path.name}.lock")
        self._fd: int | None = None

    def acquire(self) -> None:
        if fcntl is None:  # pragma: no cover
            return
        while True:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(fd)
                raise WriterBusyError(
                    f"{self.path.parent / self.path.name[1:-5]}: another EpisodeWriter has it "
                    f"open (lock {self.path})"
                ) from None
            try:  # the holder before us may have unlinked the lock file: lock the new one
                same = os.stat(self.path).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if same:
                self._fd = fd
                return
            os.close(fd)

    def release(self) -> None:
        if self._fd is None:
            return
        with contextlib.suppress(FileNotFoundError):
            self.path.unlink()
        os.close(self._fd)
        self._fd = None
