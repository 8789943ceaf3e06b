"""The live view runs an episode, renders frames off the loop, and leaves no process behind."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from sa_arm.viz.live import ViewConfig, view


def _children() -> set[int]:
    me = str(os.getpid())
    out = set()
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().split(")")[-1].split()
        except OSError:
            continue
        if fields[1] == me and fields[0] != "Z":
            out.add(int(stat.parent.name))
    return out


def test_live_planar_view_renders_and_cleans_up() -> None:
    before = _children()
    info = view(ViewConfig(world="planar", scenes="obstacles", realtime=True, hold=0, max_steps=40))
    assert info["steps"] == 40 and info["outcome"] == "timeout"
    assert info["frames"] >= 10  # ~2 s of episode at up to 30 Hz
    assert info["url"].startswith("http://127.0.0.1:")
    assert _children() == before


def test_the_live_view_takes_a_plugged_in_operator(monkeypatch) -> None:
    """``--operator module:factory`` means the same as for evaluate: the user's model runs."""
    monkeypatch.syspath_prepend(str(Path(__file__).parent))
    from sa_arm.errors import InvalidCommandError, OperatorError
    from sa_arm.viz.live import make_operator

    assert type(make_operator("_bad_operator:factory", "H01", 3)).__name__ == "NaNOperator"
    with pytest.raises(OperatorError, match="lacks reset"):
        make_operator("_bad_operator:no_reset", "H01", 3)
    with pytest.raises(InvalidCommandError, match="NaN"):
        view(ViewConfig(operator="_bad_operator:factory", realtime=False, hold=0, max_steps=5))
