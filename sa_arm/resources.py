"""Where the shipped assets are: scene sets, checkpoints and the generated Baxter MJCF."""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path


def asset_dir() -> Path:
    """The shipped ``assets/`` folder, installed as the package ``sa_arm.assets``.

    The installed package when it imports. Otherwise the ``assets/`` folder beside the
    ``sa_arm`` being run: a source checkout that shadows the installed package, as in worker
    processes started from the repository root after ``pip install .``, where ``sa_arm.assets``
    is only a mapping in ``pyproject.toml``.
    """
    try:
        return Path(str(files("sa_arm.assets")))
    except ModuleNotFoundError:
        return Path(__file__).resolve().parents[1] / "assets"
