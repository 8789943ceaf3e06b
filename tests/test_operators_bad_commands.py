"""Operator commands numpy would convert silently: a NaN grasp (``bool(nan)`` is True, a
press) and a complex velocity (the cast to float drops the imaginary part with only a
warning). Both are malformed commands and must be refused, naming the field."""

import sys

import numpy as np
import pytest

from sa_arm.errors import InvalidCommandError
from sa_arm.operators.base import validate_command
from sa_arm.rollout import OperatorSpec, _checked_operator_output, make_jobs, run_rollouts
from sa_arm.scene import sample_scenes
from sa_arm.study import episode_specs
from sa_arm.worlds.planar import PlanarWorld

sys.path.insert(0, __file__.rsplit("/", 1)[0])


@pytest.mark.parametrize("grasp", [float("nan"), np.float32("inf"), np.array([-np.inf])])
def test_a_non_finite_grasp_is_no_press(grasp):
    with pytest.raises(InvalidCommandError, match=r"^grasp: expected one bool"):
        validate_command(np.zeros(2), grasp)


def test_a_planar_world_refuses_a_nan_grasp():
    world = PlanarWorld()
    world.reset(sample_scenes("open", 1, 0)[0])
    with pytest.raises(InvalidCommandError, match="grasp"):
        world.step(np.zeros(2), float("nan"))


def test_a_complex_velocity_is_refused():
    with pytest.raises(InvalidCommandError, match=r"^a_u: complex values"):
        validate_command(np.array([0.1 + 0.2j, 0.0]), False)
    with pytest.raises(InvalidCommandError, match=r"^a_u: complex values"):
        _checked_operator_output(np.zeros((3, 2), dtype=complex) + 1j, np.zeros(3, bool), 3)


@pytest.mark.parametrize(
    ("factory", "message"),
    [("grasp_nan", r"^grasp: expected one bool, got nan"), ("complex_velocity", r"^a_u: complex")],
)
def test_a_plugged_in_operator_returning_them_is_named(factory, message):
    op = OperatorSpec(factory=f"_bad_operator:{factory}")
    specs = episode_specs(sample_scenes("open", 1, 2), 1, 0, "train")
    with pytest.raises(InvalidCommandError, match=message):
        run_rollouts(make_jobs("planar", "direct", specs, op), backend="serial", progress=False)


def test_real_commands_are_unchanged():
    cmd = validate_command([0.1, -0.2], 1)
    np.testing.assert_array_equal(cmd.velocity, [0.1, -0.2])
    assert cmd.grasp is True
    assert validate_command(np.zeros(2), 0.0).grasp is False


class _FailingArray:
    """An array-like whose own conversion fails (as a torch tensor that requires grad)."""

    def __array__(self, dtype=None, copy=None):
        raise RuntimeError("cannot convert")


def test_an_array_like_that_fails_to_convert_is_named():
    with pytest.raises(InvalidCommandError, match=r"^a_u: _FailingArray could not be converted"):
        validate_command(_FailingArray(), False)
    with pytest.raises(InvalidCommandError, match=r"^grasp: expected one bool, got _Failing"):
        validate_command(np.zeros(2), _FailingArray())


def test_a_tensor_that_requires_grad_is_named():
    torch = pytest.importorskip("torch")
    with pytest.raises(InvalidCommandError, match=r"^a_u: Tensor could not be converted.*grad"):
        validate_command(torch.zeros(2, requires_grad=True), False)
    cmd = validate_command(torch.tensor([0.1, 0.2]), torch.tensor(True))  # no grad: fine
    np.testing.assert_allclose(cmd.velocity, [0.1, 0.2], rtol=1e-7)
    assert cmd.grasp is True


@pytest.mark.parametrize("cmd", [[0.1, 0.2], (0.1, 0.0), list(np.array([0.1, 0.2]))])
def test_a_bare_velocity_of_two_numbers_is_named_as_such(cmd):
    from sa_arm.operators.base import validated_act

    with pytest.raises(InvalidCommandError, match=r"got two numbers .*a bare velocity\?"):
        validated_act(cmd, "Mine")


def test_a_velocity_and_a_press_are_still_a_command():
    from sa_arm.operators.base import validated_act

    assert validated_act((np.array([0.1, 0.2]), True), "Mine").grasp is True
    assert validated_act([[0.1, 0.2], 0], "Mine").grasp is False
