"""Argument checks of the arm world's public functions (each error names the argument)."""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np


def check_count(value: object, name: str, minimum: int = 1) -> int:
    """``value`` as an int, or a ValueError naming ``name``: a whole number (an int, a numpy
    integer or an integral float; not a bool or a string) of at least ``minimum``."""
    ok = isinstance(value, int | np.integer | float | np.floating) and not isinstance(value, bool)
    if ok:
        f = float(value)  # type: ignore[arg-type]  # a real number, checked above
        ok = math.isfinite(f) and f.is_integer() and f >= minimum
    if not ok:
        raise ValueError(f"{name}: expected a whole number >= {minimum}, got {value!r}")
    return int(value)  # type: ignore[call-overload]  # a real number, checked above


def check_heights(heights: Iterable[float], name: str = "heights") -> tuple[float, ...]:
    """At least one finite height >= 0 m above the table top, as floats, or a ValueError naming
    ``name`` (a gripper frame below the table top puts the hand inside it)."""
    try:
        out = tuple(float(h) for h in heights)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected heights [m] above the table, got {heights!r}") from None
    if not out or not all(math.isfinite(h) and h >= 0.0 for h in out):
        raise ValueError(f"{name}: expected one or more finite heights >= 0 m, got {out}")
    return out
