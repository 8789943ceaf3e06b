"""Append-safe episode writer, and a one-shot :func:`write_episodes`.

The writer buffers episodes in memory and commits them in batches. A commit copies the current
file to a temporary file next to it, appends the buffered episodes, flushes and renames it onto
the target (see :mod:`sa_arm.data.atomic`), so the file on disk is always a complete, valid
HDF5 file holding every committed episode, even if the process is killed mid-commit. Episodes
still in the buffer when a process dies are lost; re-running with the same keys resumes.

Typical resumable use::

    with EpisodeWriter(path, env_args) as w:
        for seed in seeds:
            if w.has(seed, attr="seed"):
                continue
            w.append(run_episode(seed))   # Episode with attrs["seed"] == seed
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import Any

import h5py

from sa_arm.data.atomic import WriterLock, remove_stale_temps, replacing
from sa_arm.data.episode import Episode
from sa_arm.data.errors import DuplicateEpisodeError, EnvArgsMismatchError, file_error
from sa_arm.data.layout import (
    LIBVER,
    PathLike,
    env_args_json,
    episode_names,
    init_data_group,
    open_h5,
    py_attr,
    read_file_attrs,
    write_episode,
    write_masks,
)
from sa_arm.data.schema import DATA_GROUP, KEY_ATTR, episode_index, episode_name

DEFAULT_COMMIT_EVERY: int = 64
"""Episodes buffered before a commit."""
DEFAULT_COMMIT_SECONDS: float = 60.0
"""Longest time [s] between commits while episodes keep arriving."""


class EpisodeWriter:
    """Appends episodes to an HDF5 episode file, crash-safely and resumably.

    Opening an existing file appends to it (resume); a new file is created on the first commit
    (or on close, empty, if nothing was appended). Only one writer per file at a time (an OS
    advisory lock, released automatically if the process dies). Readers may read the file while
    it is being written: they see the last committed state.

    Args:
        path: The episode file (``.hdf5``).
        env_args: Environment description stored as JSON in ``/data.attrs['env_args']``
            (world, scene family, dt, ...). Must equal the file's if it exists.
        commit_every: Commit when this many episodes are buffered [episodes].
        commit_seconds: Also commit on :meth:`append` when the last commit is older than
            this [s]; None for no time limit.
        allow_env_args_mismatch: Append even if the file's env_args differ (kept as they were).
        fsync: Flush to disk on each commit (survives power loss, not only process death).
        masks: Called with the writer before each commit that writes episodes; its splits
            (name -> episode names) are written with them, so a file left by a killed run
            has masks that cover every episode it holds.

    Raises:
        EnvArgsMismatchError: the file exists with other env_args.
        WriterBusyError: another writer has the file open.
        DataFileError: the existing file is not a valid episode file.
    """

    def __init__(
        self,
        path: PathLike,
        env_args: Mapping[str, Any],
        *,
        commit_every: int = DEFAULT_COMMIT_EVERY,
        commit_seconds: float | None = DEFAULT_COMMIT_SECONDS,
        allow_env_args_mismatch: bool = False,
        fsync: bool = True,
        masks: Callable[[EpisodeWriter], Mapping[str, Sequence[str]]] | None = None,
    ) -> None:
        if commit_every < 1:
            raise ValueError(f"commit_every: expected >= 1, got {commit_every}")
        self.path = Path(path)
        self.env_args = json.loads(env_args_json(env_args))
        self.commit_every = int(commit_every)
        self.commit_seconds = commit_seconds
        self.fsync = fsync
        self._mask_fn = masks
        self._pending: list[tuple[str, Episode]] = []
        self._masks: dict[str, list[str]] = {}
        self._attrs: dict[str, dict[str, Any]] = {}  # appended by this writer
        self._on_disk: list[str] = []  # episodes in the file when it was opened
        self._disk_values: dict[str, dict[str, Any]] = {}  # attr -> name -> value, lazily
        self._index: dict[str, set[Any]] = {}  # attr -> values over disk and buffer, lazily
        self._committed = 0
        self._total = 0
        self._next = 0
        self._closed = False
        self._lock = WriterLock(self.path)
        self._lock.acquire()
        try:
            remove_stale_temps(self.path)
            if self.path.exists():
                self._load_index(allow_env_args_mismatch)
        except BaseException:
            self._lock.release()
            raise
        self._last_commit = time.monotonic()

    def _load_index(self, allow_mismatch: bool) -> None:
        with open_h5(self.path) as f:
            file_attrs = read_file_attrs(f, self.path)
            if file_attrs["env_args"] != self.env_args and not allow_mismatch:
                raise EnvArgsMismatchError(
                    f"{self.path}: env_args differ; file has "
                    f"{env_args_json(file_attrs['env_args'])}, writer was given "
                    f"{env_args_json(self.env_args)} (pass allow_env_args_mismatch=True to "
                    "append anyway, or write to another file)"
                )
            self._on_disk = episode_names(f[DATA_GROUP])
        counts = self._read_disk_values("num_samples")
        self._total = sum(int(v) for v in counts.values())
        if self._total != file_attrs["total"] or len(counts) != len(self._on_disk):
            raise file_error(
                self.path,
                f"/data.attrs['total'] = {file_attrs['total']} but the episodes hold "
                f"{self._total} steps (or lack num_samples); the file was modified by "
                "something else",
            )
        self._next = max((int(episode_index(n) or 0) + 1 for n in self._on_disk), default=0)
        self._committed = len(self._on_disk)

    def _read_disk_values(self, attr: str) -> dict[str, Any]:
        """``attr`` of every episode that was in the file at opening (cached; read on demand)."""
        if attr not in self._disk_values:
            values: dict[str, Any] = {}
            if self._on_disk:
                with open_h5(self.path) as f:
                    data = f[DATA_GROUP]
                    for name in self._on_disk:
                        try:
                            a = data[name].attrs
                            if attr in a:
                                values[name] = py_attr(a[attr])
                        except (OSError, RuntimeError, KeyError, ValueError) as exc:
                            reason = f"episode {name}: attrs unreadable: {exc}"
                            raise file_error(self.path, reason) from None
            self._disk_values[attr] = values
        return self._disk_values[attr]

    def _values(self, attr: str) -> set[Any]:
        """``attr`` of every episode in the file or the buffer that has it (kept up to date)."""
        if attr not in self._index:
            values = set(self._read_disk_values(attr).values())
            self._index[attr] = values | {a[attr] for a in self._attrs.values() if attr in a}
        return self._index[attr]

    # --- appending ----------------------------------------------------------------------------
    def append(self, episode: Episode) -> str:
        """Buffer ``episode``; commit if ``commit_every`` / ``commit_seconds`` say so.

        Returns:
            The name the episode gets in the file (``demo_<k>``).

        Raises:
            EpisodeError: the episode does not follow the schema.
            DuplicateEpisodeError: its ``key`` attribute is already in the file or buffer.
        """
        self._check_open()
        episode.validate()
        key = episode.attrs.get(KEY_ATTR)
        if key is not None and self.has(key):
            raise DuplicateEpisodeError(f"{self.path}: an episode with key {key!r} exists")
        name = episode_name(self._next)
        self._next += 1
        self._pending.append((name, episode))
        self._attrs[name] = {**episode.attrs, "num_samples": episode.num_samples}
        for attr, values in self._index.items():
            if attr in self._attrs[name]:
                values.add(self._attrs[name][attr])
        due = self.commit_seconds is not None and (
            time.monotonic() - self._last_commit >= self.commit_seconds
        )
        if len(self._pending) >= self.commit_every or due:
            self.commit()
        return name

    def extend(self, episodes: Iterable[Episode]) -> list[str]:
        """:meth:`append` each episode; returns their names."""
        return [self.append(ep) for ep in episodes]

    def set_mask(self, split: str, names: Sequence[str]) -> None:
        """Set ``/mask/<split>`` to ``names`` (episode names) at the next commit.

        Raises:
            KeyError: a name that is not an episode of the file or the buffer.
        """
        known = set(self.names)
        unknown = [n for n in names if n not in known]
        if unknown:
            raise KeyError(f"mask {split!r}: unknown episodes {unknown[:5]}")
        self._masks[split] = list(names)

    def commit(self) -> int:
        """Write the buffered episodes and masks to disk now (atomically).

        Returns:
            Number of episodes committed by this call.
        """
        self._check_open()
        if not self._pending and not self._masks and self.path.exists():
            return 0
        if self._pending and self._mask_fn is not None:
            for split, names in self._mask_fn(self).items():
                self.set_mask(split, names)
        total = self._total + sum(ep.num_samples for _, ep in self._pending)
        with (
            replacing(self.path, fsync=self.fsync) as tmp,
            h5py.File(tmp, "a", libver=LIBVER) as f,
        ):
            data = f[DATA_GROUP] if DATA_GROUP in f else init_data_group(f, self.env_args)
            for name, ep in self._pending:
                write_episode(data, name, ep)
            data.attrs["total"] = total
            write_masks(f, self._masks)
        n = len(self._pending)
        self._committed += n
        self._total = total
        self._pending.clear()
        self._masks.clear()
        self._last_commit = time.monotonic()
        return n

    def close(self) -> None:
        """Commit what is buffered and release the file. Safe to call twice."""
        if self._closed:
            return
        try:
            self.commit()
        finally:
            self._release()

    def _release(self) -> None:
        self._closed = True
        self._lock.release()

    def __enter__(self) -> EpisodeWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        nothing = not self._pending and not self._masks and not self.path.exists()
        if exc_type is not None and nothing and not self._closed:
            self._release()  # the caller failed before anything was written: leave no file
            return
        self.close()  # buffered episodes are complete; keep them even if the caller failed

    def _check_open(self) -> None:
        if self._closed:
            raise ValueError(f"{self.path}: writer is closed")

    # --- what is there ------------------------------------------------------------------------
    @property
    def names(self) -> list[str]:
        """Episode names in the file and the buffer, in order."""
        return self._on_disk + list(self._attrs)

    @property
    def num_committed(self) -> int:
        """Episodes on disk [episodes]."""
        return self._committed

    @property
    def num_pending(self) -> int:
        """Episodes buffered, not yet on disk [episodes]."""
        return len(self._pending)

    def __len__(self) -> int:
        return len(self._on_disk) + len(self._attrs)

    def existing_keys(self, *attrs: str) -> set[Any]:
        """Values of attribute(s) over the episodes in the file and the buffer.

        Args:
            attrs: One name (the set holds its values) or several (the set holds tuples);
                default ``"key"``. Episodes lacking one of them are left out.

        Example: ``w.existing_keys("seed", "mode")`` -> ``{(0, "direct"), (1, "direct")}``.
        """
        attrs = attrs or (KEY_ATTR,)
        if len(attrs) == 1:
            return set(self._values(attrs[0]))  # a copy
        disk = [self._read_disk_values(k) for k in attrs]
        out = {tuple(d[n] for d in disk) for n in self._on_disk if all(n in d for d in disk)}
        for a in self._attrs.values():
            if all(k in a for k in attrs):
                out.add(tuple(a[k] for k in attrs))
        return out

    def values_by_name(self, attr: str) -> dict[str, Any]:
        """``attr`` of every episode in the file and the buffer that has it: name -> value."""
        out = dict(self._read_disk_values(attr))
        out.update({n: a[attr] for n, a in self._attrs.items() if attr in a})
        return out

    def has(self, key: Any, attr: str = KEY_ATTR) -> bool:
        """Whether an episode with ``attrs[attr] == key`` is in the file or the buffer."""
        return key in self._values(attr)


def write_episodes(
    path: PathLike,
    episodes: Iterable[Episode],
    env_args: Mapping[str, Any],
    *,
    masks: Mapping[str, Sequence[str]] | None = None,
    fsync: bool = True,
) -> list[str]:
    """Write a whole new episode file atomically (replacing ``path`` if it exists).

    Args:
        path: The episode file.
        episodes: The episodes, named ``demo_0``, ``demo_1``, ... in order.
        env_args: Environment description (JSON-serialisable).
        masks: Optional splits, split name -> episode names.
        fsync: Flush to disk before the rename.

    Returns:
        The episode names.

    Raises:
        EpisodeError: an episode does not follow the schema (nothing is written).
    """
    path = Path(path)
    episodes = list(episodes)
    for i, ep in enumerate(episodes):
        ep.validate(name=episode_name(i))
    names = [episode_name(i) for i in range(len(episodes))]
    unknown = [n for m in (masks or {}).values() for n in m if n not in names]
    if unknown:
        raise KeyError(f"masks name unknown episodes {unknown[:5]}")
    lock = WriterLock(path)
    lock.acquire()
    try:
        with (
            replacing(path, fsync=fsync, copy=False) as tmp,
            h5py.File(tmp, "w", libver=LIBVER) as f,
        ):
            data = init_data_group(f, env_args)
            for name, ep in zip(names, episodes):
                write_episode(data, name, ep)
            data.attrs["total"] = sum(ep.num_samples for ep in episodes)
            write_masks(f, masks or {})
    finally:
        lock.release()
    return names
