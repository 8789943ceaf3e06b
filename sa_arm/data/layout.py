"""Low-level HDF5 layout: writing and reading episode groups, file attributes and masks.

Everything here works on open :mod:`h5py` objects; the writer and reader own the files. Datasets
are written as one chunk each with a Fletcher-32 checksum, so a corrupted byte in an episode's
data is reported as a problem of that episode instead of being read back silently.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Mapping
from typing import Any

import h5py
import numpy as np

from sa_arm import __version__
from sa_arm.data.episode import Episode
from sa_arm.data.errors import EpisodeError, file_error
from sa_arm.data.schema import (
    DATA_GROUP,
    FILE_ATTRS,
    FORMAT_VERSION,
    JSON_ATTRS,
    MASK_GROUP,
    REQUIRED_FIELDS,
    episode_index,
)
from sa_arm.errors import DataFileError

LIBVER: tuple[str, str] = ("v110", "v112")
"""HDF5 format bounds: v1.10 objects (metadata checksums), readable by HDF5 >= 1.10."""

PathLike = str | os.PathLike[str]


# --- file level ---------------------------------------------------------------------------------
def env_args_json(env_args: Mapping[str, Any]) -> str:
    """Canonical JSON of ``env_args`` (sorted keys), as stored in ``/data.attrs['env_args']``."""
    try:
        return json.dumps(dict(env_args), sort_keys=True)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"env_args: not JSON serialisable ({exc})") from None


def init_data_group(f: h5py.File, env_args: Mapping[str, Any]) -> h5py.Group:
    """Create ``/data`` with its attributes in a new file."""
    g = f.create_group(DATA_GROUP)
    set_str_attr(g, "env_args", env_args_json(env_args))
    g.attrs["total"] = np.int64(0)
    g.attrs["format_version"] = np.int64(FORMAT_VERSION)
    set_str_attr(g, "sa_arm_version", __version__)
    return g


def open_h5(path: PathLike, mode: str = "r") -> h5py.File:
    """Open an HDF5 file, turning "missing" and "not HDF5 / corrupt" into DataFileErrors."""
    if mode == "r" and not os.path.exists(path):
        raise file_error(path, "no such file")
    try:
        return h5py.File(path, mode, libver=LIBVER)
    except OSError as exc:
        raise file_error(path, f"not a readable HDF5 file (corrupt or truncated?): {exc}") from None


def read_file_attrs(f: h5py.File, path: PathLike) -> dict[str, Any]:
    """Validated ``/data`` attributes: env_args (parsed dict), total, format_version, version.

    Raises:
        DataFileError: no ``/data`` group, a missing attribute, bad JSON (or env_args that is
            not a JSON object) or a newer format.
    """
    try:
        present = DATA_GROUP in f
        other = py_attr(f.attrs["format"]) if "format" in f.attrs else None
    except (OSError, KeyError, RuntimeError, ValueError) as exc:
        raise file_error(path, f"root group unreadable (corrupt?): {exc}") from None
    if not present:
        what = f"a {other!r} file" if other else "not an sa_arm episode file"
        raise file_error(path, f"no /{DATA_GROUP} group ({what}; expected episodes)")
    try:
        g = f[DATA_GROUP]  # not f.get(): h5py's get() maps a corrupt header to "absent"
        is_group = isinstance(g, h5py.Group)
        raw = {k: py_attr(g.attrs[k]) for k in FILE_ATTRS if k in g.attrs} if is_group else {}
    except (OSError, KeyError, RuntimeError, ValueError) as exc:
        raise file_error(path, f"/{DATA_GROUP} unreadable: {exc}") from None
    if not is_group:
        raise file_error(path, f"/{DATA_GROUP} is not a group")
    missing = [k for k in FILE_ATTRS if k not in raw]
    if missing:
        raise file_error(path, f"/{DATA_GROUP} is missing attrs {missing}")
    try:
        raw["env_args"] = json.loads(raw["env_args"])
    except (TypeError, json.JSONDecodeError) as exc:
        raise file_error(path, f"/{DATA_GROUP}.attrs['env_args'] is not JSON: {exc}") from None
    if not isinstance(raw["env_args"], dict):
        kind = type(raw["env_args"]).__name__
        raise file_error(path, f"/{DATA_GROUP}.attrs['env_args'] is a JSON {kind}, not an object")
    version = raw["format_version"]
    if type(version) is not int or not 1 <= version <= FORMAT_VERSION:
        raise file_error(
            path, f"format_version {version!r}; this sa_arm reads versions 1..{FORMAT_VERSION}"
        )
    if type(raw["total"]) is not int:
        raise file_error(path, f"/{DATA_GROUP}.attrs['total'] is not an int: {raw['total']!r}")
    return raw


def episode_names(data: h5py.Group) -> list[str]:
    """Names of the episode groups under ``/data``, in index order (demo_2 before demo_10).

    Raises:
        DataFileError: the member list of ``/data`` is unreadable.
    """
    try:
        named = [(episode_index(k), k) for k in data]
    except (OSError, RuntimeError, KeyError, ValueError) as exc:
        raise file_error(
            data.file.filename, f"/{DATA_GROUP} member list unreadable: {exc}"
        ) from None
    return [k for i, k in sorted((i, k) for i, k in named if i is not None)]


# --- episodes -----------------------------------------------------------------------------------
def write_episode(data: h5py.Group, name: str, ep: Episode) -> None:
    """Write ``ep`` (already validated) as ``data/<name>``."""
    g = data.create_group(name)
    for field, a in ep.steps.items():
        a = np.ascontiguousarray(a)
        g.create_dataset(field, data=a, chunks=a.shape if a.size else None, fletcher32=a.size > 0)
    g.attrs["num_samples"] = np.int64(ep.num_samples)
    for k, v in ep.attrs.items():
        v = _h5_attr(k, v)
        if isinstance(v, str):
            set_str_attr(g, k, v)
        else:
            g.attrs[k] = v


def read_episode_attrs(group: h5py.Group) -> dict[str, Any]:
    """Raw episode attributes as Python values (JSON attrs still strings)."""
    return {k: py_attr(group.attrs[k]) for k in group.attrs}


def read_episode(group: h5py.Group, path: PathLike) -> Episode:
    """Read and validate one episode group.

    Raises:
        EpisodeError: naming ``path``, the episode and every problem found.
    """
    name = group.name.rsplit("/", 1)[-1]
    problems: list[str] = []
    try:
        attrs = read_episode_attrs(group)
    except (OSError, RuntimeError, KeyError, ValueError) as exc:
        raise EpisodeError([f"attrs unreadable: {exc}"], path=path, episode=name) from None
    for k in JSON_ATTRS:
        if isinstance(attrs.get(k), str):
            try:
                attrs[k] = json.loads(attrs[k])
            except json.JSONDecodeError as exc:
                problems.append(f"attr {k!r}: not JSON ({exc})")
                del attrs[k]
    if "num_samples" not in attrs:
        problems.append("missing attr 'num_samples'")
    steps: dict[str, np.ndarray] = {}
    unreadable: set[str] = set()
    try:
        members = list(group)
    except (OSError, RuntimeError, KeyError, ValueError) as exc:
        problems.append(f"member list unreadable (corrupt?): {exc}")
        members = []
    n = attrs.get("num_samples")
    for k in members:
        try:
            obj = group[k]
            if not isinstance(obj, h5py.Dataset):
                problems.append(f"{k!r} is not a dataset")
                continue
            wrong = row_problem(k, obj, n)
            if wrong:
                problems.append(wrong)
                unreadable.add(k)
                continue
            steps[k] = obj[()]
        except (OSError, RuntimeError, KeyError, ValueError) as exc:
            problems.append(f"dataset {k!r} unreadable (corrupt?): {exc}")
            unreadable.add(k)
    ep = Episode(steps, attrs)
    missing = [n for n in REQUIRED_FIELDS if n not in steps and n not in unreadable]
    for p in ep.problems():  # an unreadable dataset is not also reported as missing
        if not p.startswith("missing required fields"):
            problems.append(p)
        elif missing:
            problems.append(f"missing required fields {missing}")
    if problems:
        raise EpisodeError(problems, path=path, episode=name)
    ep.attrs.pop("num_samples", None)
    return ep


def row_problem(name: str, obj: h5py.Dataset, n: Any) -> str | None:
    """What is wrong with the row count the header of dataset ``name`` declares, against the
    episode's ``num_samples`` ``n`` (None if it matches, or ``n`` is not an int), checked
    before the data is read: a corrupt header may declare petabytes.
    """
    if type(n) is not int:
        return None  # a missing or malformed num_samples is named by the attribute checks
    rows = obj.shape[0] if obj.shape else None
    if rows == n:
        return None
    if rows is None:
        return f"field {name!r}: scalar, expected one row per step"
    return f"field {name!r}: {rows} rows, expected {n} (num_samples)"


def set_str_attr(obj: h5py.Group, key: str, text: str) -> None:
    """Store ``text`` as a fixed-length UTF-8 attribute.

    Fixed-length strings live in the object header, which HDF5 (v1.10 format) checksums, so a
    corrupted byte is detected; variable-length strings live in the unchecked global heap.
    """
    enc = text.encode("utf-8")
    obj.attrs.create(key, np.bytes_(enc), dtype=h5py.string_dtype("utf-8", max(1, len(enc))))


def _h5_attr(key: str, v: Any) -> Any:
    if key in JSON_ATTRS:
        return json.dumps(v, sort_keys=True)
    if isinstance(v, bool):
        return np.bool_(v)
    if isinstance(v, int):
        return np.int64(v)
    if isinstance(v, float):
        return np.float64(v)
    return v


def py_attr(v: Any) -> Any:
    """An attribute value read by h5py as a plain Python value.

    Raises:
        ValueError: a string that is not valid UTF-8 (a corrupted byte).
    """
    if isinstance(v, bytes):
        return v.decode("utf-8")
    if isinstance(v, str):
        v.encode("utf-8")  # h5py keeps invalid bytes as lone surrogates: refuse them
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, np.ndarray) and v.shape == ():
        return py_attr(v[()])
    return v


# --- masks --------------------------------------------------------------------------------------
def write_masks(f: h5py.File, masks: Mapping[str, Iterable[str]]) -> None:
    """Create or replace ``/mask/<split>`` for each split in ``masks``."""
    g = f.require_group(MASK_GROUP)
    for split, names in masks.items():
        if split in g:
            del g[split]
        a = np.array([n.encode() for n in names], dtype="S")
        g.create_dataset(split, data=a, chunks=a.shape if a.size else None, fletcher32=a.size > 0)


def read_masks(f: h5py.File, path: PathLike, limit: int | None = None) -> dict[str, list[str]]:
    """``/mask/<split>`` -> episode names; {} if the file has no masks.

    Args:
        limit: Most names a split may declare (the file's episodes); a larger declared size
            (a corrupt header) is refused before it is read.
    """
    out: dict[str, list[str]] = {}
    try:
        if MASK_GROUP not in f:
            return {}
        g = f[MASK_GROUP]  # not f.get(): h5py's get() maps a corrupt header to "absent"
        for split in g:
            size = g[split].size
            if limit is not None and size > limit:
                raise file_error(
                    path,
                    f"/{MASK_GROUP}/{split} declares {size} names, the file has {limit} "
                    "episodes (corrupt?)",
                )
            out[split] = [py_attr(n) for n in np.atleast_1d(g[split][()])]
    except DataFileError:
        raise
    except (OSError, RuntimeError, KeyError, TypeError, ValueError) as exc:
        raise file_error(path, f"/{MASK_GROUP} unreadable: {exc}") from None
    return out
