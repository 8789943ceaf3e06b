"""Reading episode files: validated episodes, per-field arrays for training, splits."""

from __future__ import annotations

import contextlib
import json
from collections.abc import Iterator
from pathlib import Path
from types import TracebackType
from typing import Any

import h5py
import numpy as np

from sa_arm.data.episode import Episode, attr_problems, field_problems
from sa_arm.data.errors import EpisodeError, Problem, file_error
from sa_arm.data.layout import (
    PathLike,
    episode_names,
    open_h5,
    py_attr,
    read_episode,
    read_episode_attrs,
    read_file_attrs,
    read_masks,
    row_problem,
)
from sa_arm.data.schema import DATA_GROUP, JSON_ATTRS, STEP_FIELDS
from sa_arm.errors import UnknownNameError


class EpisodeFile:
    """An episode file opened for reading.

    Opening checks the file-level layout (an HDF5 file with ``/data`` and its attributes) and
    raises if that is wrong; each episode is validated when it is loaded. The file stays open
    until :meth:`close`; since writers replace the file atomically, an open reader keeps seeing
    the snapshot it opened.

    Args:
        path: The episode file.

    Attributes:
        path: The file.
        names: Episode names in index order (``demo_0``, ``demo_1``, ...).
        problems: ``(episode, reason)`` for every problem found so far (by ``skip_bad``
            iteration, :meth:`validate`, or at opening for file-level inconsistencies).

    Raises:
        DataFileError: the file is missing, not HDF5 (or truncated), has no ``/data``, or its
            ``/data`` attributes are missing or malformed. The message names the file.
    """

    def __init__(self, path: PathLike) -> None:
        self.path = Path(path)
        self._f = open_h5(self.path)
        try:
            self._file_attrs = read_file_attrs(self._f, self.path)
            self._data = self._f[DATA_GROUP]
            self.names: list[str] = episode_names(self._data)
            self._masks = read_masks(self._f, self.path, limit=len(self.names))
        except BaseException:
            self._f.close()
            raise
        self.problems: list[Problem] = []
        self._file_problems = self._check_file()
        self.problems += self._file_problems

    def _check_file(self) -> list[Problem]:
        problems = []
        stray = sorted(set(self._data) - set(self.names))
        if stray:
            problems.append(Problem(None, f"/data holds non-episode members {stray}"))
        total = 0
        for name in self.names:
            # an unreadable count is named when the episode is loaded
            with contextlib.suppress(
                KeyError, OSError, RuntimeError, TypeError, ValueError, EpisodeError
            ):
                total += int(self._group(name).attrs["num_samples"])
        if total != self.total:
            problems.append(
                Problem(None, f"/data.attrs['total'] = {self.total}, but episodes hold {total}")
            )
        known = set(self.names)
        for split, names in self._masks.items():
            unknown = [n for n in names if n not in known]
            if unknown:
                problems.append(Problem(None, f"mask {split!r} names unknown episodes {unknown}"))
        return problems

    # --- file-level ---------------------------------------------------------------------------
    @property
    def env_args(self) -> dict[str, Any]:
        """The environment description (parsed ``/data.attrs['env_args']``)."""
        return self._file_attrs["env_args"]

    @property
    def total(self) -> int:
        """``/data.attrs['total']``: steps over all episodes [steps]."""
        return self._file_attrs["total"]

    @property
    def format_version(self) -> int:
        return self._file_attrs["format_version"]

    @property
    def sa_arm_version(self) -> str:
        """Version of sa_arm that created the file."""
        return self._file_attrs["sa_arm_version"]

    @property
    def masks(self) -> dict[str, list[str]]:
        """Splits: split name -> episode names (``/mask``)."""
        return {k: list(v) for k, v in self._masks.items()}

    def __len__(self) -> int:
        return len(self.names)

    def __contains__(self, name: object) -> bool:
        return name in self._data and name in self.names

    # --- episodes -----------------------------------------------------------------------------
    def name_of(self, name_or_index: str | int) -> str:
        """The episode name for a name or a position in :attr:`names`.

        Raises:
            UnknownNameError: no such episode name.
            IndexError: position out of range.
        """
        if isinstance(name_or_index, str):
            if name_or_index not in self.names:
                raise UnknownNameError("episode", name_or_index, self.names[:20])
            return name_or_index
        return self.names[int(name_or_index)]

    def load(self, name_or_index: str | int) -> Episode:
        """Load and validate one episode.

        Raises:
            EpisodeError: the episode is unreadable or does not follow the schema; the
                message names the file, the episode and every problem.
        """
        return read_episode(self._group(self.name_of(name_or_index)), self.path)

    def _group(self, name: str) -> h5py.Group:
        try:
            g = self._data[name]
        except (OSError, RuntimeError, KeyError, ValueError) as exc:
            raise EpisodeError(
                [f"group unreadable (corrupt?): {exc}"], path=self.path, episode=name
            ) from None
        if not isinstance(g, h5py.Group):
            raise EpisodeError(["not a group"], path=self.path, episode=name)
        return g

    def episode_attrs(self, name_or_index: str | int) -> dict[str, Any]:
        """An episode's attributes without reading its data (scene/operator parsed), checked
        against the schema as :meth:`load` checks them (the row count against the data is
        left to :meth:`load` and :meth:`field`).

        Raises:
            EpisodeError: unreadable attributes, or ones that do not follow the schema (a
                missing ``scene``, a ``scene`` that is not a JSON object, ...).
        """
        name = self.name_of(name_or_index)
        group = self._group(name)  # names a missing or non-group episode itself
        try:
            attrs = read_episode_attrs(group)
            for k in JSON_ATTRS:
                if k in attrs:
                    attrs[k] = json.loads(attrs[k])
        except (OSError, RuntimeError, KeyError, TypeError, ValueError) as exc:
            raise EpisodeError([f"attrs unreadable: {exc}"], path=self.path, episode=name) from None
        problems = attr_problems(attrs, attrs.get("num_samples"))
        if "num_samples" not in attrs:
            problems.append("missing attr 'num_samples'")
        if problems:
            raise EpisodeError(problems, path=self.path, episode=name)
        return attrs

    def attr_values(self, key: str) -> list[Any]:
        """Attribute ``key`` of every episode, in index order (None where an episode lacks it),
        reading only that attribute (a twentieth of :meth:`episode_attrs`'s reads).

        Raises:
            EpisodeError: an episode's attributes are unreadable.
        """
        out = []
        for name in self.names:
            group = self._group(name)  # names a missing or non-group episode itself
            try:
                attrs = group.attrs
                out.append(py_attr(attrs[key]) if key in attrs else None)
            except (OSError, RuntimeError, KeyError, TypeError, ValueError) as exc:
                raise EpisodeError(
                    [f"attr {key!r} unreadable: {exc}"], path=self.path, episode=name
                ) from None
        return out

    def items(
        self, *, skip_bad: bool = False, split: str | None = None
    ) -> Iterator[tuple[str, Episode]]:
        """``(name, episode)`` in order; see :meth:`episodes`."""
        for name in self._select(split):
            try:
                ep = self.load(name)
            except EpisodeError as exc:
                if not skip_bad:
                    raise
                self._note(name, exc)
                continue
            yield name, ep

    def episodes(self, *, skip_bad: bool = False, split: str | None = None) -> Iterator[Episode]:
        """Every episode (of ``split``, if given), validated, in order.

        Args:
            skip_bad: Skip bad episodes, recording ``(name, reason)`` in :attr:`problems`,
                instead of raising.
            split: A mask name; only its episodes.

        Raises:
            EpisodeError: a bad episode, unless ``skip_bad``.
            UnknownNameError: no such split.
        """
        for _, ep in self.items(skip_bad=skip_bad, split=split):
            yield ep

    def __iter__(self) -> Iterator[Episode]:
        return self.episodes()

    def validate(self) -> list[Problem]:
        """Check every episode and the file; returns (and stores in :attr:`problems`) all problems.

        An empty list means the file is valid.
        """
        self.problems = list(self._file_problems)
        for _ in self.items(skip_bad=True):
            pass
        return list(self.problems)

    def check(self) -> None:
        """Raise unless the whole file is valid.

        Raises:
            DataFileError: naming the file and every problem.
        """
        problems = self.validate()
        if problems:
            raise file_error(self.path, "; ".join(map(str, problems)))

    # --- per-field access for training --------------------------------------------------------
    def field(
        self, name: str, *, split: str | None = None, skip_bad: bool = False
    ) -> list[np.ndarray]:
        """One per-step field of every episode, as a list of ``(num_samples, *shape)`` arrays.

        Reads only that dataset of each episode and checks its length (against ``num_samples``)
        and, for schema fields, dtype, shape and finiteness. Episodes without the field (an
        optional one) are errors unless ``skip_bad``.

        Raises:
            EpisodeError: a missing or bad dataset, unless ``skip_bad``.
        """
        return [a for _, a in self._field_items(name, split, skip_bad)]

    def concatenated(
        self, name: str, *, split: str | None = None, skip_bad: bool = False
    ) -> tuple[np.ndarray, np.ndarray]:
        """All steps of a field stacked, with episode boundaries.

        Returns:
            ``(values, offsets)``: values ``(sum of lengths, *shape)``; episode i is
            ``values[offsets[i]:offsets[i + 1]]`` (offsets has one more entry than episodes).
        """
        arrays = self.field(name, split=split, skip_bad=skip_bad)
        offsets = np.concatenate([[0], np.cumsum([len(a) for a in arrays])]).astype(np.int64)
        if not arrays:
            spec = STEP_FIELDS.get(name)
            shape = spec.shape if spec else ()
            return np.zeros((0, *shape), spec.dtype if spec else float), offsets
        return np.concatenate(arrays), offsets

    def padded(
        self,
        name: str,
        *,
        split: str | None = None,
        skip_bad: bool = False,
        pad_value: float = 0,
    ) -> tuple[np.ndarray, np.ndarray]:
        """A field of every episode padded to the longest episode.

        Returns:
            ``(values, lengths)``: values ``(episodes, max length, *shape)`` filled with
            ``pad_value`` past each episode's end; lengths ``(episodes,)`` [steps].
        """
        arrays = self.field(name, split=split, skip_bad=skip_bad)
        lengths = np.array([len(a) for a in arrays], dtype=np.int64)
        if not arrays:
            return np.zeros((0, 0)), lengths
        out = np.full(
            (len(arrays), int(lengths.max()), *arrays[0].shape[1:]),
            pad_value,
            dtype=arrays[0].dtype,
        )
        for i, a in enumerate(arrays):
            out[i, : len(a)] = a
        return out, lengths

    def _field_items(
        self, field: str, split: str | None, skip_bad: bool
    ) -> Iterator[tuple[str, np.ndarray]]:
        for name in self._select(split):
            try:
                yield name, self._read_field(name, field)
            except EpisodeError as exc:
                if not skip_bad:
                    raise
                self._note(name, exc)

    def _read_field(self, name: str, field: str) -> np.ndarray:
        g = self._group(name)
        try:
            if field not in g:
                raise EpisodeError([f"no dataset {field!r}"], path=self.path, episode=name)
            n = int(g.attrs["num_samples"])
            obj = g[field]
            wrong = row_problem(field, obj, n) if isinstance(obj, h5py.Dataset) else None
            if wrong:
                raise EpisodeError([wrong], path=self.path, episode=name)
            a = obj[()]
        except EpisodeError:
            raise  # already says what is wrong (a DataFileError is also a ValueError)
        except (OSError, RuntimeError, KeyError, TypeError, ValueError) as exc:
            raise EpisodeError(
                [f"dataset {field!r} unreadable (corrupt?): {exc}"], path=self.path, episode=name
            ) from None
        problems = field_problems(field, a, n)
        if problems:
            raise EpisodeError(problems, path=self.path, episode=name)
        return a

    def _select(self, split: str | None) -> list[str]:
        if split is None:
            return list(self.names)
        if split not in self._masks:
            raise UnknownNameError("split", split, self._masks)
        known = set(self.names)
        return [n for n in self._masks[split] if n in known]

    def _note(self, name: str, exc: EpisodeError) -> None:
        for reason in exc.problems:
            self.problems.append(Problem(name, reason))

    # --- lifetime -----------------------------------------------------------------------------
    def close(self) -> None:
        """Close the HDF5 file."""
        self._f.close()

    def __enter__(self) -> EpisodeFile:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"EpisodeFile({str(self.path)!r}, episodes={len(self)}, total={self.total})"
