"""numpy values as JSON: the ``default`` of :func:`json.dumps` for episode attributes and
operator descriptions (one rule for what the episode files can write)."""

from __future__ import annotations

from typing import Any

import numpy as np


def numpy_default(obj: Any) -> Any:
    """numpy scalars as Python numbers and arrays as (nested) lists, for ``json.dumps(...,
    default=numpy_default)``.

    Raises:
        TypeError: anything else (json's own signal for a value it cannot write).
    """
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")
