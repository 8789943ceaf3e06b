"""Checkpoints of sa_arm's networks: one small, generic, safe file format.

A checkpoint is a ``torch.save`` of plain containers and tensors only, so it is read with
``torch.load(..., weights_only=True)`` and never unpickles code:

.. code-block:: text

    {"format": "sa_arm.checkpoint", "format_version": 1, "kind": "motion",
     "package_version": "0.1.0", "config": "<JSON>", "data_hash": "<sha256>",
     "state_dict": {name: tensor}, "extras": {name: tensor}}

``kind`` names the network (``motion``, ``intent``, ``arbitration``...), ``config`` is the JSON of
the configuration that rebuilds it. Loading checks each field and raises
:class:`sa_arm.errors.CheckpointError` naming the one that does not match.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch

from sa_arm import __version__
from sa_arm.atomic import replacing_named
from sa_arm.errors import CheckpointError
from sa_arm.overwrite import check_overwrite, sniff

FORMAT = "sa_arm.checkpoint"
FORMAT_VERSION = 1
MAX_REASON = 200
"""Characters of a load failure's reason kept in the error message."""


@dataclass(frozen=True)
class Checkpoint:
    """A loaded checkpoint.

    Attributes:
        kind: Which network (e.g. ``motion``).
        config: The configuration it was built with.
        state_dict: Its parameters and buffers.
        extras: Further tensors (e.g. input normalisation).
        data_hash: Hash of the training data.
        package_version: The sa_arm version that wrote it.
    """

    kind: str
    config: dict[str, Any]
    state_dict: dict[str, torch.Tensor]
    extras: dict[str, torch.Tensor]
    data_hash: str
    package_version: str


def compatible_version(a: str, b: str) -> bool:
    """Whether two package versions share major and minor (checkpoints survive patch releases)."""
    return a.split(".")[:2] == b.split(".")[:2]


def file_hash(path: str | os.PathLike[str], chunk: int = 1 << 20) -> str:
    """SHA-256 of a file's bytes (hex)."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while block := f.read(chunk):
            h.update(block)
    return h.hexdigest()


def weights_hash(path: str | os.PathLike[str]) -> str:
    """SHA-256 (hex) of a checkpoint's tensors (``state_dict`` and ``extras``: name, dtype,
    shape and values, by sorted name). Unlike :func:`file_hash` it leaves out the recorded
    training configuration, whose output and data paths differ between two otherwise
    bit-identical trainings.

    Raises:
        CheckpointError: the file is not a readable checkpoint.
    """
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
        sections = [(name, dict(payload[name])) for name in ("state_dict", "extras")]
    except Exception as exc:
        raise CheckpointError(f"{path}: not a readable checkpoint ({_load_failure(exc)})") from None
    h = hashlib.sha256()
    for section, tensors in sections:
        for name in sorted(tensors):
            t = tensors[name].detach().cpu().contiguous()
            h.update(f"\0{section}/{name}\0{t.dtype}\0{tuple(t.shape)}\0".encode())
            h.update(t.view(torch.uint8).numpy().tobytes() if t.numel() else b"")
    return h.hexdigest()


def same_network(path: str | os.PathLike[str], recorded: str) -> bool:
    """Whether ``recorded`` (an arbiter's ``intent_hash`` / ``motion_hash``) names the network
    in ``path``: its :func:`weights_hash`, or the :func:`file_hash` that arbiters recorded
    before 2026-12-24."""
    return recorded in (weights_hash(path), file_hash(path))


def save_checkpoint(
    path: str | os.PathLike[str],
    kind: str,
    config: Mapping[str, Any],
    state_dict: Mapping[str, torch.Tensor],
    extras: Mapping[str, torch.Tensor] | None = None,
    data_hash: str = "",
) -> None:
    """Write a checkpoint atomically (temporary file in the same directory, then rename).

    Args:
        path: Output file.
        kind: Network name, checked on load.
        config: JSON-serialisable configuration that rebuilds the network.
        state_dict: Parameters and buffers.
        extras: Further tensors to keep with it.
        data_hash: Hash of the training data (:func:`sa_arm.data.content_hash` of each file).

    Raises:
        CheckpointError: a floating-point tensor holds NaN or inf, or ``path`` holds a file of
            another kind (an HDF5 file, another network's checkpoint); nothing is written.
    """
    path = Path(path)
    for section, tensors in (("state_dict", state_dict), ("extras", extras or {})):
        for name, value in tensors.items():
            if _non_finite(value):
                raise CheckpointError(
                    f"{path}: not written, {section} tensor {name!r} holds NaN or inf (a "
                    "diverged training run?); a file already there is left as it was"
                )
    try:
        check_overwrite(path, f"checkpoint:{kind}")
    except ValueError as exc:
        raise CheckpointError(f"not written: {exc}") from None
    payload = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "kind": str(kind),
        "package_version": __version__,
        "config": json.dumps(dict(config), sort_keys=True),
        "data_hash": str(data_hash),
        "state_dict": {k: v.detach().cpu().clone() for k, v in state_dict.items()},
        "extras": {k: v.detach().cpu().clone() for k, v in (extras or {}).items()},
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    with replacing_named(path) as tmp:  # the archive inside is named after `path`
        torch.save(payload, tmp)


def check_trained(out: str | os.PathLike[str], train_loss: float) -> None:
    """Refuse to save a network whose final training loss is NaN or inf (diverged, or a
    loss over no samples), before anything is written to ``out``.

    Raises:
        CheckpointError: naming ``out`` and the loss; a file already there is kept.
    """
    if not math.isfinite(train_loss):
        raise CheckpointError(
            f"{out}: not written, the final training loss is {train_loss} (diverged, or no "
            "sample entered the loss); a file already there is left as it was"
        )


def _other_kind(path: Path) -> str:
    """What ``path`` is if it plainly is no torch file: ``"an empty file (0 bytes)"``, ``"an
    HDF5 file (...)"``; "" otherwise (torch's own error then says what is wrong)."""
    if path.stat().st_size == 0:
        return "an empty file (0 bytes)"
    if sniff(path) == "hdf5":
        return "an HDF5 file (episodes or an expert dataset?)"
    return ""


def _load_failure(exc: Exception) -> str:
    """The reason in a ``torch.load`` failure, without torch's advice to load as code.

    A refused ``weights_only`` load explains itself after ``WeightsUnpickler error:`` and
    suggests ``weights_only=False`` or allow-listing classes, which would run what the file
    holds; only the first sentence of the reason is kept. Other failures keep the first
    sentence of their message (e.g. a truncated zip archive).
    """
    text = str(exc)
    found = re.search(r"WeightsUnpickler error:\s*(.+?)\s*(?:\n\s*\n|$)", text, re.S)
    reason = found.group(1) if found else text.strip().splitlines()[0] if text.strip() else ""
    reason = re.split(r"(?<=\.)\s+(?=[A-Z])", " ".join(reason.split()))[0]  # first sentence
    if len(reason) > MAX_REASON:
        reason = reason[: MAX_REASON - 3] + "..."
    return f"{type(exc).__name__}: {reason}"


def load_checkpoint(
    path: str | os.PathLike[str],
    kind: str,
    expected_config: Mapping[str, Any] | None = None,
    config_keys: Iterable[str] | None = None,
) -> Checkpoint:
    """Read and validate a checkpoint (``torch.load(..., weights_only=True)`` only).

    Args:
        path: Checkpoint file.
        kind: The network it must hold.
        expected_config: If given, values the stored configuration must have.
        config_keys: Keys of ``expected_config`` to compare (default: all of them).

    Raises:
        CheckpointError: missing or unreadable file, not a sa_arm checkpoint, another format
            version, another kind, an incompatible package version, or a configuration value
            that differs; the message names which and what was expected.
    """
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: no such checkpoint file")
    other = _other_kind(path)
    if other:
        raise CheckpointError(f"{path}: {other}, not a checkpoint")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:
        raise CheckpointError(
            f"{path}: not a readable checkpoint (corrupt, truncated, or holding more than "
            f"tensors and plain containers): {_load_failure(exc)}"
        ) from None
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise CheckpointError(f"{path}: not a sa_arm checkpoint (format field missing or wrong)")
    if payload.get("format_version") != FORMAT_VERSION:
        raise CheckpointError(
            f"{path}: checkpoint format version {payload.get('format_version')!r}, this package "
            f"reads {FORMAT_VERSION}"
        )
    if payload.get("kind") != kind:
        got = payload.get("kind")
        raise CheckpointError(f"{path}: holds the {got!r} network, expected {kind!r}")
    version = str(payload.get("package_version"))
    if not compatible_version(version, __version__):
        raise CheckpointError(
            f"{path}: written by sa_arm {version}, incompatible with this sa_arm {__version__} "
            f"(major.minor must match); retrain or install sa_arm {version}"
        )
    try:
        config = json.loads(payload["config"])
        state_dict = dict(payload["state_dict"])
        extras = dict(payload["extras"])
    except (KeyError, TypeError, json.JSONDecodeError) as exc:
        raise CheckpointError(f"{path}: malformed checkpoint ({exc!r})") from None
    if not isinstance(config, dict):
        raise CheckpointError(f"{path}: malformed checkpoint (config is not a JSON object)")
    _check_tensors(path, "state_dict", state_dict, floating=True)
    _check_tensors(path, "extras", extras, floating=False)
    if expected_config is not None:
        keys = list(config_keys) if config_keys is not None else list(expected_config)
        for key in keys:
            want = expected_config[key]
            have = config.get(key)
            if _normalise(have) != _normalise(want):
                raise CheckpointError(
                    f"{path}: config {key!r} is {have!r} in the checkpoint, expected {want!r}"
                )
    return Checkpoint(
        kind=kind,
        config=config,
        state_dict=state_dict,
        extras=extras,
        data_hash=str(payload.get("data_hash", "")),
        package_version=version,
    )


def check_sds(
    path: str | os.PathLike[str], state: Mapping[str, Any], buffers: Sequence[str], effect: str
) -> None:
    """Refuse normalisation SDs that are not all > 0 in the ``buffers`` of ``state`` (a loaded
    checkpoint's state dict; a missing buffer passes): the networks divide or multiply by them,
    and an SD of 0 loads without error and gives NaN or constant outputs.

    Args:
        effect: What such an SD does in this network (for the message).

    Raises:
        CheckpointError: naming ``path``, the buffer and how many of its SDs are <= 0.
    """
    for name in buffers:
        t = state.get(name)
        if isinstance(t, torch.Tensor) and not bool((t > 0).all()):
            raise CheckpointError(
                f"{path}: normalisation {name!r} holds {int((~(t > 0)).sum())} SD(s) <= 0 "
                f"({effect}); retrain it"
            )


FLOAT32_MAX = float(torch.finfo(torch.float32).max)
"""Largest float32 [-]: the networks hold float32, so a wider value beyond it loads as inf."""


def _beyond_float32(value: torch.Tensor) -> int:
    """How many values of a floating tensor wider than float32 lie beyond float32's range."""
    if not value.is_floating_point() or value.element_size() <= 4:
        return 0
    return int((value.abs() > FLOAT32_MAX).sum())


def _non_finite(value: torch.Tensor) -> int:
    """How many NaN or inf values a floating-point tensor holds (0 for other dtypes)."""
    return int((~torch.isfinite(value)).sum()) if value.is_floating_point() else 0


def _check_tensors(path: Path, section: str, tensors: Mapping[Any, Any], floating: bool) -> None:
    """Refuse a section entry that is not a tensor, a non-floating tensor where the networks
    hold only floating point (``floating``: ``load_state_dict`` would cast integers into the
    parameters silently), a floating tensor with NaN or inf (a diverged training run), or a
    wider ``state_dict`` tensor (float64) with values beyond float32's range (inf once in the
    network).

    Raises:
        CheckpointError: naming the section, the tensor and what is wrong with it.
    """
    for name, value in tensors.items():
        where = f"{path}: {section} tensor {name!r}"
        if not isinstance(value, torch.Tensor):
            raise CheckpointError(f"{where} is a {type(value).__name__}, not a tensor")
        if floating and not value.is_floating_point():
            raise CheckpointError(f"{where} has dtype {value.dtype}, expected floating point")
        bad = _non_finite(value)
        if bad:
            raise CheckpointError(
                f"{where} holds {bad} NaN or inf value(s) of {value.numel()} (a diverged "
                "training run?)"
            )
        huge = _beyond_float32(value) if floating else 0  # extras may be used in float64
        if huge:
            raise CheckpointError(
                f"{where} holds {huge} value(s) of {value.numel()} beyond float32's range "
                f"(|x| > {FLOAT32_MAX:.3g}): inf in the float32 network"
            )


def _normalise(value: Any) -> Any:
    return json.loads(json.dumps(value))
