"""One recorded episode in memory: per-step arrays and per-episode attributes."""

from __future__ import annotations

import dataclasses
import enum
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from sa_arm import __version__
from sa_arm.data.errors import EpisodeError
from sa_arm.data.schema import (
    EPISODE_ATTRS,
    EXTRA_DTYPE_KINDS,
    JSON_ATTRS,
    REQUIRED_FIELDS,
    STEP_FIELDS,
)
from sa_arm.json_values import numpy_default

_INT64 = np.iinfo(np.int64)


@dataclass(eq=False)
class Episode:
    """One episode: ``steps[name]`` has one row per step, ``attrs`` describes the episode.

    Build it with :meth:`from_steps` (a list of per-step dicts) or :meth:`from_arrays`, which
    cast known fields losslessly to the schema's dtypes and normalise the attributes; the plain
    constructor stores what it is given, and :meth:`validate` says what does not fit the schema.

    Attributes:
        steps: Field name -> array of shape ``(num_samples, *per_step_shape)``
            (see :data:`sa_arm.data.schema.STEP_FIELDS`; extra numeric fields are allowed).
        attrs: Per-episode attributes (see :data:`sa_arm.data.schema.EPISODE_ATTRS`); ``scene``
            and ``operator`` are dicts in memory and JSON strings on disk. ``num_samples`` is not
            kept here: it is :attr:`num_samples`.
    """

    steps: dict[str, np.ndarray]
    attrs: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.steps = {str(k): np.asarray(v) for k, v in self.steps.items()}
        self.attrs = dict(self.attrs)

    # --- constructors -----------------------------------------------------------------------
    @classmethod
    def from_arrays(cls, arrays: Mapping[str, ArrayLike], **attrs: Any) -> Episode:
        """An episode from whole arrays (one row per step) and its attributes.

        Known fields are cast to their schema dtype when that loses nothing (e.g. 0/1 ints to a
        flag, float32 to float64); ``scene`` and ``operator`` may be dicts, JSON strings, or
        objects with ``to_dict()`` (e.g. :class:`sa_arm.scene.Scene`) or dataclasses; enum
        values become their names (``Outcome.SUCCESS`` -> ``"SUCCESS"``); ``sa_arm_version``
        defaults to this package's version.

        Raises:
            EpisodeError: the result does not follow the schema (every problem is named).
        """
        steps = {name: _coerce(name, np.asarray(a)) for name, a in arrays.items()}
        ep = cls(steps, _normalise_attrs(attrs))
        ep.validate()
        return ep

    @classmethod
    def from_steps(cls, steps: Sequence[Mapping[str, ArrayLike]], **attrs: Any) -> Episode:
        """An episode from a list of per-step dicts (field name -> value of that step).

        Every step must have the same fields. See :meth:`from_arrays` for ``attrs``.

        Raises:
            EpisodeError: no steps, fields differ between steps, or schema problems.
        """
        if not steps:
            raise EpisodeError(["no steps"])
        names = list(steps[0])
        for i, s in enumerate(steps):
            if set(s) != set(names):
                diff = sorted(set(s) ^ set(names))
                raise EpisodeError([f"step {i}: fields differ from step 0: {diff}"])
        try:
            arrays = {n: np.stack([np.asarray(s[n]) for s in steps]) for n in names}
        except ValueError as exc:
            raise EpisodeError([f"cannot stack steps: {exc}"]) from None
        return cls.from_arrays(arrays, **attrs)

    # --- access -----------------------------------------------------------------------------
    @property
    def num_samples(self) -> int:
        """Number of steps (rows of ``steps['time']``)."""
        if "time" in self.steps:
            return _rows(self.steps["time"])
        return _rows(next(iter(self.steps.values()))) if self.steps else 0

    def __len__(self) -> int:
        return self.num_samples

    def step(self, i: int) -> dict[str, np.ndarray]:
        """The fields of step ``i``."""
        return {k: v[i] for k, v in self.steps.items()}

    def __eq__(self, other: object) -> bool:
        """Exact equality: same fields, dtypes, shapes and values (NaN == NaN), same attrs."""
        if not isinstance(other, Episode) or self.steps.keys() != other.steps.keys():
            return False
        for k, a in self.steps.items():
            b = other.steps[k]
            if a.dtype != b.dtype or a.shape != b.shape:
                return False
            if not np.array_equal(a, b, equal_nan=a.dtype.kind in "fc"):
                return False
        return _attrs_equal(self.attrs, other.attrs)

    __hash__ = None  # type: ignore[assignment]

    # --- validation -------------------------------------------------------------------------
    def problems(self) -> list[str]:
        """Everything about this episode that does not follow the schema (empty if valid)."""
        return _step_problems(self.steps) + attr_problems(self.attrs, self.num_samples)

    def validate(self, *, name: str | None = None) -> None:
        """Raise if the episode does not follow the schema.

        Args:
            name: Episode name to put in the message.

        Raises:
            EpisodeError: naming every problem found.
        """
        problems = self.problems()
        if problems:
            raise EpisodeError(problems, episode=name)


def _rows(a: np.ndarray) -> int:
    return int(a.shape[0]) if a.ndim else 0


def _coerce(name: str, a: np.ndarray) -> np.ndarray:
    """Cast a known field to its schema dtype when the values survive; else return it as-is."""
    spec = STEP_FIELDS.get(name)
    if spec is None or a.dtype == spec.dtype or a.dtype.kind not in "biuf":
        return a
    target = spec.dtype
    if target.kind == "f":
        return a.astype(target)
    with np.errstate(invalid="ignore", over="ignore"):
        cast = a.astype(target)
    return cast if np.array_equal(cast, a) else a


def _jsonable(value: Any) -> Any:
    """``value`` as plain JSON data (dicts, lists, str, numbers), via to_dict / asdict / JSON."""
    if isinstance(value, str):
        try:
            return json.loads(value)
        except json.JSONDecodeError:
            return value  # left for validation to name
    if hasattr(value, "to_dict"):
        value = value.to_dict()
    elif dataclasses.is_dataclass(value) and not isinstance(value, type):
        value = dataclasses.asdict(value)
    try:
        return json.loads(json.dumps(value, default=numpy_default, allow_nan=True))
    except (TypeError, ValueError):
        return value  # left for validation to name


def _normalise_attrs(attrs: Mapping[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {"sa_arm_version": __version__}
    for k, v in attrs.items():
        if k == "num_samples":
            continue  # derived from the data
        if k in JSON_ATTRS:
            v = _jsonable(v)
        elif isinstance(v, enum.Enum):
            v = v.name  # e.g. Outcome.SUCCESS -> "SUCCESS"
        elif isinstance(v, np.generic):
            v = v.item()
        spec = EPISODE_ATTRS.get(k)
        if spec is not None and spec.kind is float and type(v) is int:
            v = float(v)
        out[k] = v
    return out


def _attrs_equal(a: Mapping[str, Any], b: Mapping[str, Any]) -> bool:
    if a.keys() != b.keys():
        return False
    for k, v in a.items():
        w = b[k]
        both_nan = isinstance(v, float) and isinstance(w, float) and np.isnan(v) and np.isnan(w)
        if not both_nan and (v != w or type(v) is not type(w)):
            return False
    return True


def _step_problems(steps: Mapping[str, np.ndarray]) -> list[str]:
    problems: list[str] = []
    missing = [n for n in REQUIRED_FIELDS if n not in steps]
    if missing:
        problems.append(f"missing required fields {missing}")
    n = _rows(steps["time"]) if "time" in steps else None
    if n == 0:
        problems.append("no steps (an episode needs at least one)")
    for name, a in steps.items():
        problems += field_problems(name, a, n)
    return problems


def field_problems(name: str, a: np.ndarray, n: int | None) -> list[str]:
    """What is wrong with one per-step array ``a`` of field ``name`` expected to have ``n`` rows.

    Args:
        name: Field name (schema fields are checked against their spec, extras for numeric).
        a: The array.
        n: Expected number of rows [steps], or None not to check.
    """
    spec = STEP_FIELDS.get(name)
    if a.ndim == 0:
        return [f"field {name!r}: scalar, expected one row per step"]
    problems = []
    if n is not None and a.shape[0] != n:
        problems.append(f"field {name!r}: {a.shape[0]} rows, expected {n} (num_samples)")
    if spec is None:
        if a.dtype.kind not in EXTRA_DTYPE_KINDS:
            problems.append(f"extra field {name!r}: dtype {a.dtype} is not numeric")
        return problems
    if a.dtype != spec.dtype:
        return [*problems, f"field {name!r}: dtype {a.dtype}, expected {spec.dtype}"]
    if a.shape[1:] != spec.shape:
        return [*problems, f"field {name!r}: per-step shape {a.shape[1:]}, expected {spec.shape}"]
    if spec.finite and not np.all(np.isfinite(a)):
        bad = np.argwhere(~np.isfinite(a.reshape(a.shape[0], -1)))[0][0]
        problems.append(f"field {name!r}: NaN or inf (first at step {bad})")
    elif spec.bounds is not None and a.size:
        lo, hi = spec.bounds
        if a.min() < lo or a.max() > hi:
            problems.append(
                f"field {name!r}: values in [{a.min()}, {a.max()}], expected in [{lo}, {hi}]"
            )
    if name == "time" and a.ndim == 1 and np.any(np.diff(a) <= 0):
        problems.append(f"field 'time': not strictly increasing (at step {_first_drop(a)})")
    return problems


def _first_drop(t: np.ndarray) -> int:
    return int(np.argmax(np.diff(t) <= 0)) + 1


def attr_problems(attrs: Mapping[str, Any], n: int | None) -> list[str]:
    """What about an episode's attributes does not follow the schema (``n``: its data's
    rows; ``None`` skips that check)."""
    problems: list[str] = []
    missing = [k for k in EPISODE_ATTRS if k != "num_samples" and k not in attrs]
    if missing:
        problems.append(f"missing attrs {missing}")
    for k, v in attrs.items():
        spec = EPISODE_ATTRS.get(k)
        if k == "num_samples":
            if n is not None and v != n:
                problems.append(f"attr 'num_samples': {v!r}, but the data has {n} rows")
        elif spec is not None and spec.kind is dict:
            if not isinstance(v, dict):
                problems.append(f"attr {k!r}: expected a JSON object, got {type(v).__name__}")
            else:
                try:
                    json.dumps(v)
                except (TypeError, ValueError) as exc:
                    problems.append(f"attr {k!r}: not JSON serialisable ({exc})")
        elif spec is not None:
            if type(v) is not spec.kind:
                problems.append(
                    f"attr {k!r}: expected {spec.kind.__name__}, got {type(v).__name__} {v!r}"
                )
        elif type(v) not in (str, int, float, bool):
            problems.append(
                f"extra attr {k!r}: expected a str, int, float or bool, got {type(v).__name__}"
            )
        if type(v) is str and "\x00" in v:
            problems.append(f"attr {k!r}: contains a NUL character")
        if type(v) is str and not _utf8(v):
            problems.append(f"attr {k!r}: not encodable as UTF-8 (a lone surrogate)")
        if type(v) is int and not _INT64.min <= v <= _INT64.max:
            problems.append(f"attr {k!r}: {v} does not fit in int64")
    return problems


def _utf8(text: str) -> bool:
    """Whether ``text`` can be stored as an HDF5 UTF-8 string (no lone surrogates)."""
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        return False
    return True
