"""Errors of the episode-file layer, all :class:`sa_arm.errors.DataFileError` subclasses."""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any, NamedTuple

from sa_arm.errors import DataFileError


class Problem(NamedTuple):
    """One thing wrong with a file: ``episode`` is None for file-level problems."""

    episode: str | None
    reason: str

    def __str__(self) -> str:
        return f"{self.episode}: {self.reason}" if self.episode else self.reason


class EpisodeError(DataFileError):
    """An episode that does not follow the schema (or cannot be read).

    Attributes:
        path: The file, or None for an episode in memory.
        episode: The episode's name, or None if not known.
        problems: What is wrong, one reason per entry.
    """

    def __init__(
        self,
        problems: Sequence[str],
        *,
        path: str | os.PathLike[str] | None = None,
        episode: str | None = None,
    ) -> None:
        self.path = None if path is None else os.fspath(path)
        self.episode = episode
        self.problems = list(problems)
        where = " ".join(
            p for p in (self.path and f"{self.path}:", episode and f"episode {episode}:") if p
        )
        super().__init__(f"{where or 'episode:'} " + "; ".join(self.problems))

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        # so that it crosses a process pool intact (the default pickles only the message)
        return (_episode_error, (type(self), self.problems, self.path, self.episode))


def _episode_error(
    cls: type[EpisodeError], problems: list[str], path: str | None, episode: str | None
) -> EpisodeError:
    return cls(problems, path=path, episode=episode)


class EnvArgsMismatchError(DataFileError):
    """Appending to a file recorded with other ``env_args``."""


class DuplicateEpisodeError(DataFileError):
    """An episode whose key is already in the file (or already buffered)."""


class WriterBusyError(DataFileError):
    """Another writer holds the file open."""


def file_error(path: str | os.PathLike[str], reason: str) -> DataFileError:
    """A :class:`DataFileError` that names ``path``."""
    return DataFileError(f"{os.fspath(path)}: {reason}")
