"""Populations of named simulated participants, with fixed train and held-out splits.

``population(n, seed)`` draws ``n`` distinct participants reproducibly: participant ``i`` draws
each parameter uniformly from its range in :data:`sa_arm.operators.params.PARAMETER_RANGES`
with the generator ``default_rng([seed, i])``.

Splits:

- ``train``: 19 participants (as in the paper: intent data from 19 people), seed
  :data:`TRAIN_SEED`, named ``T01`` ... ``T19``. Everything is trained on these.
- ``heldout``: 12 participants from another seed, named ``H01`` ... ``H12``. Every reported
  figure is measured on these. No network is trained, and no operator, baseline or arbiter
  parameter fitted, on them. Some design choices were compared on their figures before being
  fixed, and are checked elsewhere: the default intent model (``training/intent.md``; the
  comparison on training participants in its last section makes the same choice), the motion
  deadlock rescue (written on deadlocks of the evaluation scenes, checked on 200 fresh scenes;
  README, "Modes") and the arm's control settings (``sa_arm/worlds/arm/README.md``).
- ``all``: both.
"""

from __future__ import annotations

import functools

import numpy as np

from sa_arm.errors import UnknownNameError
from sa_arm.operators.params import PARAMETER_RANGES, ParticipantParams

TRAIN_SEED = 19
HELDOUT_SEED = 2019
N_TRAIN = 19
N_HELDOUT = 12


def population(n: int, seed: int, prefix: str = "P") -> list[ParticipantParams]:
    """``n`` reproducible, distinct participants named ``{prefix}01`` ..."""
    people = []
    for i in range(n):
        rng = np.random.default_rng([seed, i])
        values = {k: float(rng.uniform(lo, hi)) for k, (lo, hi, _) in PARAMETER_RANGES.items()}
        people.append(ParticipantParams(name=f"{prefix}{i + 1:02d}", **values))
    return people


SPLITS = ("train", "heldout", "all")


def participants(split: str) -> list[ParticipantParams]:
    """The participants of a named split (``train``, ``heldout`` or ``all``)."""
    if split == "train":
        return population(N_TRAIN, TRAIN_SEED, "T")
    if split == "heldout":
        return population(N_HELDOUT, HELDOUT_SEED, "H")
    if split == "all":
        return participants("train") + participants("heldout")
    raise UnknownNameError("participant split", split, SPLITS)


@functools.cache
def _by_name() -> dict[str, ParticipantParams]:
    """Every named participant (the parameters are frozen; built once per process: 2.6 ms)."""
    return {p.name: p for p in participants("all")}


def participant(name: str) -> ParticipantParams:
    """One participant by name (e.g. ``T03`` or ``H07``)."""
    people = _by_name()
    if name not in people:
        raise UnknownNameError("participant", name, people)
    return people[name]


def participants_of(split_or_name: str) -> list[ParticipantParams]:
    """A split's participants, or a single participant given by name (e.g. ``H03``)."""
    if split_or_name in SPLITS:
        return participants(split_or_name)
    try:
        return [participant(split_or_name)]
    except UnknownNameError as exc:
        raise UnknownNameError(
            "participant", split_or_name, exc.valid, hint=f"or a split: {', '.join(SPLITS)}"
        ) from None
