"""The shipped assets are found whether or not ``sa_arm.assets`` imports (a source checkout that
shadows the installed package, e.g. worker processes started from the repository root)."""

from __future__ import annotations

from pathlib import Path

import pytest

import sa_arm.resources as resources
from sa_arm.policy.defaults import DEFAULTS, checkpoint_dir
from sa_arm.scene import eval_scene_set


def _shipped(root: Path) -> set[str]:
    return {p.name for p in (root / "checkpoints").glob("*.pt")}


def test_assets_found_with_and_without_the_installed_package(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    installed = resources.asset_dir()
    assert (installed / "scenes" / "open.json").is_file()
    assert set(DEFAULTS["motion"].values()) <= _shipped(installed)

    def missing(name: str) -> None:
        raise ModuleNotFoundError(f"No module named {name!r}")

    monkeypatch.setattr(resources, "files", missing)
    checkout = resources.asset_dir()
    assert (checkout / "scenes" / "open.json").is_file()
    assert _shipped(checkout) == _shipped(installed)
    assert checkpoint_dir() == checkout / "checkpoints"
    assert len(eval_scene_set("open")) == 200
