"""sa-arm aggregate refuses a bad configuration before it writes anything into the run folder."""

from __future__ import annotations

import json

import pytest

from sa_arm.aggregation import AggregateConfig, Aggregation
from sa_arm.errors import CheckpointError, UnknownNameError
from sa_arm.policy.defaults import checkpoint_dir


def _cfg(tmp_path, **kw) -> AggregateConfig:
    return AggregateConfig(out=str(tmp_path / "run"), **kw)


def test_an_unknown_blend_or_a_held_out_split_writes_nothing(tmp_path) -> None:
    with pytest.raises(UnknownNameError, match="unknown blend 'foo'; valid names: geometric"):
        Aggregation(_cfg(tmp_path, blend="foo"))
    with pytest.raises(ValueError, match="--participants heldout: aggregation trains on"):
        Aggregation(_cfg(tmp_path, participants="heldout"))
    # a per-user run (a held-out person's own episodes) never becomes the shared default
    with pytest.raises(ValueError, match="--install with --participants H01: the shipped"):
        Aggregation(_cfg(tmp_path, participants="H01", install=True))
    assert not (tmp_path / "run").exists()


def test_a_start_checkpoint_is_checked_under_its_own_name(tmp_path) -> None:
    bad = tmp_path / "random.pt"
    bad.write_bytes(b"\x00not a checkpoint" * 10)
    with pytest.raises(CheckpointError, match=r"random\.pt"):
        Aggregation(_cfg(tmp_path, start=str(bad)))
    geometric = checkpoint_dir() / "arbitration_open.pt"
    with pytest.raises(CheckpointError, match="trained for the geometric blend, this run uses"):
        Aggregation(_cfg(tmp_path, start=str(geometric), blend="linear"))
    assert not (tmp_path / "run").exists()
    Aggregation(
        _cfg(tmp_path, start=str(checkpoint_dir() / "arbitration_open_linear.pt"), blend="linear")
    )


def test_resuming_a_folder_under_another_configuration_is_refused(tmp_path) -> None:
    run = tmp_path / "run"
    run.mkdir()
    before = AggregateConfig(out=str(run)).__dict__
    (run / "aggregate.json").write_text(json.dumps({"config": before, "rounds": []}))
    Aggregation(_cfg(tmp_path, rounds=6, install=True))  # more rounds: a resume
    with pytest.raises(
        ValueError, match=r"scenes 'open' -> 'obstacles', blend 'geometric' -> 'linear'"
    ):
        Aggregation(_cfg(tmp_path, scenes="obstacles", blend="linear"))


def test_a_folder_holding_another_episode_file_is_refused_before_any_write(tmp_path) -> None:
    import hashlib

    from sa_arm.data import write_episodes
    from sa_arm.errors import DataFileError

    run = tmp_path / "run"
    run.mkdir()
    episodes = run / "episodes.h5"
    write_episodes(episodes, [], {"world": "planar", "scenes": "open", "operator": None})
    before = hashlib.md5(episodes.read_bytes()).hexdigest()
    with pytest.raises(DataFileError, match=r"episodes\.h5: not the episodes of an aggregation"):
        Aggregation(_cfg(tmp_path)).run()
    assert sorted(p.name for p in run.iterdir()) == ["episodes.h5"]  # no aggregate.json
    assert hashlib.md5(episodes.read_bytes()).hexdigest() == before
