"""The Operator protocol: what a (simulated or real) person does at the screen.

An operator sees only what a person at the screen sees: the scene (objects, place location,
obstacles) and the gripper's actual position and motion, through a
:class:`~sa_arm.worlds.base.PlanarView`. It never sees the robot's intent prediction, its
command or the arbitration. It knows its own hidden target (``scene.target``), given at
:meth:`Operator.reset`. Each step it returns a 2-D velocity command ``a_u`` [m/s] and a grasp
flag (a press of the grasp button on that step).

Two forms:

- :class:`Operator`: one episode at a time. This is the form a user implements to plug in their
  own model; ``sa-arm evaluate --operator module:factory`` calls ``factory(seed)`` once per
  episode and works with both worlds.
- :class:`OperatorBatch`: N episodes at once, for fast planar rollouts. The simulated
  participants are natively batched; :class:`BatchOfOperators` runs any list of single
  operators as a batch.

What a plugged-in operator must know:

- ``act`` is called on **every** step of the episode, in every phase (``view.phase``: reach,
  grasp, carry, place; in a planar batch also after its own episode is done, while others run),
  and must always return a finite velocity of shape (2,). The worlds ignore the velocity during
  the grasp and place primitives and once done. A velocity faster than
  :data:`~sa_arm.constants.MAX_SPEED` is scaled down to it, direction kept (a device at full
  deflection), before the assistance reads it (:func:`device_speed`), so ``a_u`` as recorded
  and blended exceeds it by at most :data:`SPEED_CAP_TOLERANCE`. A NaN, inf or wrongly
  shaped command raises :class:`~sa_arm.errors.InvalidCommandError`, naming the row.
- The grasp press follows the task's rules (:mod:`sa_arm.worlds.task`): during reach, pressing
  within an object's grasp radius grasps the nearest such object (the wrong one ends the
  episode as ``WRONG_OBJECT``), elsewhere it does nothing; during carry, pressing within the
  place radius places, elsewhere it drops the object (``DROPPED``). So press only where you
  mean it.
- ``describe()`` (optional, no arguments) returns a JSON-serialisable dict of the operator's
  parameters; it is recorded as each episode's ``operator`` attribute (the class name if
  absent).
- ``factory(seed)`` is called once per episode with that episode's seed; draw every random
  number of the episode from it, and episodes are reproducible on any backend.
"""

from __future__ import annotations

import inspect
import json
from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple, Protocol, runtime_checkable

import numpy as np

from sa_arm.constants import MAX_SPEED
from sa_arm.errors import InvalidCommandError, OperatorError
from sa_arm.json_values import numpy_default
from sa_arm.scene import Scene
from sa_arm.worlds.base import PlanarView, check_grasp


class OperatorCommand(NamedTuple):
    """One operator step: velocity ``a_u`` (2,) [m/s] and a grasp press."""

    velocity: np.ndarray
    grasp: bool


@runtime_checkable
class Operator(Protocol):
    """A person model for one episode at a time."""

    def reset(self, scene: Scene) -> None:
        """Start an episode in ``scene`` (whose ``target`` is the operator's intention)."""
        ...

    def act(self, view: PlanarView) -> OperatorCommand:
        """Return the command for the current view."""
        ...


@runtime_checkable
class OperatorBatch(Protocol):
    """N operators stepped together, one per episode row."""

    def reset(self, scenes: Sequence[Scene], seeds: Sequence[int]) -> None:
        """Start N episodes; row ``i`` draws all its randomness from ``seeds[i]``."""
        ...

    def act(self, view: PlanarView) -> tuple[np.ndarray, np.ndarray]:
        """Commands for a batched view: velocities (N, 2) [m/s] and grasp presses (N,)."""
        ...


def describe(operator: object) -> dict[str, Any]:
    """Parameters of an operator for episode records (``describe()`` if it has one)."""
    fn = getattr(operator, "describe", None)
    if callable(fn):
        return described(fn(), f"{type(operator).__name__}.describe()")
    return {"class": f"{type(operator).__module__}.{type(operator).__qualname__}"}


def described(params: object, where: str) -> dict[str, Any]:
    """``params`` (what a ``describe`` returned) as a dict, or an error naming ``where``.

    Raises:
        OperatorError: ``params`` is not a mapping, or a value is not JSON-serialisable (numpy
            scalars and arrays are; the episode files convert them); names the key.
    """
    if not isinstance(params, Mapping):
        raise OperatorError(
            f"{where} returned a {type(params).__name__}; expected a dict of the operator's "
            "parameters (JSON-able values)"
        )
    out = dict(params)
    for key, value in out.items():
        try:
            json.dumps({key: value}, default=numpy_default, allow_nan=True)
        except (TypeError, ValueError) as exc:
            raise OperatorError(
                f"{where} returned {key!r}: {type(value).__name__}, which is not "
                f"JSON-serialisable ({exc}); give numbers, strings, lists or dicts"
            ) from None
    return out


def validate_command(velocity: object, grasp: object, field: str = "a_u") -> OperatorCommand:
    """Check a single operator's output; raise naming the field if it is malformed."""
    v = real_array(velocity, field)
    if v.shape != (2,):
        raise InvalidCommandError(f"{field}: expected shape (2,), got {v.shape}")
    if not np.all(np.isfinite(v)):
        raise InvalidCommandError(f"{field}: contains NaN or inf: {v.tolist()}")
    return OperatorCommand(v, check_grasp(grasp))


def real_array(value: object, field: str) -> np.ndarray:
    """``value`` as a float array, or an error naming ``field``: not numeric, or complex (numpy
    would drop the imaginary part with only a warning).

    Raises:
        InvalidCommandError: names ``field`` and the problem, also for any error an object's
            own conversion raises (a torch tensor that requires grad: RuntimeError).
    """
    try:
        arr = np.asarray(value)
        if arr.dtype.kind != "c":
            return arr.astype(float, copy=False)
    except (TypeError, ValueError) as exc:
        raise InvalidCommandError(f"{field}: not numeric ({exc})") from None
    except Exception as exc:  # an array-like's __array__ failed
        raise InvalidCommandError(
            f"{field}: {type(value).__name__} could not be converted to numbers "
            f"({type(exc).__name__}: {exc})"
        ) from None
    raise InvalidCommandError(f"{field}: complex values {arr.tolist()!s:.80}; expected real")


SPEED_CAP_TOLERANCE = 1e-9
"""Relative excess over ``MAX_SPEED`` that :func:`device_speed` lets through: a command an
operator scaled to the limit itself comes out a few ulp either side of it (the worlds clip
those), and scaling it again would change the episode in its last bits."""


def device_speed(a_u: np.ndarray) -> np.ndarray:
    """Commands (..., 2) [m/s] with norms above ``MAX_SPEED`` scaled down to it, direction kept:
    a device at full deflection. What the assistance, the recorder and the world get from an
    operator; a command within the limit (:data:`SPEED_CAP_TOLERANCE`) is returned unchanged
    (the same array)."""
    speed = np.sqrt(a_u[..., 0] ** 2 + a_u[..., 1] ** 2)
    fast = speed > MAX_SPEED * (1.0 + SPEED_CAP_TOLERANCE)
    if not fast.any():
        return a_u
    return np.where(fast[..., None], a_u * (MAX_SPEED / np.maximum(speed, 1e-300))[..., None], a_u)


def validated_act(cmd: object, who: str) -> OperatorCommand:
    """What ``who.act`` returned, checked: a ``(velocity, grasp)`` pair (:func:`validate_command`).

    Raises:
        InvalidCommandError: not a pair, or a malformed velocity or grasp; names ``who``.
    """
    try:
        if isinstance(cmd, str | bytes | Mapping | np.ndarray) or len(cmd) != 2:  # type: ignore[arg-type]
            raise TypeError  # a bare (2,) velocity would unpack as velocity 0.0, grasp 0.0
        velocity, grasp = cmd[0], cmd[1]  # type: ignore[index]
    except TypeError:
        got = f"ndarray of shape {cmd.shape}" if isinstance(cmd, np.ndarray) else type(cmd).__name__
        raise InvalidCommandError(
            f"a_u: {who}.act must return (velocity, grasp), got {got} {cmd!r:.80}"
        ) from None
    if _two_numbers(velocity, grasp):
        raise InvalidCommandError(  # e.g. [vx, vy] or a (2,) tensor: unpacked as vx, vy
            f"a_u: {who}.act must return (velocity, grasp), got two numbers {cmd!r:.80}; "
            "a bare velocity? return OperatorCommand(np.array([vx, vy]), pressed)"
        )
    return validate_command(velocity, grasp, field="a_u")


def accepts(fn: object, n: int) -> bool:
    """Whether ``fn`` is callable with ``n`` positional arguments (True if it has no signature
    to check, e.g. a builtin)."""
    if not callable(fn):
        return False
    try:
        inspect.signature(fn).bind(*([None] * n))
    except TypeError:
        return False
    except ValueError:
        return True
    return True


def read_only(view: PlanarView) -> PlanarView:
    """``view`` with every array read-only (views of the same memory, no copies): a plug-in
    that writes to it in place (``view.position -= offset``) gets an error at that line instead
    of changing what the assistance and the recorder read on that step."""
    fields = {}
    for name, value in view.__dict__.items():
        if isinstance(value, np.ndarray) and value.flags.writeable:
            value = value.view()
            value.flags.writeable = False
        fields[name] = value
    return PlanarView(**fields)


def _two_numbers(velocity: Any, grasp: Any) -> bool:
    """Whether a returned pair is two numbers (a bare ``[vx, vy]``), not a velocity and a
    press (a bool)."""
    try:
        scalars = np.ndim(velocity) == 0 and np.ndim(grasp) == 0
    except Exception:  # left for validate_command to name
        return False
    return scalars and not isinstance(grasp, bool | np.bool_)


class BatchOfOperators:
    """Run single-episode :class:`Operator` objects as an :class:`OperatorBatch`.

    Args:
        operators: One operator per row (e.g. ``[factory(seed) for seed in seeds]``).
    """

    def __init__(self, operators: Sequence[Operator]) -> None:
        self.operators = list(operators)

    def reset(self, scenes: Sequence[Scene], seeds: Sequence[int]) -> None:
        if len(scenes) != len(self.operators):
            raise ValueError(f"got {len(scenes)} scenes for {len(self.operators)} operators")
        for op, scene in zip(self.operators, scenes):
            op.reset(scene)

    def act(self, view: PlanarView) -> tuple[np.ndarray, np.ndarray]:
        n = len(self.operators)
        vel = np.zeros((n, 2))
        grasp = np.zeros(n, dtype=bool)
        frozen = read_only(view)  # once a step: the rows are slices of its read-only arrays
        for i, op in enumerate(self.operators):
            row = frozen.row(i)
            cmd = op.act(row)
            try:
                checked = validated_act(cmd, type(op).__name__)
            except InvalidCommandError as exc:
                where = f"{type(op).__name__}.act, batch row {i}, t = {float(row.time):.2f} s"
                raise InvalidCommandError(f"{exc} (returned by {where})") from None
            vel[i] = checked.velocity
            grasp[i] = checked.grasp
        return vel, grasp

    def describe(self, i: int) -> dict[str, Any]:
        return describe(self.operators[i])
