"""Scene updates as data: a :class:`Frame` of commands, applied live or recorded as animation.

The viewers compute a :class:`Frame` (node transforms, properties, new objects) from a state;
:func:`apply` sends it to a live meshcat server, :class:`AnimationRecorder` turns a sequence of
frames into a :class:`meshcat.animation.Animation` (position / quaternion / scale / visibility
tracks). Frames are plain data, so a render process can apply them for the control loop
(:mod:`sa_arm.viz.render_worker`, which sends them encoded as bytes, never pickled).

Animated nodes are *groups*: meshcat binds an animation to the object at a path when the
animation is loaded, and ``set_object`` replaces that object; so objects are always set one
level below the animated path (``<node>/shape``) and only groups are animated.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import meshcat
import meshcat.animation
import numpy as np
from meshcat import transformations as tf

SHAPE = "shape"
"""Child of every animated group that holds its object."""


@dataclass
class Frame:
    """One scene update: ``(kind, path, payload)`` commands in order.

    Kinds: ``transform`` (4x4 matrix), ``property`` (``(key, value)``), ``object`` (a
    :class:`meshcat.geometry.Object`), ``delete`` (None). Paths are relative to meshcat's root.
    """

    commands: list[tuple[str, str, Any]] = field(default_factory=list)

    def transform(self, path: str, matrix: np.ndarray) -> None:
        self.commands.append(("transform", path, np.asarray(matrix, dtype=np.float64)))

    def prop(self, path: str, key: str, value: Any) -> None:
        self.commands.append(("property", path, (key, value)))

    def object(self, path: str, obj: Any) -> None:
        self.commands.append(("object", path, obj))

    def delete(self, path: str) -> None:
        self.commands.append(("delete", path, None))

    def extend(self, other: Frame) -> None:
        self.commands.extend(other.commands)

    def transforms(self) -> dict[str, np.ndarray]:
        """The last transform of each path."""
        return {p: v for k, p, v in self.commands if k == "transform"}

    def __len__(self) -> int:
        return len(self.commands)


def apply(vis: meshcat.Visualizer, frame: Frame) -> None:
    """Send every command of ``frame`` to the server of ``vis`` (one round trip each)."""
    for kind, path, payload in frame.commands:
        node = vis[path]
        if kind == "transform":
            node.set_transform(payload)
        elif kind == "property":
            node.set_property(*payload)
        elif kind == "object":
            node.set_object(payload)
        elif kind == "delete":
            node.delete()
        else:
            raise ValueError(f"frame command: unknown kind {kind!r}")


def decompose(matrix: np.ndarray) -> tuple[list[float], list[float], list[float]]:
    """Position, quaternion (x, y, z, w: three.js order) and scale of a 4x4 transform."""
    m = np.asarray(matrix, dtype=float)
    scale = np.linalg.norm(m[:3, :3], axis=0)
    rot = np.eye(4)
    rot[:3, :3] = m[:3, :3] / np.where(scale > 1e-12, scale, 1.0)
    w, x, y, z = tf.quaternion_from_matrix(rot)
    return m[:3, 3].tolist(), [float(x), float(y), float(z), float(w)], scale.tolist()


_VECTOR_PROPS = ("position", "scale")
FRAME_DECIMALS = 9
"""Decimals kept of a key's (fractional) frame number: 1e-9 frame is far below a microsecond."""


class AnimationRecorder:
    """Collects frames at times [s] and builds a meshcat animation of them.

    Transforms become ``position`` and ``quaternion`` tracks (plus ``scale`` where any frame
    scaled the node); ``visible`` becomes a boolean track; ``position`` / ``scale`` properties
    become vector tracks. Objects cannot be animated: set them before recording.

    Keys are placed at the exact recorded time: a key's frame number is ``time * fps``, kept
    fractional (meshcat sends key times as msgpack floats and three.js's
    ``AnimationClip.parse`` divides them by the clip's fps, so a key at frame 1.5 plays at
    1.5 / fps s). Rounding them to whole frames put 20 Hz steps 2, 1, 2, 1 ... frames apart at
    30 fps, so the replayed speed alternated between 0.75x and 1.5x the recorded one.

    Args:
        fps: Frame rate of the animation clock [1/s] (the unit of key times; nothing is
            snapped to it).
        decimals: Decimals kept of every animated value (smaller files).
    """

    def __init__(self, fps: float = 30.0, decimals: int = 5) -> None:
        self.fps = float(fps)
        self.decimals = int(decimals)
        self._tracks: dict[str, dict[str, tuple[str, list[float], list[Any]]]] = {}
        self._scaled: set[str] = set()
        self.frames = 0
        self.last_frame = -1.0

    def _key(self, path: str, name: str, jstype: str, frame: float, value: Any) -> None:
        tracks = self._tracks.setdefault(path, {})
        _, frames, values = tracks.setdefault(name, (jstype, [], []))
        if frames and frames[-1] == frame:
            values[-1] = value
        else:
            frames.append(frame)
            values.append(value)

    def add(self, time: float, frame: Frame) -> float:
        """Record ``frame`` at ``time`` [s]; returns its (fractional) animation frame number."""
        n = round(float(time) * self.fps, FRAME_DECIMALS)
        r = self.decimals
        for kind, path, payload in frame.commands:
            if kind == "transform":
                pos, quat, scale = decompose(payload)
                self._key(path, "position", "vector3", n, [round(v, r) for v in pos])
                self._key(path, "quaternion", "quaternion", n, [round(v, r) for v in quat])
                if path in self._scaled or not np.allclose(scale, 1.0, atol=1e-9):
                    self._scaled.add(path)
                self._key(path, "scale", "vector3", n, [round(v, r) for v in scale])
            elif kind == "property":
                key, value = payload
                if key == "visible":
                    self._key(path, "visible", "boolean", n, bool(value))
                elif key in _VECTOR_PROPS:
                    self._key(path, key, "vector3", n, [round(float(v), r) for v in value])
                else:
                    raise ValueError(f"property {key!r} of {path} cannot be animated")
            else:
                raise ValueError(f"{kind} commands cannot be animated ({path}); set them first")
        self.frames += 1
        self.last_frame = max(self.last_frame, n)
        return n

    def animation(self, vis: meshcat.Visualizer) -> meshcat.animation.Animation:
        """The meshcat animation of everything recorded, for ``vis.set_animation``."""
        anim = meshcat.animation.Animation(default_framerate=self.fps)
        for path, tracks in self._tracks.items():
            node = anim.at_frame(vis, 0)[path]
            clip = node.get_clip()
            for name, (jstype, frames, values) in tracks.items():
                if name == "scale" and path not in self._scaled:
                    continue
                clip.tracks[name] = meshcat.animation.AnimationTrack(
                    name, jstype, list(frames), list(values)
                )
        return anim
