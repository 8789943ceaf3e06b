"""``IntentPredictor.step``'s ``held`` must be whole object indices (-1: none held).

It was cast to int (measured): a held index of 1.7 ran as object 1 with no error; ``[nan]``
was refused as "held: expected shape (1,), got (1,)", ``[inf]`` raised a bare OverflowError,
and a NaN array became -9223372036854775808 ("expected -1 (none) or 0..3, got
[-9223372036854775808]").
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from sa_arm.errors import InvalidCommandError
from sa_arm.policy.intent import IntentNet, IntentNetConfig
from sa_arm.policy.intent_predictor import IntentPredictor

OBJECTS = np.array([[[0.1, 0.3], [0.3, 0.1], [0.2, 0.2], [0.3, 0.3]]])
"""One layout of the 4 objects [m]."""


def _predictor() -> IntentPredictor:
    torch.manual_seed(0)
    pred = IntentPredictor(IntentNet(IntentNetConfig(hidden=8, channels=(4, 3))).eval())
    pred.reset(1)
    return pred


def _step(pred: IntentPredictor, held: object) -> None:
    z = np.full((1, 2), 0.1)
    pred.step(z, z, z, OBJECTS, z, None, held)


@pytest.mark.parametrize("held", [1.7, math.nan, math.inf])
def test_a_held_index_that_is_no_whole_number_is_refused(held: float) -> None:
    with pytest.raises(InvalidCommandError, match=r"held: expected whole numbers, got \["):
        _step(_predictor(), [held])


@pytest.mark.parametrize("held", [-1, 0, 3, np.int8(2), 2.0])
def test_whole_indices_of_any_dtype_run(held: object) -> None:
    _step(_predictor(), [held])
