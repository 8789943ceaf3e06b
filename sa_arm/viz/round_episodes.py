"""How many shared-control episodes the arbiter of an evaluated ``learned@R`` mode was trained
on, read from its checkpoint (``trained_with.shared_episodes``, written by ``sa-arm aggregate``).

The evaluate payload names the modes, not the models' training data, so Fig. 5 reads the number
from the checkpoint the mode resolves to (the shipped round checkpoints of the payload's scene
family); it is None when that cannot be known (no such checkpoint, an ``--arbitration``
override in the payload's config, or a checkpoint that does not record it), and the figure then
labels the round only, never a guessed count.
"""

from __future__ import annotations

from typing import Any

from sa_arm.errors import CheckpointError


def shared_episodes(payload: dict[str, Any], mode: str) -> int | None:
    """Shared-control episodes behind ``mode`` (``learned@R``) of an evaluate payload, or None."""
    from sa_arm.modes import ModeConfig
    from sa_arm.policy.arbiter_files import arbitration_path
    from sa_arm.policy.checkpoint import load_checkpoint

    config = payload.get("config") or {}
    if config.get("arbitration") or not config.get("scenes"):
        return None
    try:
        path = arbitration_path(ModeConfig(scenes=str(config["scenes"])), mode)
        trained = load_checkpoint(path, "arbitration").config.get("trained_with", {})
    except CheckpointError:
        return None
    n = trained.get("shared_episodes")
    return int(n) if isinstance(n, int) and not isinstance(n, bool) else None
