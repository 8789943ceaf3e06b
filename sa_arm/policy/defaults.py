"""Where the shipped default checkpoints are, per network and scene family.

``assets/checkpoints/`` holds the networks that ``training/`` reproduces:

| network | open scenes | obstacle scenes |
|---|---|---|
| motion | ``motion_open.pt`` | ``motion_obstacles.pt`` |
| intent | ``intent.pt`` | ``intent.pt`` (trained on open only, as in the paper's E1) |
| arbitration | ``arbitration_open.pt`` | ``arbitration_obstacles.pt`` |
"""

from __future__ import annotations

from pathlib import Path

from sa_arm.errors import CheckpointError
from sa_arm.resources import asset_dir

DEFAULTS: dict[str, dict[str, str]] = {
    "motion": {"open": "motion_open.pt", "obstacles": "motion_obstacles.pt"},
    "intent": {"open": "intent.pt", "obstacles": "intent.pt"},
    "arbitration": {"open": "arbitration_open.pt", "obstacles": "arbitration_obstacles.pt"},
}


def checkpoint_dir() -> Path:
    """The shipped checkpoint folder (``assets/checkpoints``)."""
    return asset_dir() / "checkpoints"


def default_checkpoint(network: str, scenes: str, overrides: dict[str, str] | None = None) -> Path:
    """Path of the checkpoint ``network`` uses in ``scenes`` (an override wins).

    Raises:
        CheckpointError: the file does not exist (names it, and how to make it).
    """
    if overrides and overrides.get(network):
        path = Path(overrides[network])
    else:
        if network not in DEFAULTS:
            raise CheckpointError(f"no default checkpoint for network {network!r}")
        path = checkpoint_dir() / DEFAULTS[network].get(scenes, DEFAULTS[network]["open"])
    if not path.exists():
        if overrides and overrides.get(network):
            raise CheckpointError(f"--{network} {path}: no such checkpoint file")
        raise CheckpointError(
            f"{network} checkpoint {path} is missing; train it with the recipe in training/ "
            f"or pass --{network} PATH"
        )
    return path
