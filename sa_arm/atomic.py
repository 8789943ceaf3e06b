"""Crash-safe file output: every file the package writes goes through :func:`replacing`.

A file is never written in place. :func:`replacing` yields a fresh temporary path next to the
target (same file system), the caller writes the whole new file there, and on success it is
flushed to disk and renamed onto the target with :func:`os.replace` (atomic on POSIX and
Windows). At any moment, including after SIGKILL or, with ``fsync=True``, power loss, the
target is either the old or the new complete file. Temporary names are unique per process and
call (``.<name>.<pid>.<hex>.tmp``), so two writers of one file never share a temporary file;
the last rename wins. A temporary file of a killed writer is removed by the next write of the
same file (:func:`remove_temps`: only those whose process no longer runs).
:func:`write_text` and :func:`save_figure` are the two common cases.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import Any


def resolve_link(path: Path) -> Path:
    """The file that ``path`` names: a symbolic link followed to its end, else ``path``.

    Replacing a link by renaming a new file onto it would turn the link into a plain file and
    leave the file it pointed to stale; the new file is put where the link points instead.
    """
    return Path(os.path.realpath(path)) if os.path.islink(path) else path


def temp_path(path: Path) -> Path:
    """A fresh temporary path in the same directory as ``path`` (same file system)."""
    return path.with_name(f".{path.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp")


def _alive(pid: int) -> bool:
    """Whether a process ``pid`` exists (any owner); True when that cannot be told."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True
    return True


def remove_temps(path: Path, dead_only: bool = True) -> list[Path]:
    """Delete the temporary files (or directories) of ``path`` left by writers that died
    (SIGKILL, power loss); returns those removed.

    With ``dead_only``, only those whose ``<pid>`` names no running process: a running
    writer's, and this process's, are kept. Without it, every one (for a caller that holds
    the file's writer lock, so no other writer runs)."""
    removed = []
    for p in path.parent.glob(f".{path.name}.*.tmp"):
        pid = p.name[len(path.name) + 2 :].split(".")[0]
        if dead_only and (not pid.isdigit() or int(pid) == os.getpid() or _alive(int(pid))):
            continue
        with contextlib.suppress(FileNotFoundError):
            if p.is_dir() and not p.is_symlink():
                shutil.rmtree(p, ignore_errors=True)
            else:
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
    Temporary files of ``path`` left by killed writers are removed first
    (:func:`remove_temps`). A symbolic link ``path`` stays a link: the file it points to is
    replaced (:func:`resolve_link`).
    """
    path = resolve_link(Path(path))
    remove_temps(path)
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


def check_output_path(path: str | os.PathLike[str], flag: str, directory: bool = False) -> Path:
    """Refuse an output path that cannot be written, before any work is done; returns it.

    A file output must not be an existing directory; a directory output must not be an existing
    file; the nearest existing ancestor must be a writable directory (missing folders are
    created on writing).

    Raises:
        ValueError: naming ``flag`` and the problem.
    """
    out = Path(path)
    if directory and out.exists() and not out.is_dir():
        raise ValueError(f"{flag} {out}: is a file, expected a directory")
    if not directory and out.is_dir():
        raise ValueError(f"{flag} {out}: is a directory, expected a file path")
    parent = out if directory else out.parent
    parent = parent.absolute()
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise ValueError(f"{flag} {out}: {parent} is a file, not a directory")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ValueError(f"{flag} {out}: cannot write in {parent}")
    return out


@contextlib.contextmanager
def replacing_named(path: Path, *, fsync: bool = True) -> Iterator[Path]:
    """Like :func:`replacing` (no copy), but the temporary file is ``<name>.tmp`` inside a
    fresh hidden directory next to ``path``.

    For writers that embed the file's own name in its bytes: ``torch.save`` names the root of
    its zip archive after the file, so a checkpoint saved through a unique temporary name would
    differ byte for byte (and in :func:`~sa_arm.policy.checkpoint.file_hash`) from one run to
    the next. Here the archive is always named after the target, and the bytes depend only on
    the contents. A symbolic link ``path`` stays a link (:func:`resolve_link`); the archive is
    named after the file it points to.
    """
    path = resolve_link(Path(path))
    remove_temps(path)
    box = temp_path(path)
    box.mkdir()
    try:
        tmp = box / f"{path.name}.tmp"
        yield tmp
        if fsync:
            fsync_path(tmp)
        os.replace(tmp, path)
    finally:
        shutil.rmtree(box, ignore_errors=True)
    if fsync:
        fsync_path(path.parent)


def write_text(path: str | os.PathLike[str], text: str, *, fsync: bool = True) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically, creating its directory; returns the path."""
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    with replacing(out, fsync=fsync, copy=False) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return out


def save_figure(fig: Any, path: str | os.PathLike[str], **savefig: Any) -> Path:
    """``fig.savefig`` to ``path`` atomically (format from the target's suffix); returns it.

    The temporary name ends in ``.tmp``, so the format matplotlib would infer from the suffix
    is passed explicitly (``format=`` in ``savefig`` overrides it).
    """
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    savefig.setdefault("format", out.suffix.lstrip(".") or "png")
    with replacing(out, copy=False) as tmp:
        fig.savefig(tmp, **savefig)
    return out
