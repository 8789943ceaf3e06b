"""An operator that returns NaN: used to test that bad commands are named."""

import numpy as np

from sa_arm.operators.base import OperatorCommand


class NaNOperator:
    def __init__(self, seed: int) -> None:
        self.seed = seed

    def reset(self, scene):
        pass

    def act(self, view):
        return OperatorCommand(np.array([np.nan, 0.0]), False)


def factory(seed: int) -> NaNOperator:
    return NaNOperator(seed)


def returns_none(seed: int) -> None:
    """A factory that forgot its ``return``."""


class NoReset:
    def act(self, view):
        return OperatorCommand(np.zeros(2), False)


def no_reset(seed: int) -> NoReset:
    return NoReset()


def no_seed() -> NoReset:
    """A factory that takes no seed."""
    return NoReset()


class Raises:
    """An operator with a bug: ``act`` raises."""

    def reset(self, scene):
        pass

    def act(self, view):
        raise ValueError("a bug in the plug-in")


def raises(seed: int) -> Raises:
    return Raises()
