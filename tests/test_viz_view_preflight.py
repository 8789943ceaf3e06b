"""``sa-arm view`` refuses a mode whose checkpoint is missing before serving, as evaluate does.

It used to log one line, fall back to direct control for the whole episode and exit 0 with a
summary that did not mention it.
"""

from __future__ import annotations

import pytest

from sa_arm.cli import main
from sa_arm.errors import CheckpointError

MISSING_ROUND = 999
"""An aggregation round no checkpoint exists for (the shipped rounds are single digits)."""


class _NoServer:
    """Stands in for the meshcat server: constructing it fails the test."""

    def __init__(self, *args: object, **kwargs: object) -> None:
        raise AssertionError("the meshcat server was started")


def test_view_refuses_a_missing_round_checkpoint_like_evaluate(capsys, monkeypatch) -> None:
    import sa_arm.viz.server

    monkeypatch.setattr(sa_arm.viz.server, "MeshcatServer", _NoServer)
    mode = f"learned@{MISSING_ROUND}"
    assert main(["evaluate", "--modes", mode, "--episodes", "1"]) == 2
    refused_by_evaluate = capsys.readouterr().err.strip().removeprefix("sa-arm evaluate: ")
    assert main(["view", "--mode", mode, "--max-steps", "5", "--hold", "0"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"sa-arm view: {refused_by_evaluate}"  # the same check, the same words
    assert f"{mode}: no checkpoint" in err and f"arbitration_open_r{MISSING_ROUND}.pt" in err
    assert len(err.splitlines()) == 1


def test_view_api_raises_the_checkpoint_error_before_any_episode(monkeypatch) -> None:
    import sa_arm.viz.live as live
    import sa_arm.viz.server

    monkeypatch.setattr(sa_arm.viz.server, "MeshcatServer", _NoServer)
    monkeypatch.setattr(live, "run_episode", _NoServer)
    with pytest.raises(CheckpointError, match=f"learned@{MISSING_ROUND}: no checkpoint"):
        live.view(live.ViewConfig(mode=f"learned@{MISSING_ROUND}", hold=0, max_steps=5))
