"""A dataset whose header declares another row count than its episode's ``num_samples`` is
named as such before its data is read (a corrupt header may declare petabytes)."""

from __future__ import annotations

from pathlib import Path

import h5py
import pytest
from _data_writer_proc import make_episode

from sa_arm.cli import main
from sa_arm.data import EpisodeError, EpisodeFile, write_episodes

STEPS = 20
HUGE = 10**15  # rows: 16 PB of float64 pairs, never allocatable


@pytest.fixture
def declared_huge(tmp_path: Path) -> Path:
    path = tmp_path / "episodes.h5"
    write_episodes(path, [make_episode(0, STEPS), make_episode(1, STEPS)], {"world": "planar"})
    with h5py.File(path, "r+") as f:  # as a corrupted header would declare it
        g = f["data/demo_1"]
        dtype = g["a_u"].dtype
        del g["a_u"]
        g.create_dataset("a_u", shape=(HUGE, 2), dtype=dtype, chunks=(1000, 2))
    return path


def test_load_field_and_validate_name_the_declared_rows(declared_huge: Path) -> None:
    expected = f"field 'a_u': {HUGE} rows, expected {STEPS} (num_samples)"
    with EpisodeFile(declared_huge) as f:
        assert f.load(0) == make_episode(0, STEPS)  # the intact episode still reads
        with pytest.raises(EpisodeError) as info:
            f.load(1)
        assert info.value.problems == [expected]
        with pytest.raises(EpisodeError) as info:
            f.field("a_u")
        assert info.value.problems == [expected] and info.value.episode == "demo_1"
        assert [str(p) for p in f.validate()] == [f"demo_1: {expected}"]
        assert len(f.field("a_u", skip_bad=True)) == 1


def test_replay_exits_2_naming_the_file(
    declared_huge: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    html = tmp_path / "r.html"
    assert main(["replay", str(declared_huge), "--episode", "1", "--html", str(html)]) == 2
    err = capsys.readouterr().err
    assert f"{declared_huge}: episode demo_1: field 'a_u': {HUGE} rows" in err
    assert not html.exists()


def test_an_episode_that_is_not_a_group_is_named_once(tmp_path: Path) -> None:
    path = tmp_path / "episodes.h5"
    write_episodes(path, [make_episode(0, STEPS)], {"world": "planar"})
    with h5py.File(path, "r+") as f:  # as another tool might lay it out
        f["data/demo_1"] = [1.0, 2.0]
    with EpisodeFile(path) as f:
        for read in (lambda: f.attr_values("mode"), lambda: f.episode_attrs(1)):
            with pytest.raises(EpisodeError) as info:
                read()
            assert str(info.value) == f"{path}: episode demo_1: not a group"


def test_a_mask_declaring_more_names_than_episodes_is_refused_unread(tmp_path: Path) -> None:
    from sa_arm.errors import DataFileError

    path = tmp_path / "episodes.h5"
    episodes = [make_episode(0, STEPS), make_episode(1, STEPS)]
    write_episodes(path, episodes, {"world": "planar"}, masks={"T01": ["demo_0"]})
    with h5py.File(path, "r+") as f:  # as a corrupted header would declare it
        dtype = f["mask/T01"].dtype
        del f["mask/T01"]
        f["mask"].create_dataset("T01", shape=(HUGE,), dtype=dtype, chunks=(1000,))
    with pytest.raises(DataFileError) as info:
        EpisodeFile(path)
    assert str(info.value) == (
        f"{path}: /mask/T01 declares {HUGE} names, the file has 2 episodes (corrupt?)"
    )
