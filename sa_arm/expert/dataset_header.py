"""Checks of an expert file's dataset headers, run before any data is read.

A corrupt header may declare any number of rows (10**15 rows of float64 pairs are 14 PiB); the
reader allocates what a header declares, so each dataset's shape and dtype are checked against
the layout of :mod:`sa_arm.expert.dataset` first, and an impossible one is named instead of
dying in numpy's MemoryError.
"""

from __future__ import annotations

from typing import Any

from sa_arm.constants import MAX_OBSTACLES
from sa_arm.geometry import OBSTACLE_FEATURES

DTYPE_KINDS: dict[str, str] = {
    "positions": "f",
    "velocities": "f",
    "commands": "f",
    "starts": "f",
    "goals": "f",
    "goal_index": "iu",
    "scene_index": "iu",
    "obstacles": "f",
    "converged": "b",
    "cost": "f",
    "violation": "f",
    "iterations": "iu",
}
"""numpy dtype kinds each dataset of an expert file may have."""
KIND_NAMES = {"f": "floating point", "i": "integer", "u": "unsigned integer", "b": "boolean"}
VLEN_BYTES = 16
"""Bytes of dataset storage one stored variable-length string takes in HDF5 (its global-heap
reference: a 4-byte length and a 12-byte heap id) [B]."""


def expected_shapes(n: int, horizon: int) -> dict[str, tuple[int, ...]]:
    """Shape of each per-trajectory dataset of a file of ``n`` trajectories, horizon ``horizon``."""
    t1 = horizon + 1
    return {
        "positions": (n, t1, 2),
        "velocities": (n, t1, 2),
        "commands": (n, t1, 2),
        "starts": (n, 4),
        "goals": (n, 2),
        "goal_index": (n,),
        "scene_index": (n,),
        "obstacles": (n, MAX_OBSTACLES, OBSTACLE_FEATURES),
        "converged": (n,),
        "cost": (n,),
        "violation": (n, 4),
        "iterations": (n,),
    }


def trajectory_count(f: Any, attrs: dict[str, Any]) -> int:
    """Trajectories the file holds: its ``n_trajectories`` attribute when that is a whole
    number >= 0 (both writers store it), else the rows the ``goals`` header declares."""
    declared: Any = attrs.get("n_trajectories")
    if declared is not None and not isinstance(declared, bool):
        try:
            if int(declared) == declared and int(declared) >= 0:
                return int(declared)
        except (TypeError, ValueError, OverflowError):
            pass
    shape = f["goals"].shape
    return int(shape[0]) if shape else 0


def header_problem(f: Any, attrs: dict[str, Any], horizon: int) -> str | None:
    """What is wrong with the headers of an open expert file ``f`` (h5py), or None.

    Checks, reading no data: every per-trajectory dataset is a dataset of the expected dtype
    kind and of shape ``expected_shapes(n, horizon)`` (``n`` from :func:`trajectory_count`),
    and ``scenes`` is one-dimensional and, if stored unfiltered (as the writer stores it),
    holds the storage of the rows it declares (:data:`VLEN_BYTES` each, or the width of a
    fixed-length string).
    """
    import h5py

    n = trajectory_count(f, attrs)
    for k, shape in expected_shapes(n, horizon).items():
        obj = f[k]
        if not isinstance(obj, h5py.Dataset):
            return f"{k!r} is not a dataset"
        if obj.dtype.kind not in DTYPE_KINDS[k]:
            kinds = " or ".join(KIND_NAMES[c] for c in DTYPE_KINDS[k])
            return f"dataset {k!r} has dtype {obj.dtype}, expected {kinds}"
        if obj.shape != shape:
            return f"dataset {k!r} has shape {obj.shape}, expected {shape}"
    scenes = f["scenes"]
    if not isinstance(scenes, h5py.Dataset) or len(scenes.shape) != 1:
        return f"'scenes' is not a one-dimensional dataset of scene JSON ({scenes!r})"
    rows = scenes.shape[0]
    per_row = VLEN_BYTES if scenes.dtype.kind == "O" else scenes.dtype.itemsize
    if not scenes._filters and rows:
        stored = scenes.id.get_storage_size()
        if stored < rows * per_row:
            return (
                f"dataset 'scenes' declares {rows} rows but stores {stored} bytes "
                f"(a stored scene takes {per_row}): a corrupt header"
            )
    return None
