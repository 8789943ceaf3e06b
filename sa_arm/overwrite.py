"""Refusing to replace a file of another kind: an episode file or a network's checkpoint is
never overwritten by an output of something else (a JSON table, another network).

The kind is told from the file's first bytes (HDF5 and zip signatures), and for a zip archive
from the ``kind`` a sa_arm checkpoint records (read with ``weights_only=True``, never
unpickled). An empty file, a zip archive that does not read as tensors (a truncated
checkpoint) and a file of no known kind (text) hold nothing to lose here and may be replaced;
an HDF5 file is kept even when it does not open (a damaged episode file may be recoverable).
"""

from __future__ import annotations

import os
from pathlib import Path

HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"
"""The first 8 bytes of an HDF5 superblock."""
HDF5_OFFSETS = (0, 512, 1024, 2048, 4096, 8192, 16384, 32768, 65536)
"""Byte offsets [B] where HDF5 looks for its superblock (0, then after a user block of 512 B
times a power of two)."""
ZIP_SIGNATURE = b"PK\x03\x04"
"""The first 4 bytes of a zip archive (the container of ``torch.save``)."""

TEXT = "text"
"""What a JSON, markdown or HTML output writes."""
EXPERT = "expert"
"""What ``sa-arm expert`` writes: an HDF5 expert dataset (root attribute ``format``)."""
EXPERT_THERE = "an expert dataset (HDF5)"


def sniff(path: Path) -> str | None:
    """``"hdf5"``, ``"zip"``, or None (another kind, empty, or unreadable) for the file ``path``."""
    try:
        with open(path, "rb") as f:
            head = f.read(len(ZIP_SIGNATURE))
            if head == ZIP_SIGNATURE:
                return "zip"
            for offset in HDF5_OFFSETS:
                f.seek(offset)
                if f.read(len(HDF5_SIGNATURE)) == HDF5_SIGNATURE:
                    return "hdf5"
    except OSError:
        return None
    return None


def checkpoint_kind(path: Path) -> str | None:
    """The network a readable torch file holds: a sa_arm checkpoint's ``kind``, ``""`` for
    another tool's readable torch file, None if it cannot be read as tensors and containers."""
    import torch

    from sa_arm.policy.checkpoint import FORMAT  # that module imports this one

    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception:
        return None
    if isinstance(payload, dict) and payload.get("format") == FORMAT:
        return str(payload.get("kind"))
    return ""


def hdf5_kind(path: Path) -> str:
    """What an HDF5 file holds: an expert dataset (root ``format``), episodes (a ``/data``
    group), or something else."""
    import h5py

    from sa_arm.expert.dataset import FORMAT

    try:
        with h5py.File(path, "r") as f:
            value = f.attrs.get("format")
            episodes = "data" in f
    except (OSError, RuntimeError, ValueError):
        return "an unreadable HDF5 file"
    if (value.decode() if isinstance(value, bytes) else value) == FORMAT:
        return EXPERT_THERE
    return "an episode file (HDF5)" if episodes else "an HDF5 file"


def what_is_there(path: Path) -> str | None:
    """A description of the valuable file at ``path`` (None: nothing to lose there)."""
    kind = sniff(path)
    if kind == "hdf5":
        return hdf5_kind(path)
    if kind == "zip":
        network = checkpoint_kind(path)
        if network:
            return f"a checkpoint of the {network!r} network"
        if network == "":
            return "a torch file that is not a sa_arm checkpoint"
    return None


def check_overwrite(path: str | os.PathLike[str], writes: str, flag: str = "") -> None:
    """Refuse to replace the file ``path`` with an output of another kind.

    Args:
        path: The output about to be written.
        writes: :data:`TEXT`, :data:`EXPERT`, or ``"checkpoint:<kind>"`` for a checkpoint of
            that network.
        flag: The command-line flag naming ``path`` (for the message), or "".

    Raises:
        ValueError: ``path`` holds an HDF5 file (but an expert dataset replaced by one), a
            checkpoint of another network, or another tool's torch file; names the file, what
            it holds and what would replace it.
    """
    out = Path(path)
    if not out.is_file() or out.stat().st_size == 0:
        return
    there = what_is_there(out)
    if there is None:
        return
    if writes.startswith("checkpoint:"):
        network = writes.split(":", 1)[1]
        if there == f"a checkpoint of the {network!r} network":
            return  # retraining the same network replaces it, as intended
        new = f"a checkpoint of the {network!r} network"
    elif writes == EXPERT:
        if there == EXPERT_THERE:
            return  # regenerating the dataset replaces it, as intended
        new = "an expert dataset"
    else:
        new = "a text output"
    name = f"{flag} {out}" if flag else str(out)
    raise ValueError(
        f"{name}: holds {there}; it would be replaced by {new} (give another path, or delete "
        "the file first)"
    )
