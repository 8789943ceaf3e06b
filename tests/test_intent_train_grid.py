"""``sa-arm train intent`` refuses a grid or workspace other than the scenes' before training.

It used to train (``--net.grid 20``, ``--net.workspace 0.5 0.4``) and write a checkpoint that
``evaluate-intent``, ``evaluate`` and ``train --init`` then all refused ("intent grid is 20 x 20
cells, the scene's is 28 x 28").
"""

from __future__ import annotations

import pytest

from sa_arm.cli import main

PAPER_GRID = 28
"""The paper's heatmap: 28 x 28 cells [cells]."""
WORKSPACE = "0.4 x 0.4 m"
"""The scenes' workspace (``sa_arm.constants.WORKSPACE_SIZE``, the README's 40 cm table)."""


@pytest.mark.parametrize(
    ("flags", "named"),
    [
        (["--net.grid", "20"], f"--net.grid 20: the scenes' intent heatmap is {PAPER_GRID} x "),
        (["--net.workspace", "0.5", "0.4"], "--net.workspace 0.5 0.4: the scenes' workspace is "),
    ],
)
def test_another_grid_or_workspace_is_refused_before_training(
    flags: list[str], named: str, tmp_path, capsys
) -> None:
    out = tmp_path / "intent.pt"
    missing = tmp_path / "no_such_episodes.h5"  # refused before the data is even opened
    argv = ["train", "intent", "--data", str(missing), "--out", str(out), "--epochs", "1"]
    assert main([*argv, "--no-progress", *flags]) == 2
    err = capsys.readouterr().err
    assert named in err and "nothing trained" in err
    if "workspace" in named:
        assert WORKSPACE in err
    assert not out.exists()
