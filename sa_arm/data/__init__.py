"""Episodes on disk: the schema, the in-memory :class:`Episode`, an append-safe HDF5 writer
and a validating reader.

Layout (robomimic-like) and per-step fields: :mod:`sa_arm.data.schema`. Usage::

    ep = Episode.from_steps(step_dicts, scene=scene, operator=params, mode="learned",
                            seed=seed, world="planar", participant="T03", outcome="success",
                            success=True, completion_time=12.3, key=f"learned/{seed}")
    with EpisodeWriter("runs/eval.hdf5", env_args) as w:   # appends; crash-safe commits
        if not w.has(ep.attrs["key"]):
            w.append(ep)
    with EpisodeFile("runs/eval.hdf5") as f:
        good = list(f.episodes(skip_bad=True))             # f.problems names the bad ones
        a_u, lengths = f.padded("a_u")                     # (episodes, T_max, 2), (episodes,)
"""

from sa_arm.data.content_hash import content_hash
from sa_arm.data.episode import Episode
from sa_arm.data.errors import (
    DuplicateEpisodeError,
    EnvArgsMismatchError,
    EpisodeError,
    Problem,
    WriterBusyError,
)
from sa_arm.data.reader import EpisodeFile
from sa_arm.data.schema import (
    EPISODE_ATTRS,
    FORMAT_VERSION,
    KEY_ATTR,
    REQUIRED_FIELDS,
    STEP_FIELDS,
    AttrSpec,
    FieldSpec,
    episode_name,
)
from sa_arm.data.writer import EpisodeWriter, write_episodes
from sa_arm.errors import DataFileError

__all__ = [
    "EPISODE_ATTRS",
    "FORMAT_VERSION",
    "KEY_ATTR",
    "REQUIRED_FIELDS",
    "STEP_FIELDS",
    "AttrSpec",
    "DataFileError",
    "DuplicateEpisodeError",
    "EnvArgsMismatchError",
    "Episode",
    "EpisodeError",
    "EpisodeFile",
    "EpisodeWriter",
    "FieldSpec",
    "Problem",
    "WriterBusyError",
    "content_hash",
    "episode_name",
    "write_episodes",
]
