"""A motion checkpoint of another obstacle encoding is refused naming the input width, not with
torch's list of size mismatches; one with a normalisation SD <= 0 is refused at load.

The features are velocity (2), goal - position (2), position (2) and 3 obstacle slots of 6
numbers: 24. A network trained on 4 slots (or on slots of 8) takes 30.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from sa_arm.errors import CheckpointError
from sa_arm.policy.checkpoint import load_checkpoint, save_checkpoint
from sa_arm.policy.motion import KIND, MotionNet, MotionNetConfig, MotionPolicy

WIDTH = 2 + 2 + 2 + 3 * 6  # this package's input features, counted from the encoding


def _saved(tmp_path: Path, edit: dict[str, torch.Tensor]) -> Path:
    """A small motion checkpoint with the tensors of ``edit`` replaced."""
    torch.manual_seed(0)
    ok = tmp_path / "ok.pt"
    MotionNet(MotionNetConfig(hidden=(8,))).save(ok, {}, "")
    ckpt = load_checkpoint(ok, KIND)
    state = {**ckpt.state_dict, **edit}
    bad = tmp_path / "bad.pt"
    save_checkpoint(bad, KIND, ckpt.config, state, {}, "")
    return bad


def test_a_small_checkpoint_of_this_width_loads(tmp_path: Path) -> None:
    assert MotionNet.load(_saved(tmp_path, {})).in_mean.shape == (WIDTH,)


def test_another_obstacle_encoding_is_named(tmp_path: Path) -> None:
    other = WIDTH + 6  # a fourth obstacle slot
    bad = _saved(
        tmp_path,
        {
            "in_mean": torch.zeros(other),
            "in_std": torch.ones(other),
            "mlp.0.weight": torch.zeros(8, other),
        },
    )
    message = rf"takes {other} input features; this package's motion network takes {WIDTH} "
    with pytest.raises(CheckpointError, match=message) as info:
        MotionPolicy.from_checkpoint(bad)
    assert "obstacle encoding" in str(info.value) and "size mismatch" not in str(info.value)


@pytest.mark.parametrize(("buffer", "size"), [("in_std", WIDTH), ("out_std", 2)])
@pytest.mark.parametrize("sd", [0.0, -0.5])
def test_a_normalisation_sd_that_is_not_positive_is_refused(
    tmp_path: Path, buffer: str, size: int, sd: float
) -> None:
    """An input SD of 0 divides by zero (NaN commands); an output SD of 0 zeroes a command
    component; training clamps both to >= 1e-3."""
    std = torch.ones(size)
    std[1] = sd
    with pytest.raises(CheckpointError, match=rf"normalisation '{buffer}' holds 1 SD\(s\) <= 0"):
        MotionPolicy.from_checkpoint(_saved(tmp_path, {buffer: std}))


def test_a_tiny_positive_sd_still_loads(tmp_path: Path) -> None:
    std = torch.full((2,), 1e-3)  # training's floor
    assert MotionNet.load(_saved(tmp_path, {"out_std": std})).out_std.tolist() == std.tolist()
