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


def _resources_at(root: Path):
    """``sa_arm/resources.py`` as if it were run from a tree at ``root``."""
    import importlib.util
    import shutil

    (root / "sa_arm").mkdir(parents=True)
    shutil.copy(resources.__file__, root / "sa_arm" / "resources.py")
    moved = root / "sa_arm" / "resources.py"
    spec = importlib.util.spec_from_file_location("moved_resources", moved)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_a_checkout_that_shadows_an_install_runs_its_own_networks(tmp_path: Path) -> None:
    """A second checkout run with ``PYTHONPATH`` (its code imported, the first one installed):
    its own ``assets/``. Before, ``sa_arm.assets`` resolved through the install, so the clone's
    code ran the installed tree's checkpoints. Without a checkout around it (an installed
    wheel's site-packages), the installed package's assets."""
    clone = tmp_path / "clone"
    (clone / "assets" / "checkpoints").mkdir(parents=True)
    (clone / "pyproject.toml").write_text("[project]\nname = 'sa-arm'\n")
    assert _resources_at(clone).asset_dir() == clone / "assets"
    site = tmp_path / "site-packages"
    (site / "assets").mkdir(parents=True)  # another package's top-level folder: not ours
    installed = _resources_at(site)
    installed.files = lambda name: tmp_path / "installed" / name  # importlib.resources.files
    assert installed.asset_dir() == tmp_path / "installed" / "sa_arm.assets"
