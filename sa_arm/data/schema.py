"""The episode file schema: every per-step field and every attribute, in one place.

An episode file is HDF5 in a robomimic-like layout::

    /data                   attrs: env_args (JSON str), total (int, steps over all episodes),
                                   format_version (int), sa_arm_version (str)
    /data/demo_<k>          attrs: see EPISODE_ATTRS, plus any extra JSON-able scalars
    /data/demo_<k>/<field>  one dataset per per-step field, shape (num_samples, *shape)
    /mask/<split>           1-D bytes dataset of episode names (e.g. b"demo_0")

Per-step fields are listed in :data:`STEP_FIELDS` (name -> :class:`FieldSpec`). Fields not in the
schema ("extras") are allowed and stored as-is, provided they are numeric (bool, int, uint or
float) and have one row per step.
"""

from __future__ import annotations

import re
from typing import NamedTuple

import numpy as np

FORMAT_VERSION: int = 1
"""Version of the layout described here; readers refuse files of a newer version."""

EPISODE_PREFIX: str = "demo_"
"""Episode groups are named ``demo_<k>`` with k = 0, 1, 2, ... (robomimic's convention)."""

DATA_GROUP: str = "data"
MASK_GROUP: str = "mask"

_EPISODE_RE = re.compile(rf"^{EPISODE_PREFIX}(0|[1-9][0-9]*)$")


class FieldSpec(NamedTuple):
    """One per-step dataset of an episode.

    Attributes:
        name: Dataset name inside the episode group.
        dtype: Stored dtype (writers cast losslessly to it; readers require it exactly).
        shape: Per-step shape; the dataset has shape ``(num_samples, *shape)``.
        required: Whether every episode must have it.
        unit: Physical unit ("1" for dimensionless, "" for flags and indices).
        doc: What it is.
        bounds: Inclusive (low, high) every value must lie in, or None.
    """

    name: str
    dtype: np.dtype
    shape: tuple[int, ...]
    required: bool
    unit: str
    doc: str
    bounds: tuple[float, float] | None = None

    @property
    def finite(self) -> bool:
        """Float fields of the schema must be finite (no NaN or inf)."""
        return self.dtype.kind == "f"


_F = np.dtype(np.float64)
_I = np.dtype(np.int32)
_B = np.dtype(np.bool_)


def _specs(*specs: FieldSpec) -> dict[str, FieldSpec]:
    return {s.name: s for s in specs}


STEP_FIELDS: dict[str, FieldSpec] = _specs(
    FieldSpec("time", _F, (), True, "s", "Time since the episode started (strictly increasing)."),
    FieldSpec("position", _F, (2,), True, "m", "Planar gripper position."),
    FieldSpec("velocity", _F, (2,), True, "m/s", "Planar gripper velocity."),
    FieldSpec("a_u", _F, (2,), True, "m/s", "Operator (user) velocity command."),
    FieldSpec("a_r", _F, (2,), True, "m/s", "Robot (motion net) velocity command."),
    FieldSpec("a_s", _F, (2,), True, "m/s", "Shared command sent to the world."),
    FieldSpec("alpha", _F, (), True, "1", "Arbitration weight (0 user, 1 robot).", (0.0, 1.0)),
    FieldSpec("grasp", _B, (), True, "", "Grasp button pressed this step."),
    FieldSpec("phase", _I, (), True, "", "Task phase (sa_arm.worlds.base.Phase).", (0, 4)),
    FieldSpec("held", _I, (), True, "", "Index of the held object, -1 if none.", (-1, 3)),
    FieldSpec(
        "intent_scores", _F, (4,), False, "1", "Per-object intent scores (when a model ran)."
    ),
    FieldSpec(
        "g_star",
        _I,
        (),
        False,
        "",
        "Predicted goal object g* (argmax of the intent window sums) the mode assisted toward "
        "while reaching (while carrying it assists toward the place location), when the mode "
        "predicted one.",
        (0, 3),
    ),
    FieldSpec("goal_position", _F, (2,), True, "m", "Position of the true current goal."),
    FieldSpec(
        "goal_index", _I, (), True, "", "True goal: 0-3 an object, 4 the place location.", (0, 4)
    ),
    FieldSpec("contact", _B, (), True, "", "The gripper touched an obstacle this step."),
    FieldSpec("fallback", _B, (), True, "", "The policy fell back to direct control."),
    # --- arm world only ---
    FieldSpec("joint_q", _F, (7,), False, "rad", "Arm joint positions (arm world)."),
    FieldSpec("joint_qd", _F, (7,), False, "rad/s", "Arm joint velocities (arm world)."),
    FieldSpec("ee_position", _F, (3,), False, "m", "End-effector position (arm world)."),
    FieldSpec("ik_failed", _B, (), False, "", "Differential IK found no solution (arm world)."),
)
"""Every known per-step field, name -> spec. Order is the documentation order."""

REQUIRED_FIELDS: tuple[str, ...] = tuple(n for n, s in STEP_FIELDS.items() if s.required)
ARM_FIELDS: tuple[str, ...] = ("joint_q", "joint_qd", "ee_position", "ik_failed")

EXTRA_DTYPE_KINDS: str = "biuf"
"""dtype kinds allowed for extra (unknown) per-step fields: bool, int, uint, float."""


class AttrSpec(NamedTuple):
    """One per-episode attribute.

    Attributes:
        name: Attribute name on the episode group.
        kind: Python type of the value in memory (``dict`` values are stored as JSON strings).
        unit: Physical unit, or "".
        doc: What it is.
    """

    name: str
    kind: type
    unit: str
    doc: str


EPISODE_ATTRS: dict[str, AttrSpec] = {
    a.name: a
    for a in (
        AttrSpec("num_samples", int, "steps", "Steps in the episode (rows of every dataset)."),
        AttrSpec("scene", dict, "", "The scene (sa_arm.scene.Scene.to_dict), JSON on disk."),
        AttrSpec("operator", dict, "", "Operator parameters, JSON on disk."),
        AttrSpec("mode", str, "", "Shared-control mode (e.g. 'direct', 'learned@2')."),
        AttrSpec("seed", int, "", "Seed of the episode."),
        AttrSpec("sa_arm_version", str, "", "sa_arm version that recorded the episode."),
        AttrSpec("world", str, "", "World name ('planar' or 'arm')."),
        AttrSpec("participant", str, "", "Simulated participant or operator name."),
        AttrSpec("outcome", str, "", "How it ended: the Outcome name in lower case (success)."),
        AttrSpec("success", bool, "", "Whether the task was completed."),
        AttrSpec("completion_time", float, "s", "Time at the end of the episode."),
    )
}
"""Required per-episode attributes, name -> spec. ``num_samples`` is derived from the data."""

JSON_ATTRS: tuple[str, ...] = tuple(n for n, a in EPISODE_ATTRS.items() if a.kind is dict)

KEY_ATTR: str = "key"
"""Optional extra attribute identifying an episode for resume (see EpisodeWriter.has)."""

FILE_ATTRS: tuple[str, ...] = ("env_args", "total", "format_version", "sa_arm_version")
"""Required attributes of the ``/data`` group."""


def episode_name(index: int) -> str:
    """Group name of episode ``index`` (``demo_<index>``)."""
    return f"{EPISODE_PREFIX}{int(index)}"


def episode_index(name: str) -> int | None:
    """Index ``k`` of a group named ``demo_<k>``, or None if ``name`` is not an episode name."""
    m = _EPISODE_RE.match(name)
    return int(m.group(1)) if m else None


def describe() -> str:
    """The per-step schema as a plain-text table (name, dtype, shape, required, unit, doc)."""
    rows = [
        f"{s.name:14s} {s.dtype.name:8s} {s.shape!s:6s} "
        f"{'required' if s.required else 'optional':8s} [{s.unit}] {s.doc}"
        for s in STEP_FIELDS.values()
    ]
    return "\n".join(rows)
