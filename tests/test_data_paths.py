"""Writing an episode file into a directory that does not exist names the file and why."""

from __future__ import annotations

from pathlib import Path

import pytest

from sa_arm.data import EpisodeWriter, write_episodes
from sa_arm.errors import DataFileError


@pytest.mark.parametrize("write", ["writer", "write_episodes"])
def test_a_missing_directory_is_named_with_the_file(tmp_path: Path, write: str) -> None:
    target = tmp_path / "missing" / "episodes.h5"
    with pytest.raises(DataFileError) as info:
        if write == "writer":
            EpisodeWriter(target, {"world": "planar"})
        else:
            write_episodes(target, [], {"world": "planar"})
    message = str(info.value)
    assert message.startswith(f"{target}: cannot create its lock file")
    assert "No such file or directory" in message and str(target.parent) in message
    assert not target.parent.exists()
