"""The registry of shared-control modes (``--modes`` names).

A mode is built by a factory from :class:`ModeConfig` (which checkpoints to use). Subsystems
register their modes with :func:`register_mode`; :func:`build_mode` raises an error listing
the valid names for an unknown one.
"""

from __future__ import annotations

import logging
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from sa_arm.errors import CheckpointError, UnknownNameError
from sa_arm.policy.base import Assistance, Direct


@dataclass(frozen=True)
class ModeConfig:
    """Which trained networks a mode uses (None: the shipped defaults for the scene family).

    Attributes:
        scenes: Scene family the episodes run in (selects default checkpoints).
        checkpoints: Overrides, e.g. ``{"motion": "path.pt", "intent": ..., "arbitration": ...}``.
        rescue: Get the motion policy out of obstacle deadlocks
            (:mod:`sa_arm.policy.motion_rescue`; False: the network alone, as before it).
    """

    scenes: str = "open"
    checkpoints: dict[str, str] = field(default_factory=dict)
    rescue: bool = True


log = logging.getLogger(__name__)
ModeFactory = Callable[[ModeConfig, str], Assistance]
_MODES: dict[str, ModeFactory] = {}
_ROUND = re.compile(r"^(?P<base>[a-z-]+)@(?P<round>\d+)$")


def register_mode(name: str, factory: ModeFactory) -> None:
    """Register ``factory(config, name) -> Assistance`` under ``name``."""
    _MODES[name] = factory


def mode_names() -> list[str]:
    """The registered mode names, sorted (without the ``@R`` and ``+override`` forms)."""
    _load_builtin_modes()
    return sorted(_MODES)


def _split(name: str) -> tuple[str, str, bool]:
    """``(registered base, name without the override suffix, overridden)`` of a mode name."""
    from sa_arm.policy.override import SUFFIX

    overridden = name.endswith(SUFFIX)
    inner = name.removesuffix(SUFFIX)
    m = _ROUND.match(inner)
    return (m.group("base") if m else inner), inner, overridden


NETWORK_FREE = ("direct",)
"""Modes that load no network (every other mode reads the intent or motion network)."""
ROUND_MODES = ("learned", "learned-linear")
"""The modes with aggregation rounds: ``NAME@R`` is the model after round R."""
MODE_HINT = (
    "learned@R, learned-linear@R: the model of aggregation round R; any mode may end in +override"
)


def check_mode(name: str) -> str:
    """Return ``name`` if it is a known mode (``learned@R`` counts as ``learned``; any mode
    may end in ``+override``, :mod:`sa_arm.policy.override`).

    Raises:
        UnknownNameError: an unknown mode, or a round (``@R``) of a mode without rounds.
    """
    _load_builtin_modes()
    base, inner, _ = _split(name)
    if base not in _MODES:
        raise UnknownNameError("mode", name, _MODES, MODE_HINT)
    if inner != base and base not in ROUND_MODES:
        raise UnknownNameError(
            "mode", name, _MODES, f"only {' and '.join(ROUND_MODES)} have rounds (@R)"
        )
    return name


def parse_modes(modes: str) -> list[str]:
    """The mode names of a comma-separated ``--modes`` list, each checked (:func:`check_mode`).

    Raises:
        UnknownNameError: an unknown mode.
        ValueError: no mode, or one given twice (its results would overwrite each other).
    """
    parts = [m.strip() for m in modes.split(",")]
    if any(not m for m in parts) and any(parts):
        raise ValueError(f"--modes {modes!r}: an empty name between commas")
    names = [check_mode(m) for m in parts if m]
    if not names:
        raise ValueError("--modes: give at least one mode")
    twice = sorted({m for m in names if names.count(m) > 1})
    if twice:
        raise ValueError(f"--modes: {', '.join(repr(m) for m in twice)} given more than once")
    return names


def preflight_modes(names: list[str], config: ModeConfig, participants: str | None = None) -> None:
    """Refuse a missing or mismatched checkpoint of any mode before the first mode's episodes
    run; with ``participants`` (the split or name to be evaluated), also warn of a learned
    arbiter aggregated on episodes of any of them (its figures are then not held-out:
    :func:`sa_arm.policy.shared_modes.warn_if_trained_on`).

    The paths are resolved first (the intent and motion checkpoints if any mode has networks,
    the arbiter of every learned mode, ``learned@R`` included); then, if any mode has
    networks, each one is loaded and checked as building the mode would (kind, version,
    architecture, an arbiter's grid and blend: :func:`sa_arm.policy.shared_modes.
    preflight_networks`). A modes list with only ``direct`` loads nothing.

    Raises:
        CheckpointError: naming the first missing or mismatched checkpoint.
    """
    from sa_arm.policy.arbiter_files import arbitration_path
    from sa_arm.policy.defaults import default_checkpoint

    split = [_split(n) for n in names]
    uses_networks = any(base not in NETWORK_FREE for base, _, _ in split)
    if uses_networks:
        for network in ("intent", "motion"):
            default_checkpoint(network, config.scenes, config.checkpoints)
    learned = [inner for base, inner, _ in split if base in ROUND_MODES]
    for inner in learned:
        arbitration_path(config, inner)
    if uses_networks:
        from sa_arm.policy.shared_modes import preflight_networks

        preflight_networks(config, learned)
        if participants is not None:
            from sa_arm.policy.shared_modes import warn_if_trained_on

            warn_if_trained_on(config, learned, participants)


def build_mode(name: str, config: ModeConfig | None = None) -> Assistance:
    """Build the assistance policy of mode ``name``."""
    check_mode(name)
    base, inner, overridden = _split(name)
    mode = _MODES[base](config or ModeConfig(), inner)
    if overridden:
        from sa_arm.policy.override import StallOverride

        return StallOverride(mode)
    return mode


class FallbackDirect(Direct):
    """Direct control standing in for a mode that could not be built (every step flagged).

    The person keeps full authority (alpha = 0); ``AssistOutput.fallback`` is True on every
    step, so the episode records that assistance was off.
    """

    def __init__(self, name: str, reason: str) -> None:
        self.name = name
        self.reason = reason

    def step(self, obs: Any, a_u: Any) -> Any:
        out = super().step(obs, a_u)
        out.fallback[:] = True
        return out


def build_live_mode(name: str, config: ModeConfig | None = None) -> Assistance:
    """:func:`build_mode` for live loops: a missing or unreadable checkpoint falls back to
    direct control (logged) instead of stopping the loop; an unknown name still raises."""
    check_mode(name)
    try:
        return build_mode(name, config)
    except CheckpointError as exc:
        log.warning("mode %s unavailable (%s); falling back to direct control", name, exc)
        return FallbackDirect(name, str(exc))


_LOADED = False


def _load_builtin_modes() -> None:
    """Import the modules that register the built-in modes (once)."""
    global _LOADED
    if _LOADED:
        return
    _LOADED = True
    # Imported here, not at the top: these modules import this one to register themselves.
    import sa_arm.policy.autonomy
    import sa_arm.policy.ceiling
    import sa_arm.policy.shared_modes  # noqa: F401


register_mode("direct", lambda config, name: Direct())
