"""An output never replaces a file of another kind: an episode file, another network."""

from __future__ import annotations

import hashlib
from pathlib import Path

import h5py
import numpy as np
import pytest
import torch

from sa_arm.cli import main
from sa_arm.errors import CheckpointError
from sa_arm.policy.checkpoint import load_checkpoint, save_checkpoint


def _md5(path: Path) -> str:
    return hashlib.md5(path.read_bytes()).hexdigest()


def _hdf5(path: Path) -> Path:
    with h5py.File(path, "w") as f:  # written by h5py directly, as another tool would
        f["x"] = np.arange(10.0)
    return path


def _checkpoint(path: Path, kind: str) -> Path:
    save_checkpoint(path, kind, {"n": 1}, {"w": torch.ones(3)})
    return path


@pytest.mark.parametrize(
    ("argv", "flag", "kind", "holds"),
    [
        (["evaluate", "--episodes", "1", "--json"], "--json", "hdf5", "an HDF5 file"),
        (["evaluate", "--episodes", "1", "--json"], "--json", "motion", "'motion' network"),
        (["train", "intent", "--epochs", "1", "--out"], "--out", "motion", "'motion' network"),
        (["train", "motion", "--epochs", "1", "--out"], "--out", "intent", "'intent' network"),
        (["train", "intent", "--epochs", "1", "--out"], "--out", "hdf5", "an HDF5 file"),
        (["expert", "--trajectories", "1", "--out"], "--out", "hdf5", "an HDF5 file"),
        (["expert", "--trajectories", "1", "--out"], "--out", "motion", "'motion' network"),
    ],
)
def test_cli_refuses_before_any_work_and_keeps_the_file(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    argv: list[str],
    flag: str,
    kind: str,
    holds: str,
) -> None:
    target = tmp_path / "precious"
    _hdf5(target) if kind == "hdf5" else _checkpoint(target, kind)
    before = _md5(target)
    assert main([*argv, str(target)]) == 2
    err = capsys.readouterr().err
    assert f"{flag} {target}: holds" in err and holds in err
    assert _md5(target) == before


def test_save_checkpoint_refuses_another_network_and_hdf5(tmp_path: Path) -> None:
    motion = _checkpoint(tmp_path / "motion.pt", "motion")
    data = _hdf5(tmp_path / "episodes.h5")
    sums = {p: _md5(p) for p in (motion, data)}
    for path in (motion, data):
        with pytest.raises(CheckpointError, match=r"not written: .*it would be replaced"):
            save_checkpoint(path, "intent", {"n": 1}, {"w": torch.zeros(3)})
        assert _md5(path) == sums[path]
    assert load_checkpoint(motion, "motion").state_dict["w"].tolist() == [1.0, 1.0, 1.0]


def test_the_same_network_and_files_with_nothing_to_lose_are_replaced(tmp_path: Path) -> None:
    same = _checkpoint(tmp_path / "intent.pt", "intent")
    empty = tmp_path / "empty.pt"
    empty.write_bytes(b"")
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"PK\x03\x04 truncated")  # a zip signature, unreadable: nothing to lose
    for path in (same, empty, junk):
        save_checkpoint(path, "intent", {"n": 2}, {"w": torch.full((3,), 2.0)})
        assert load_checkpoint(path, "intent").state_dict["w"].tolist() == [2.0, 2.0, 2.0]


def test_expert_regenerates_its_own_dataset_but_not_an_episode_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from sa_arm.data import write_episodes

    expert = tmp_path / "expert.h5"
    argv = ["expert", "--trajectories", "1", "--backend", "serial", "--no-progress", "--out"]
    assert main([*argv, str(expert)]) == 0
    assert main([*argv, str(expert), "--seed", "2"]) == 0  # the same kind: replaced
    with h5py.File(expert, "r") as f:
        assert f.attrs["format"] == "sa_arm.expert"
    episodes = tmp_path / "episodes.h5"
    write_episodes(episodes, [], {"world": "planar"})
    before = _md5(episodes)
    assert main([*argv, str(episodes)]) == 2
    assert f"--out {episodes}: holds an episode file (HDF5)" in capsys.readouterr().err
    assert _md5(episodes) == before
