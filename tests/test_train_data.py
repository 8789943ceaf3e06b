"""``train intent`` on an episode file with no episodes says so, naming the file."""

from __future__ import annotations

from pathlib import Path

import pytest

from sa_arm.cli import main
from sa_arm.data import write_episodes
from sa_arm.policy.intent_data import load_sequences


@pytest.fixture
def empty(tmp_path: Path) -> Path:
    path = tmp_path / "empty.h5"
    write_episodes(path, [], {"world": "planar", "scenes": "open"})  # a valid file, 0 episodes
    return path


def test_load_sequences_names_an_empty_file(empty: Path) -> None:
    with pytest.raises(ValueError, match=rf"{empty}: holds no episodes"):
        load_sequences(empty)


def test_train_intent_on_an_empty_data_file_exits_2_naming_it(
    empty: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "intent.pt"
    assert main(["train", "intent", "--data", str(empty), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"--data {empty}: holds no episodes" in err
    assert not out.exists()
