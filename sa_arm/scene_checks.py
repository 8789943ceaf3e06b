"""Checks of a scene's obstacles, family and seed, each error naming the field.

:class:`~sa_arm.scene.Scene` runs them when it is built (directly, by
:meth:`~sa_arm.scene.Scene.from_dict` and so by every scene-set load, by the sampler), and the
worlds run :func:`check_obstacle` again at reset (a scene can skip ``__init__``: unpickled or
copied). Before, a Scene built directly took a disc of radius NaN, 0 or -0.03 m, a box of half
extent 0, an obstacle centre at NaN or 5 m outside the 0.4 m workspace, ``family="foo"`` and a
seed of -1 or ``"x"``; the planar world ran them all (a NaN obstacle is never hit, a radius
<= 0 one neither), and only the arm world refused some of them at reset.

Nothing the shipped scene sets or :func:`~sa_arm.scene.sample_scene` produce is refused: an
obstacle's size is only required finite and > 0 [m] and its centre inside the workspace (it may
reach beyond the edge); the obstacle count is not tied to the family (an ``open`` scene with
obstacles is built by tests and tools).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np

from sa_arm.errors import SceneError


def _floats(value: Any, name: str) -> tuple[float, ...]:
    """``value`` as a tuple of floats, or a SceneError naming ``name`` (text, None, ...)."""
    try:
        items = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise SceneError(f"{name}: expected numbers [m], got {value!r} ({exc})") from None
    return tuple(float(v) for v in items)


def check_obstacle(
    i: int, center: Any, sizes: Any, n_sizes: int, workspace: tuple[float, float]
) -> tuple[tuple[float, float], tuple[float, ...]]:
    """Obstacle ``i``'s centre [m] and sizes [m] as floats, or a SceneError naming the field.

    Args:
        i: Index in the scene's obstacles (named in the error).
        center: (x, y) [m]: finite and inside ``[0, W] x [0, H]``.
        sizes: The radius of a disc (``n_sizes`` 1) or the half extents of a box (2) [m]:
            finite and > 0.
        n_sizes: 1 (disc) or 2 (box).
        workspace: (W, H) [m].
    """
    what = "radius" if n_sizes == 1 else "half_extents"
    c = _floats(center, f"obstacles[{i}].center")
    s = _floats(sizes, f"obstacles[{i}].{what}")
    if len(c) != 2 or not all(math.isfinite(v) for v in c):
        raise SceneError(f"obstacles[{i}].center: expected two finite numbers [m], got {c}")
    if not all(0.0 <= v <= hi for v, hi in zip(c, workspace)):
        raise SceneError(
            f"obstacles[{i}].center: outside the workspace {tuple(workspace)} m: {list(c)}"
        )
    if len(s) != n_sizes or not all(math.isfinite(v) and v > 0.0 for v in s):
        count = "one number" if n_sizes == 1 else "two numbers"
        raise SceneError(f"obstacles[{i}].{what}: expected {count} > 0 m and finite, got {s}")
    return (c[0], c[1]), s


def check_family_name(family: object, names: Iterable[str]) -> str:
    """``family`` if it is one of ``names`` (:data:`sa_arm.scene.SCENE_FAMILIES`), else a
    SceneError naming the field."""
    names = tuple(sorted(names))
    if not isinstance(family, str) or family not in names:
        raise SceneError(f"family: expected one of {', '.join(map(repr, names))}, got {family!r}")
    return family


def check_seed(seed: object) -> int | None:
    """``seed`` as an int (None stays None), or a SceneError: a seed is an integer >= 0, as
    :func:`~sa_arm.scene.sample_scene` takes (a bool is not)."""
    if seed is None:
        return None
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise SceneError(f"seed: expected None or an integer >= 0, got {seed!r}")
    return int(seed)
