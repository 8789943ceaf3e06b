"""The hash of an HDF5 data file's contents, for the ``data_hash`` a checkpoint records.

A file's bytes are not reproducible: HDF5 places datasets by the order and timing of the
writer's commits (an append-safe writer commits every 64 episodes or every 60 s of wall time),
so the same episodes written by a faster or slower run give other bytes. The content hash
reads what the file holds instead: every group and dataset by sorted path, each dataset's
dtype, shape and values (C order), and every attribute except those that name the software
rather than the data (:data:`VOLATILE_ATTRS`). Two files hash alike exactly when they hold the
same data, however and whenever they were written.
"""

from __future__ import annotations

import hashlib
import os
from typing import Any

import h5py
import numpy as np

from sa_arm.errors import DataFileError

VOLATILE_ATTRS = frozenset({"sa_arm_version", "package_version"})
"""Attributes left out of the hash: the version of the code that wrote the data."""


def _attr_bytes(value: Any) -> bytes:
    """A canonical byte form of an HDF5 attribute value."""
    if isinstance(value, bytes):
        return value
    if isinstance(value, str):
        return value.encode()
    a = np.asarray(value)
    if a.dtype.kind in "OUS":
        return repr(a.tolist()).encode()
    return a.dtype.str.encode() + repr(a.shape).encode() + np.ascontiguousarray(a).tobytes()


def content_hash(path: str | os.PathLike[str]) -> str:
    """SHA-256 (hex) of the contents of the HDF5 file ``path`` (see the module docstring).

    Raises:
        DataFileError: the file cannot be read as HDF5.
    """
    h = hashlib.sha256()

    def add(name: str, obj: h5py.Group | h5py.Dataset) -> None:
        h.update(b"\0path\0" + name.encode())
        for key in sorted(obj.attrs):
            if key not in VOLATILE_ATTRS:
                h.update(b"\0attr\0" + key.encode() + b"\0" + _attr_bytes(obj.attrs[key]))
        if isinstance(obj, h5py.Dataset):
            values = np.ascontiguousarray(obj[()])
            h.update(b"\0data\0" + values.dtype.str.encode() + repr(values.shape).encode())
            plain = values.dtype.kind != "O"
            h.update(values.tobytes() if plain else repr(values.tolist()).encode())

    try:
        with h5py.File(path, "r") as f:
            add("/", f)
            names: list[str] = []
            f.visit(names.append)
            for name in sorted(names):
                add(name, f[name])
    except OSError as exc:
        raise DataFileError(f"{path}: not a readable HDF5 file ({exc})") from None
    return h.hexdigest()
