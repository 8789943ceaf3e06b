"""Writing through a symbolic link updates the file it points to and keeps the link."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest
import torch
from _data_writer_proc import ENV_ARGS, make_episode

from sa_arm.atomic import write_text
from sa_arm.data import EpisodeFile, EpisodeWriter, WriterBusyError
from sa_arm.policy.checkpoint import load_checkpoint, save_checkpoint

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="symlinks need privileges")


def _link(tmp_path: Path, name: str) -> tuple[Path, Path]:
    real = tmp_path / "disk" / name
    real.parent.mkdir()
    link = tmp_path / name
    link.symlink_to(real)
    return real, link


def test_episodes_appended_through_a_link_land_in_its_file(tmp_path: Path) -> None:
    real, link = _link(tmp_path, "episodes.h5")
    with EpisodeWriter(real, ENV_ARGS) as w:
        w.extend(make_episode(i, 10) for i in range(2))
    with EpisodeWriter(link, ENV_ARGS) as w:  # a resumed run given the link
        w.extend(make_episode(i, 10) for i in range(2, 5))
    assert os.path.islink(link) and os.readlink(link) == str(real)
    with EpisodeFile(real) as f:
        assert len(f) == 5 and f.validate() == []
    assert sorted(p.name for p in link.parent.iterdir()) == ["disk", "episodes.h5"]


def test_a_link_and_its_file_share_one_writer_lock(tmp_path: Path) -> None:
    real, link = _link(tmp_path, "episodes.h5")
    with EpisodeWriter(real, ENV_ARGS), pytest.raises(WriterBusyError):
        EpisodeWriter(link, ENV_ARGS)


def test_a_checkpoint_and_a_text_file_saved_through_a_link(tmp_path: Path) -> None:
    real, link = _link(tmp_path, "net.pt")
    save_checkpoint(link, "motion", {}, {"w": torch.ones(2)})
    assert os.path.islink(link)
    assert load_checkpoint(real, "motion").state_dict["w"].tolist() == [1.0, 1.0]
    text_real = real.with_name("table.md")
    text_link = tmp_path / "table.md"
    text_link.symlink_to(text_real)
    write_text(text_link, "| a |\n")
    assert os.path.islink(text_link) and text_real.read_text() == "| a |\n"
