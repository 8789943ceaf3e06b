"""The field's standard operator corruptions, as wrappers around any operator.

- **laggy** (``laggy:P``): with probability ``P`` per step the command is the previous step's
  command again (a dropped or late input, as with a laggy interface). The operator underneath
  still acts on every step (its own command is dropped, not delayed), and the grasp button is
  left as the person pressed it.
- **noisy** (``noisy:EPS``): with probability ``EPS`` per step the command is replaced by a
  random one: a uniformly random direction at a speed uniform in [0, MAX_SPEED] (epsilon-random
  inputs, as in Reddy, Dragan & Levine 2018). The grasp button is left as the person pressed it.

Each wrapper draws its randomness per episode from the episode seed, so episodes stay
bit-identical across batches and backends. The wrappers take the batched form
(:class:`OperatorBatch`: ``reset(scenes, seeds)``); the rollouts corrupt a single-episode
:class:`Operator` (a plug-in) as ``BatchOfOperators([op, ...])``, which is how to wrap one.

The stream of one wrapper is ``default_rng([seed, STREAM])``, the same for both kinds: a
``laggy`` and a ``noisy`` run of the same episodes use common random numbers. Wrappers can be
stacked (``corrupt(corrupt(op, "laggy:0.2"), "noisy:0.1")``); each layer then appends its depth
to the key, so no two layers share draws.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from sa_arm.constants import MAX_SPEED, MAX_STEPS
from sa_arm.errors import UnknownNameError
from sa_arm.operators.base import OperatorBatch, accepts
from sa_arm.scene import Scene
from sa_arm.worlds.base import PlanarView

CORRUPTIONS = ("laggy", "noisy")

STREAM = 0xC5
"""Key of the corruption streams beside the episode seed (the operator model's own streams
use other keys)."""


class _Corrupted:
    """Shared machinery: per-row uniform streams drawn at reset.

    Args:
        inner: The operators corrupted.
        probability: Per-step probability of the corruption [-], in [0, 1].
        max_steps: Steps the streams are drawn for; a longer episode reuses them cyclically.
    """

    kind = ""

    def __init__(
        self, inner: OperatorBatch, probability: float, max_steps: int = MAX_STEPS
    ) -> None:
        if not 0.0 <= probability <= 1.0:
            raise ValueError(f"{self.kind}: probability must be in [0, 1], got {probability}")
        if not accepts(getattr(inner, "reset", None), 2):
            raise TypeError(
                f"{self.kind}: {type(inner).__name__} is not an OperatorBatch (reset(scenes, "
                "seeds)); wrap a single-episode operator as "
                "sa_arm.operators.base.BatchOfOperators([op])"
            )
        self.inner = inner
        self.probability = float(probability)
        self.max_steps = max_steps
        self.depth: int = inner.depth + 1 if isinstance(inner, _Corrupted) else 0
        """Number of corruption wrappers inside this one (0 for a corruption of a person)."""

    def reset(self, scenes: Sequence[Scene], seeds: Sequence[int]) -> None:
        self.inner.reset(scenes, seeds)
        n, T = len(seeds), self.max_steps + 1
        self.u = np.empty((n, T, 3))
        layer = [self.depth] if self.depth else []
        for i, seed in enumerate(seeds):
            self.u[i] = np.random.default_rng([int(seed), STREAM, *layer]).random((T, 3))
        self.t = 0
        self.last = np.zeros((n, 2))

    def describe(self, i: int) -> dict[str, Any]:
        fn = getattr(self.inner, "describe", None)
        base = dict(fn(i)) if callable(fn) else {}
        return {**base, "corruption": self.kind, "corruption_probability": self.probability}

    def act(self, view: PlanarView) -> tuple[np.ndarray, np.ndarray]:
        vel, grasp = self.inner.act(view)
        u = self.u[:, self.t % self.u.shape[1]]  # cyclic past ``max_steps``: never frozen
        self.t += 1
        vel = self._corrupt(np.asarray(vel, dtype=float), u)
        self.last = vel
        return vel, grasp

    def _corrupt(self, vel: np.ndarray, u: np.ndarray) -> np.ndarray:
        raise NotImplementedError


class Laggy(_Corrupted):
    """Repeat the previous command with probability ``probability`` per step."""

    kind = "laggy"

    def _corrupt(self, vel: np.ndarray, u: np.ndarray) -> np.ndarray:
        repeat = u[:, 0] < self.probability
        return np.where(repeat[:, None], self.last, vel)


class Noisy(_Corrupted):
    """Replace the command by a random one with probability ``probability`` per step."""

    kind = "noisy"

    def _corrupt(self, vel: np.ndarray, u: np.ndarray) -> np.ndarray:
        random = u[:, 0] < self.probability
        angle = 2.0 * np.pi * u[:, 1]
        speed = MAX_SPEED * u[:, 2]
        rand = np.stack([np.cos(angle), np.sin(angle)], axis=-1) * speed[:, None]
        return np.where(random[:, None], rand, vel)


def parse_corruption(spec: str) -> tuple[type[_Corrupted], float]:
    """The wrapper class and probability of a spec ``laggy:P`` or ``noisy:EPS``.

    Raises:
        UnknownNameError: an unknown corruption.
        ValueError: no number after the colon, or a probability outside [0, 1].
    """
    kind, _, value = spec.partition(":")
    classes: dict[str, type[_Corrupted]] = {"laggy": Laggy, "noisy": Noisy}
    if kind not in classes:
        raise UnknownNameError("corruption", kind, CORRUPTIONS)
    try:
        p = float(value)
    except ValueError:
        raise ValueError(f"corruption {spec!r}: expected '{kind}:PROBABILITY'") from None
    if not 0.0 <= p <= 1.0:
        raise ValueError(f"{kind}: probability must be in [0, 1], got {p}")
    return classes[kind], p


def corrupt(inner: OperatorBatch, spec: str) -> OperatorBatch:
    """Wrap ``inner`` by a corruption spec ``laggy:P`` or ``noisy:EPS`` (see
    :func:`parse_corruption`)."""
    cls, p = parse_corruption(spec)
    return cls(inner, p)
