"""Checks of a motion checkpoint's weights that torch's ``load_state_dict`` does not make.

- The input width: the features are velocity, goal - position and position (6) and
  :data:`~sa_arm.constants.MAX_OBSTACLES` obstacle slots of
  :data:`~sa_arm.geometry.OBSTACLE_FEATURES` numbers each; a checkpoint trained on another
  obstacle encoding has another width, which torch reports only as a list of size mismatches.
- The normalisation SDs: the network divides its inputs by ``in_std`` and multiplies its
  outputs by ``out_std``. Training clamps both to at least 1e-3; an SD of 0 gives NaN commands
  (input) or a command component that is always 0 (output), with no error.
"""

from __future__ import annotations

import os
from typing import Any

import torch

from sa_arm.constants import MAX_OBSTACLES
from sa_arm.errors import CheckpointError
from sa_arm.geometry import OBSTACLE_FEATURES
from sa_arm.policy.checkpoint import check_sds

WIDTH_TENSORS = ("in_mean", "in_std", "mlp.0.weight")
"""Tensors whose last dimension is the input width."""
SD_BUFFERS = ("in_std", "out_std")
"""Normalisation SDs: the input's (divided by) and the output's (multiplied by)."""


def check_motion_state(
    path: str | os.PathLike[str], state: dict[str, Any], n_features: int
) -> None:
    """Refuse a motion checkpoint's ``state`` (its state dict) of another input width than
    ``n_features`` (:data:`sa_arm.policy.motion.N_FEATURES`, 24) or with a normalisation
    SD <= 0, naming ``path`` (NaN is refused by load_checkpoint).

    Raises:
        sa_arm.errors.CheckpointError: naming the tensor and both widths, or the
            buffer and how many of its SDs are <= 0.
    """
    for name in WIDTH_TENSORS:
        t = state.get(name)
        if isinstance(t, torch.Tensor) and t.ndim >= 1 and t.shape[-1] != n_features:
            raise CheckpointError(
                f"{path}: {name!r} takes {t.shape[-1]} input features; this package's motion "
                f"network takes {n_features} (velocity, goal - position, position: 6, and "
                f"{MAX_OBSTACLES} obstacle slots of {OBSTACLE_FEATURES}, sa_arm.geometry): a "
                "network of another obstacle encoding; retrain it on this package's data"
            )
    check_sds(
        path,
        state,
        SD_BUFFERS,
        "training keeps them >= 1e-3; an input SD of 0 gives NaN commands, an output SD of 0 "
        "a command component that is always 0",
    )
