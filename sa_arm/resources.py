"""Where the shipped assets are: scene sets, checkpoints and the generated Baxter MJCF."""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path


def asset_dir() -> Path:
    """The shipped ``assets/`` folder.

    In a source checkout (a ``pyproject.toml`` and an ``assets/`` folder beside the ``sa_arm``
    being run), that checkout's ``assets/``: the code and the networks it runs come from one
    tree, also when the checkout shadows another install (``PYTHONPATH=clone``, whose
    ``sa_arm.assets`` would otherwise resolve to the installed tree's checkpoints), and in
    worker processes started from the repository root after ``pip install .``, where
    ``sa_arm.assets`` is only a mapping in ``pyproject.toml``. Otherwise the installed package
    ``sa_arm.assets``.
    """
    root = Path(__file__).resolve().parents[1]
    if (root / "pyproject.toml").is_file() and (root / "assets").is_dir():
        return root / "assets"
    try:
        return Path(str(files("sa_arm.assets")))
    except ModuleNotFoundError:  # a tree without pyproject.toml whose assets did not install
        return root / "assets"
