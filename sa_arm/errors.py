"""Exception types of sa_arm. Each names what was wrong and what was expected."""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np


class SaArmError(Exception):
    """Base class of sa_arm's own errors."""


class UnknownNameError(SaArmError, ValueError):
    """A name (scene family, mode, participant, split, world) that does not exist."""

    def __init__(self, kind: str, name: str, valid: Iterable[str], hint: str = "") -> None:
        self.kind = kind
        self.name = name
        self.valid = sorted(valid)
        self.hint = hint
        message = f"unknown {kind} {name!r}; valid names: {', '.join(self.valid)}"
        super().__init__(message + (f" ({hint})" if hint else ""))

    def __reduce__(self) -> tuple[type, tuple[str, str, list[str], str]]:
        # so that it crosses a process pool intact (the default pickles only the message)
        return (type(self), (self.kind, self.name, self.valid, self.hint))


class InvalidCommandError(SaArmError, ValueError):
    """A command of the wrong shape, or with NaN or inf in it."""


class OperatorError(SaArmError, TypeError):
    """A plugged-in operator factory that returns something other than an Operator."""


class SceneError(SaArmError, ValueError):
    """A scene or scene file that is malformed or does not fit this package's workspace."""


class DataFileError(SaArmError, ValueError):
    """An episode file that is missing, corrupt, truncated or of an unexpected layout."""


class CheckpointError(SaArmError, ValueError):
    """A checkpoint that is missing, corrupt, or of another architecture or version."""


def check_finite_vector(value: object, field: str, shape: tuple[int, ...]) -> np.ndarray:
    """Return ``value`` as a float64 array of ``shape``, or raise naming ``field``.

    Raises:
        InvalidCommandError: wrong shape, or a NaN or inf entry.
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidCommandError(f"{field}: not numeric ({exc})") from None
    if arr.shape != shape:
        raise InvalidCommandError(f"{field}: expected shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidCommandError(f"{field}: contains NaN or inf: {arr.tolist()}")
    return arr


COUNT_MINIMUM = {
    "episodes": 1,
    "transfer_episodes": 1,
    "fit_episodes": 1,
    "pretrain_episodes": 1,
    "episodes_per_round": 1,
    "rounds": 1,
    "trajectories": 1,
    "per_scene": 1,
    "epochs": 1,
    "pretrain_epochs": 1,
    "round_epochs": 1,
    "batch_size": 1,
    "repetitions": 1,
    "configurations": 1,
    "scenes": 1,
    "per_side": 2,
    "max_steps": 1,
    "threads": 0,  # 0: leave torch's default
    "workers": 1,
    "episode": 0,
    "seed": 0,
    "scene_seed": 0,
}
"""Smallest value of each count a command takes (an int field of that name in its config)."""

MAX_SEED = 2**63 - 1
"""Largest seed [-]: torch's ``manual_seed`` and HDF5's integer attributes take 64-bit signed
integers (a larger one failed after the work, when the seed was stored)."""
SEED_FIELDS = ("seed", "scene_seed")

FLOAT_RANGE: dict[str, tuple[float, bool, float, bool]] = {
    "lr": (0.0, False, math.inf, False),
    "weight_decay": (0.0, True, math.inf, False),
    "val_fraction": (0.0, False, 1.0, False),
    "target_sigma": (0.0, False, math.inf, False),
    "decode_fraction": (0.0, False, 1.0, True),
    "score_weight": (0.0, True, math.inf, False),
    "shift": (0.0, True, math.inf, False),
    "fps": (0.0, False, math.inf, False),
}
"""``(low, low included, high, high included)`` of each float a command takes (a float field of
that name in its config); every one must also be finite. Without this, ``--target-sigma 0`` or
``--lr inf`` trained a network of NaN and saved it."""


def check_counts(cfg: object) -> None:
    """Refuse a config dataclass whose counts (:data:`COUNT_MINIMUM`, seeds up to
    :data:`MAX_SEED`) or floats (:data:`FLOAT_RANGE`) are out of range.

    Without this, ``--episodes 0`` would run nothing and write a table of NaN. ``None`` (the
    default of ``workers`` and the like) is left alone; non-int fields of those names (e.g. the
    ``scenes`` family name) are not counts.

    Raises:
        ValueError: naming the flag, its smallest value and the value given.
    """
    for name, minimum in COUNT_MINIMUM.items():
        value = getattr(cfg, name, None)
        if isinstance(value, bool) or not isinstance(value, int):
            continue
        flag = "--" + name.replace("_", "-")
        if value < minimum:
            raise ValueError(f"{flag}: expected at least {minimum}, got {value}")
        if name in SEED_FIELDS and value > MAX_SEED:
            raise ValueError(f"{flag}: expected at most 2**63 - 1, got {value}")
    for name, (low, low_in, high, high_in) in FLOAT_RANGE.items():
        value = getattr(cfg, name, None)
        if isinstance(value, bool) or not isinstance(value, int | float):
            continue
        ok = math.isfinite(value) and (low <= value if low_in else low < value)
        ok = ok and (value <= high if high_in else value < high)
        if not ok:
            span = f"{'[' if low_in else '('}{low:g}, {high:g}{']' if high_in else ')'}"
            flag = "--" + name.replace("_", "-")
            raise ValueError(f"{flag}: expected a finite value in {span}, got {value!r}")
