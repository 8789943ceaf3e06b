"""Registration of the shared-control modes built on the shared policy.

- ``linear-timid``, ``linear-aggressive``, ``margin-gate``, ``geometric-handcrafted``: the
  hand-crafted arbiters of :mod:`sa_arm.policy.arbiters`.
- ``learned``: the learned arbiter (geometric blend, the paper's) of the final aggregation round
  (``arbitration_<scenes>.pt``); ``learned@R``: the model after round ``R``
  (``arbitration_<scenes>_r<R>.pt``; ``R = 0`` is the model pretrained on direct control).
- ``learned-linear``, ``learned-linear@R``: the same, trained for the linear blend (beyond the
  paper; ``arbitration_<scenes>_linear[_r<R>].pt``).

Each uses the default intent and motion checkpoints of the scene family (see
:mod:`sa_arm.policy.defaults`), or the ``--intent`` / ``--motion`` / ``--arbitration`` overrides.
A learned arbiter is refused if the intent grid or the motion obstacle encoding it was trained
with differ from those in use. If only the weights differ (the SHA-256 of the intent or motion
checkpoint it was aggregated with is not that of the file in use) it runs, with a warning once
per process: it was trained on another network's scores or commands. ``--arbitration`` names
one arbiter, so it is refused with ``learned@R``, which names a round of the shipped ones.
"""

from __future__ import annotations

import logging
from typing import Any

from sa_arm.constants import INTENT_GRID, MAX_OBSTACLES
from sa_arm.errors import CheckpointError, SaArmError
from sa_arm.geometry import OBSTACLE_FEATURES
from sa_arm.modes import ModeConfig, register_mode
from sa_arm.policy.arbiter_files import arbitration_path, mode_blend
from sa_arm.policy.arbiters import HANDCRAFTED
from sa_arm.policy.arbitration import ArbitrationNet
from sa_arm.policy.checkpoint import same_network
from sa_arm.policy.defaults import default_checkpoint
from sa_arm.policy.intent_predictor import IntentPredictor
from sa_arm.policy.motion import MotionPolicy
from sa_arm.policy.shared import SharedAssistance

log = logging.getLogger(__name__)


def motion_encoding() -> list[int]:
    """The obstacle encoding the motion network reads: (slots, features per slot)."""
    return [MAX_OBSTACLES, OBSTACLE_FEATURES]


def networks(config: ModeConfig) -> tuple[IntentPredictor, MotionPolicy]:
    """The default (or overridden) intent predictor and motion policy of the scene family."""
    intent = IntentPredictor.from_checkpoint(
        default_checkpoint("intent", config.scenes, config.checkpoints)
    )
    motion = MotionPolicy.from_checkpoint(
        default_checkpoint("motion", config.scenes, config.checkpoints)
    )
    return intent, motion


def check_trained_with(path: Any, trained_with: dict[str, Any], intent: IntentPredictor) -> None:
    """Refuse an arbiter trained with another intent grid or motion obstacle encoding."""
    check_recorded_encodings(path, trained_with, int(intent.grid))
    if intent.grid != INTENT_GRID:
        raise CheckpointError(f"intent grid {intent.grid} differs from the package's {INTENT_GRID}")


def check_recorded_encodings(path: Any, trained_with: dict[str, Any], grid: int) -> None:
    """Refuse an arbiter whose recorded intent grid is not ``grid``, or whose recorded motion
    obstacle encoding is not this package's (arbiters that record neither pass)."""
    recorded = trained_with.get("intent_grid")
    if recorded is not None and int(recorded) != grid:
        raise CheckpointError(
            f"{path}: arbiter trained with a {recorded} x {recorded} intent grid, the intent "
            f"model in use has {grid} x {grid}"
        )
    enc = trained_with.get("motion_encoding")
    if enc is not None and list(enc) != motion_encoding():
        raise CheckpointError(
            f"{path}: arbiter trained with motion obstacle encoding {enc}, this package uses "
            f"{motion_encoding()}"
        )


_WARNED: set[tuple[str, str, str]] = set()


def warn_if_trained_with_other_weights(
    path: Any, trained_with: dict[str, Any], checkpoints: dict[str, Any]
) -> list[str]:
    """Warn (once per process and file pair) if the arbiter at ``path`` was aggregated with
    another intent or motion checkpoint than ``checkpoints`` ({"intent": path, "motion":
    path}); returns the networks that differ. Arbiters without recorded hashes pass."""
    differ = []
    for network, file in checkpoints.items():
        recorded = trained_with.get(f"{network}_hash")
        if recorded is None or same_network(file, recorded):
            continue
        differ.append(network)
        key = (str(path), network, str(file))
        if key not in _WARNED:
            _WARNED.add(key)
            log.warning(
                "%s: arbiter aggregated with another %s checkpoint (sha256 %s...) than %s; "
                "re-aggregate it on this one (sa-arm aggregate --%s %s)",
                path,
                network,
                str(recorded)[:12],
                file,
                network,
                file,
            )
    return differ


def warn_if_trained_on(config: ModeConfig, learned: list[str], evaluated: str) -> list[str]:
    """Warn (once per process and file) for each learned mode whose arbiter was aggregated on
    shared-control episodes of someone among ``evaluated`` (a split or a participant's name),
    e.g. a per-user arbiter (``sa-arm aggregate --participants H03``) evaluated on
    ``heldout``; returns those modes. Its figures on them are training-set figures, not
    held-out ones. An arbiter recording no ``participants`` counts as ``train``."""
    from sa_arm.operators.population import participants_of

    people = {p.name for p in participants_of(evaluated)}
    leaking = []
    for name in dict.fromkeys(learned):
        path = arbitration_path(config, name)
        _, trained_with = ArbitrationNet.load(path)
        split = str(trained_with.get("participants", "train"))
        try:
            trained_on = {p.name for p in participants_of(split)}
        except SaArmError:  # a name this version does not know: nobody evaluated here
            continue
        both = sorted(people & trained_on)
        if not both:
            continue
        leaking.append(name)
        key = (str(path), "participants", evaluated)
        if key not in _WARNED:
            _WARNED.add(key)
            shown = ", ".join(both[:5]) + (" ..." if len(both) > 5 else "")
            log.warning(
                "%s: mode %s's arbiter was aggregated on episodes of %s (participants %r), "
                "who are evaluated here: its figures for them are not held-out",
                path,
                name,
                shown,
                split,
            )
    return leaking


def _handcrafted(config: ModeConfig, name: str) -> SharedAssistance:
    intent, motion = networks(config)
    return SharedAssistance(intent, motion, HANDCRAFTED[name], rescue=config.rescue)


def checked_arbiter(
    config: ModeConfig, name: str, intent: IntentPredictor
) -> tuple[Any, ArbitrationNet, dict[str, Any], str]:
    """``(path, net, trained_with, blend)`` of learned mode ``name``'s arbiter, checked against
    ``intent`` (grid, recorded encodings) and the mode's blend.

    Raises:
        CheckpointError: a missing or mismatched arbiter, naming the file and the mismatch.
    """
    path = arbitration_path(config, name)
    net, trained_with = ArbitrationNet.load(path)
    check_trained_with(path, trained_with, intent)
    blend, expected = trained_with.get("blend", "geometric"), mode_blend(name)
    if blend != expected:
        # alpha means another thing under the other blend: the mode name would mislabel it
        raise CheckpointError(
            f"{path}: arbiter trained for the {blend} blend, mode {name!r} uses the "
            f"{expected} blend (learned: geometric, learned-linear: linear; an --arbitration "
            f"file serves the learned modes of its own blend: list only those in --modes)"
        )
    return path, net, trained_with, blend


def preflight_networks(config: ModeConfig, learned: list[str]) -> None:
    """Load and check every network a run will use (intent, motion, the arbiter of each of the
    ``learned`` modes) before its first episode, so a bad checkpoint costs no rollout.

    Raises:
        CheckpointError: the first unreadable or mismatched checkpoint, named.
    """
    intent, _ = networks(config)
    for name in dict.fromkeys(learned):
        checked_arbiter(config, name, intent)


def _learned(config: ModeConfig, name: str) -> SharedAssistance:
    intent, motion = networks(config)
    path, net, trained_with, blend = checked_arbiter(config, name, intent)
    warn_if_trained_with_other_weights(
        path,
        trained_with,
        {n: default_checkpoint(n, config.scenes, config.checkpoints) for n in ("intent", "motion")},
    )
    return SharedAssistance(intent, motion, net, blend=blend, rescue=config.rescue)


for _name in HANDCRAFTED:
    register_mode(_name, _handcrafted)
register_mode("learned", _learned)
register_mode("learned-linear", _learned)
