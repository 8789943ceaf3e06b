"""Where the learned modes' arbiters live: file names of the shipped rounds and overrides.

Kept apart from :mod:`sa_arm.policy.shared_modes` so that resolving a path (e.g. to refuse a
missing checkpoint before a run starts, :func:`sa_arm.modes.preflight_modes`) imports no
network code.
"""

from __future__ import annotations

import re
from typing import TYPE_CHECKING, Any

from sa_arm.errors import CheckpointError
from sa_arm.policy.defaults import checkpoint_dir, default_checkpoint

if TYPE_CHECKING:
    from sa_arm.modes import ModeConfig

_ROUND = re.compile(r"^(learned(?:-linear)?)@(\d+)$")


def arbitration_stem(scenes: str, blend: str) -> str:
    """File stem of the shipped arbiters: ``arbitration_<scenes>[_linear]``."""
    return f"arbitration_{scenes}" + ("_linear" if blend == "linear" else "")


def mode_blend(name: str) -> str:
    """The blend of a learned mode: ``linear`` for ``learned-linear[@R]``, else ``geometric``."""
    m = _ROUND.match(name)
    base = m.group(1) if m else name
    return "linear" if base == "learned-linear" else "geometric"


def arbitration_path(config: ModeConfig, name: str) -> Any:
    """The arbitration checkpoint of ``learned[-linear]`` or ``learned[-linear]@R``."""
    m = _ROUND.match(name)
    if config.checkpoints.get("arbitration"):
        if m:
            raise CheckpointError(
                f"mode {name!r} names round {m.group(2)} of the shipped arbiter, and "
                f"--arbitration {config.checkpoints['arbitration']} names another checkpoint: "
                f"use mode {m.group(1)!r} with --arbitration, or drop --arbitration"
            )
        return default_checkpoint("arbitration", config.scenes, config.checkpoints)
    stem = arbitration_stem(config.scenes, mode_blend(name))
    path = checkpoint_dir() / (f"{stem}_r{int(m.group(2))}.pt" if m else f"{stem}.pt")
    if not path.exists():
        raise CheckpointError(
            f"{name}: no checkpoint {path}; run `sa-arm aggregate --install` (see training/)"
        )
    return path
