"""``collect`` into a file recorded under other settings names the flag, before any work."""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest

from sa_arm import study
from sa_arm.cli import main
from sa_arm.data import EnvArgsMismatchError, EpisodeFile
from sa_arm.study import CollectConfig, collect


def _md5(path: Path) -> str:
    return hashlib.md5(path.read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("collect") / "open.h5"
    collect(CollectConfig(out=str(path), episodes=2, backend="serial"), progress=False)
    return path


@pytest.mark.parametrize(
    ("flag", "field", "value", "stored"),
    [
        ("--scenes", "scenes", "obstacles", "open"),
        ("--participants", "participants", "heldout", "train"),
        ("--corruption", "corruption", "noisy:0.1", "(none)"),
        ("--world", "world", "arm", "planar"),
    ],
)
def test_other_setting_is_named_and_nothing_is_run_or_written(
    recorded: Path, monkeypatch: pytest.MonkeyPatch, flag: str, field: str, value: str, stored: str
) -> None:
    before = _md5(recorded)

    def no_rollouts(*args: object, **kwargs: object) -> None:
        raise AssertionError("an episode was run before the settings were compared")

    monkeypatch.setattr(study, "run_rollouts", no_rollouts)
    monkeypatch.setattr(study, "iter_rollouts", no_rollouts)
    cfg = CollectConfig(out=str(recorded), episodes=2, backend="serial", **{field: value})
    with pytest.raises(EnvArgsMismatchError) as info:
        collect(cfg, progress=False)
    message = str(info.value)
    assert str(recorded) in message
    assert f"{flag} {stored}" in message and f"{flag} {value}" in message
    assert "behaves differently" not in message  # the code is not to blame
    assert _md5(recorded) == before


def test_cli_exit_code_2_and_the_file_still_holds_its_episodes(
    recorded: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    args = ["collect", "--out", str(recorded), "--episodes", "2", "--backend", "serial"]
    assert main([*args, "--scenes", "obstacles"]) == 2
    assert "--scenes open" in capsys.readouterr().err
    with EpisodeFile(recorded) as f:
        assert len(f) == 2 and f.validate() == []


def test_a_checkpoint_of_another_network_is_refused_before_any_episode(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from sa_arm.errors import CheckpointError
    from sa_arm.policy.checkpoint import save_checkpoint

    def no_rollouts(*args: object, **kwargs: object) -> None:
        raise AssertionError("an episode was run before the checkpoints were checked")

    monkeypatch.setattr(study, "iter_rollouts", no_rollouts)
    monkeypatch.setattr(study, "run_rollouts", no_rollouts)
    motion = tmp_path / "motion.pt"
    save_checkpoint(motion, "motion", {}, {})  # the kind is all the loader looks at first
    out = tmp_path / "learned.h5"
    cfg = CollectConfig(out=str(out), mode="learned", episodes=2, backend="serial")
    with pytest.raises(CheckpointError, match=rf"{motion}: holds the 'motion' network"):
        collect(CollectConfig(**{**cfg.__dict__, "intent": str(motion)}), progress=False)
    with pytest.raises(CheckpointError, match=rf"{motion}: holds the 'motion' network"):
        collect(CollectConfig(**{**cfg.__dict__, "arbitration": str(motion)}), progress=False)
    assert not out.exists()
