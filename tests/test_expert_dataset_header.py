"""An expert dataset whose header declares an impossible number of rows is refused before its
data is read (it made load_expert_dataset, and so ``sa-arm train motion``, die in numpy's
MemoryError: 10**15 rows of float64 pairs are 14 PiB)."""

from __future__ import annotations

import shutil
from pathlib import Path

import h5py
import pytest

from sa_arm.cli import main
from sa_arm.errors import DataFileError
from sa_arm.expert import ExpertDatasetConfig, generate_expert_dataset, load_expert_dataset

N = 4  # trajectories written
HUGE = 10**15  # rows a corrupt header declares


@pytest.fixture(scope="module")
def written(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("expert") / "open.h5"
    cfg = ExpertDatasetConfig(
        trajectories=N, out=str(out), seed=3, per_scene=2, backend="serial", progress=False
    )
    generate_expert_dataset(cfg)
    return out


def _declared_huge(src: Path, dst: Path, name: str) -> Path:
    """A copy of ``src`` whose dataset ``name`` declares HUGE rows (chunked, nothing stored)."""
    shutil.copy(src, dst)
    with h5py.File(dst, "r+") as f:
        d = f[name]
        dtype, rest = d.dtype, d.shape[1:]
        del f[name]
        f.create_dataset(name, shape=(HUGE, *rest), dtype=dtype, chunks=(1, *rest))
    return dst


@pytest.mark.parametrize("name", ["goals", "positions", "cost", "converged"])
def test_a_per_trajectory_dataset_declaring_huge_rows_is_named(
    written: Path, tmp_path: Path, name: str
) -> None:
    bad = _declared_huge(written, tmp_path / "bad.h5", name)
    with pytest.raises(DataFileError, match=rf"dataset '{name}' has shape \({HUGE},.*\({N},"):
        load_expert_dataset(bad)


def test_scenes_declaring_more_rows_than_stored_is_named(written: Path, tmp_path: Path) -> None:
    assert len(load_expert_dataset(written).scenes) == N // 2  # the intact file reads
    bad = _declared_huge(written, tmp_path / "bad.h5", "scenes")
    with pytest.raises(DataFileError, match=rf"'scenes' declares {HUGE} rows but stores 0 bytes"):
        load_expert_dataset(bad)


def test_train_motion_exits_2_naming_the_file(
    written: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = _declared_huge(written, tmp_path / "bad.h5", "positions")
    out = tmp_path / "m.pt"
    assert main(["train", "motion", "--data", str(bad), "--out", str(out), "--epochs", "1"]) == 2
    assert f"{bad}: dataset 'positions' has shape ({HUGE}, " in capsys.readouterr().err
    assert not out.exists()


def test_a_directory_an_empty_and_a_text_file_are_named(tmp_path: Path) -> None:
    """``--data`` given a folder said 'not an HDF5 file ([Errno 21] Unable to synchronously
    open file (file read failed: time = ...' over two lines; an empty file 'file signature not
    found'."""
    empty = tmp_path / "empty.h5"
    empty.touch()
    text = tmp_path / "text.h5"
    text.write_text("positions,velocities\n")
    for path, what in [
        (tmp_path, "a directory, not an expert dataset"),
        (empty, r"an empty file \(0 bytes\), not an expert dataset"),
        (text, "not an HDF5 file"),
    ]:
        with pytest.raises(DataFileError, match=rf"^{tmp_path}.*: {what}"):
            load_expert_dataset(path)
