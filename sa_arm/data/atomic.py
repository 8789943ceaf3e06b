"""Crash-safe modification of episode files: copy, modify, fsync, rename, under one writer.

HDF5 is not crash-safe when a file is modified in place: a process killed while writing can
leave a file no reader can open. So a file is never modified in place: the writer takes the
:class:`WriterLock`, :func:`sa_arm.atomic.replacing` copies the file to a temporary file next to
it, the writer modifies the copy, and the copy is flushed and renamed onto the target. At any
moment, including after SIGKILL or power loss with ``fsync=True``, the target is either the old
or the new complete file. A killed writer may leave a temporary ``.<name>.<pid>.<hex>.tmp``
file; the next writer of the same file removes it (:func:`remove_stale_temps`).
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path

from sa_arm.atomic import fsync_path, remove_temps, replacing, resolve_link, temp_path
from sa_arm.data.errors import WriterBusyError, file_error

__all__ = ["WriterLock", "fsync_path", "remove_stale_temps", "replacing", "temp_path"]

try:
    import fcntl
except ImportError:  # pragma: no cover - Windows: no advisory lock
    fcntl = None  # type: ignore[assignment]


def remove_stale_temps(path: Path) -> list[Path]:
    """Delete temporary files left next to ``path`` by killed writers; returns those removed.

    Only call this while holding the :class:`WriterLock` of ``path``.
    """
    return remove_temps(resolve_link(path), dead_only=False)


class WriterLock:
    """An exclusive advisory lock (``flock``) on ``.<name>.lock`` next to the file.

    The OS drops the lock when its process dies, so a killed writer never blocks the next one.

    Raises:
        WriterBusyError: on :meth:`acquire`, if another writer holds the lock.
        DataFileError: on :meth:`acquire`, if the lock file cannot be created (no such
            directory, or not writable).
    """

    def __init__(self, path: Path) -> None:
        path = resolve_link(path)  # a link and its file are one file: one lock
        self.path = path.with_name(f".{path.name}.lock")
        self._fd: int | None = None

    def acquire(self) -> None:
        if fcntl is None:  # pragma: no cover
            return
        while True:
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as exc:
                target = self.path.with_name(self.path.name[1:-5])
                raise file_error(
                    target,
                    f"cannot create its lock file {self.path.name} in {self.path.parent} "
                    f"({exc.strerror}: the directory must exist and be writable)",
                ) from None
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
