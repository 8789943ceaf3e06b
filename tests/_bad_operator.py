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


class Returns:
    """An operator whose ``act`` returns ``value`` (set per factory below)."""

    value: object = None
    params: object = None

    def reset(self, scene):
        pass

    def act(self, view):
        return self.value

    def describe(self):
        return self.params if self.params is not None else {"gain": 1.0}


def _returning(value=None, params=None):
    def factory(seed: int) -> Returns:
        op = Returns()
        op.value, op.params = value, params
        return op

    return factory


act_none = _returning(None)
act_scalar = _returning(0.3)
act_one_element = _returning((np.zeros(2),))
act_dict = _returning({"velocity": np.zeros(2), "grasp": False})
grasp_two = _returning((np.zeros(2), np.array([True, False])))
grasp_text = _returning((np.zeros(2), "False"))
describe_list = _returning(OperatorCommand(np.zeros(2), False), params=[1, 2])


def the_class(seed: int) -> type:
    """A factory that returns its class, not an instance (``reset`` and ``act`` exist)."""
    return Returns


class KeyErrorBug(Returns):
    """A plug-in with a typical bug that is not a ValueError."""

    def act(self, view):
        return {}["missing"]


def key_error(seed: int) -> KeyErrorBug:
    return KeyErrorBug()


bare_velocity = _returning(np.zeros(2))  # a (2,) array, not (velocity, grasp)


def factory_raises(seed: int) -> NoReset:
    """A factory with a bug of its own."""
    raise RuntimeError("boom in factory")


grasp_nan = _returning((np.zeros(2), float("nan")))  # bool(nan) is True: a press
complex_velocity = _returning((np.array([0.1 + 0.2j, 0.0]), False))  # numpy drops the 0.2j
describe_object = _returning(
    OperatorCommand(np.zeros(2), False), params={"gain": np.float32(2.0), "net": object()}
)
describe_numpy = _returning(
    OperatorCommand(np.zeros(2), False),
    params={"gain": np.float32(2.0), "k": np.int64(3), "w": np.ones(2)},
)


class _Still:
    def reset(self, scene):
        pass

    def act(self, view):
        return OperatorCommand(np.zeros(2), False)


class ActNoView(_Still):
    def act(self):  # forgot the view
        return OperatorCommand(np.zeros(2), False)


class ResetNoScene(_Still):
    def reset(self):  # forgot the scene
        pass


class DescribeTakesArgument(_Still):
    def describe(self, verbose):
        return {}


class WithDefaults(_Still):
    """Signatures that differ from the protocol's but accept its calls."""

    def reset(self, scene, options=None):
        pass

    def act(self, *args):
        return OperatorCommand(np.zeros(2), False)

    def describe(self, verbose=False):
        return {"verbose": verbose}


def act_no_view(seed: int) -> ActNoView:
    return ActNoView()


def reset_no_scene(seed: int) -> ResetNoScene:
    return ResetNoScene()


def describe_takes_argument(seed: int) -> DescribeTakesArgument:
    return DescribeTakesArgument()


def with_defaults(seed: int) -> WithDefaults:
    return WithDefaults()


class WritesView(_Still):
    """Works in place on the view it is given (a numpy slip: ``-=`` on an attribute)."""

    def act(self, view):
        relative = view.position
        relative -= view.start  # meant: view.position - view.start
        return OperatorCommand(np.zeros(2), False)


def writes_view(seed: int) -> WritesView:
    return WritesView()


class HeadsForTarget:
    """Straight at the target from ``reset``'s scene: per-episode state in the object."""

    def reset(self, scene):
        self.target = scene.target_position

    def act(self, view):
        d = self.target - view.position
        return OperatorCommand(0.2 * d / max(float(np.linalg.norm(d)), 0.03), False)


_ONE = HeadsForTarget()


def one_object(seed: int) -> HeadsForTarget:
    """A factory that hands every episode the same object."""
    return _ONE


def new_object(seed: int) -> HeadsForTarget:
    return HeadsForTarget()
