"""``sa-arm replay``: a recorded episode as a meshcat animation, and a self-contained HTML file.

The episode's scene is drawn by the viewer of its world (:class:`~sa_arm.viz.planar_viewer.
PlanarViewer` or :class:`~sa_arm.viz.arm_viewer.ArmViewer`, the arm posed by
:class:`~sa_arm.viz.arm_poser.ArmPoser`); one frame per step, throttled to ``fps``, is recorded
as a :class:`meshcat.animation.Animation`. The alpha trail is revealed chunk by chunk and
heatmaps (when the file has them) are switched on at their time, both through visibility
tracks. With ``--html`` the page is written by :func:`sa_arm.viz.html.write_html`: it opens in
any browser with no Python and no network.
"""

from __future__ import annotations

import math
import sys
import time
from typing import Any

import meshcat
import numpy as np

from sa_arm.data import EpisodeFile
from sa_arm.errors import DataFileError
from sa_arm.viz.commands import ReplayConfig, check_hold
from sa_arm.viz.constants import FPS, HEATMAP_RATE, TRAIL_CHUNK
from sa_arm.viz.frame import SHAPE, AnimationRecorder, Frame, apply
from sa_arm.viz.html import write_html
from sa_arm.viz.overlay import Overlay, OverlayState
from sa_arm.viz.planar_viewer import PlanarViewer
from sa_arm.viz.server import MeshcatServer
from sa_arm.viz.track import Track, track_of
from sa_arm.worlds.arm.constants import TABLE_TOP_Z
from sa_arm.worlds.arm.table_frame import base_to_planar


def load_track(path: str, index: int) -> Track:
    """Episode ``index`` of the file at ``path`` as a :class:`Track`.

    Raises:
        DataFileError: the file is missing or not an episode file, or ``index`` is not one of
            its episodes (the message gives the valid range).
    """
    with EpisodeFile(path) as f:
        n = len(f)
        if not 0 <= int(index) < n:
            valid = f"0..{n - 1}" if n else "none: the file is empty"
            raise DataFileError(f"{path}: no episode {index}; valid indices: {valid}")
        return track_of(f.load(int(index)))


def frame_steps(times: np.ndarray, fps: float) -> list[int]:
    """Step indices kept when throttling steps at ``times`` [s] to ``fps`` [1/s] (the first
    step, then each step that starts a new animation frame, and the last step)."""
    if not (math.isfinite(fps) and fps > 0):
        raise ValueError(f"fps: expected a finite rate > 0, got {fps}")
    keep, last = [], -1
    for i, t in enumerate(times):
        n = math.floor(t * fps + 1e-9)
        if n > last:
            keep.append(i)
            last = n
    if keep[-1] != len(times) - 1:
        keep.append(len(times) - 1)
    return keep


def overlay_state(track: Track, t: int) -> OverlayState:
    """Overlay state of step ``t`` (arrows at the end effector's height on the arm)."""
    height = 0.02
    if track.ee_position is not None:
        height = float(track.ee_position[t, 2] - TABLE_TOP_Z)
    position = track.position[t]
    if track.ee_position is not None:
        position = base_to_planar(track.ee_position[t, :2])
    return OverlayState(
        position=position,
        height=height,
        a_u=track.a_u[t],
        a_r=track.a_r[t],
        a_s=track.a_s[t],
        alpha=float(track.alpha[t]),
        objects=track.objects[t],
        object_sides=track.scene.object_sides,
        scores=None if track.scores is None else track.scores[t],
    )


class _Replay:
    """Builds the scene and the animation of one track on a visualizer."""

    def __init__(self, track: Track, collision: bool, debug_target: bool) -> None:
        self.track = track
        self.poser = None
        if track.world == "arm":
            from sa_arm.viz.arm_poser import ArmPoser
            from sa_arm.viz.arm_viewer import ArmViewer

            self.poser = ArmPoser(track.scene)
            self.viewer: Any = ArmViewer(self.poser.model, track.scene, collision, debug_target)
        else:
            self.viewer = PlanarViewer(track.scene, debug_target)
        self.overlay: Overlay = self.viewer.overlay

    def frame(self, t: int) -> Frame:
        state = overlay_state(self.track, t)
        if self.poser is not None:
            return self.viewer.frame(self.poser.pose(self.track, t), state)
        return self.viewer.frame(state)

    def setup(self, vis: meshcat.Visualizer) -> None:
        if self.poser is not None:
            self.viewer.setup(vis, self.poser.pose(self.track, 0))
        else:
            self.viewer.setup(vis)
        apply(vis, self.frame(0))

    def chunks(self, vis: meshcat.Visualizer, rec: AnimationRecorder) -> None:
        """The alpha trail (per :data:`TRAIL_CHUNK`) and heatmaps (per 1/HEATMAP_RATE),
        switched on at their start time."""
        tr = self.track
        points = np.array([overlay_state(tr, t).position for t in range(len(tr))])
        edges = np.arange(0.0, tr.time[-1] + TRAIL_CHUNK, TRAIL_CHUNK)
        for j, start in enumerate(edges):
            idx = np.flatnonzero((tr.time >= start) & (tr.time <= start + TRAIL_CHUNK))
            if len(idx) < 1:
                continue
            idx = np.append(idx, min(idx[-1] + 1, len(tr) - 1))
            path = self.overlay.node(f"trail/chunk_{j}")
            vis[f"{path}/{SHAPE}"].set_object(self.overlay.trail_object(points[idx], tr.alpha[idx]))
            self._switch_on(rec, path, float(tr.time[idx[0]]), None)
        if tr.heatmaps is None:
            return
        keep = frame_steps(tr.time, HEATMAP_RATE)
        for j, t in enumerate(keep):
            path = self.overlay.node(f"heatmap/h_{j}")
            vis[f"{path}/{SHAPE}"].set_object(self.overlay.heatmap_object(tr.heatmaps[t]))
            vis[f"{path}/{SHAPE}"].set_transform(self.overlay.heatmap_pose())
            end = float(tr.time[keep[j + 1]]) if j + 1 < len(keep) else None
            self._switch_on(rec, path, float(tr.time[t]), end)

    @staticmethod
    def _switch_on(rec: AnimationRecorder, path: str, start: float, end: float | None) -> None:
        for t, on in ((0.0, start <= 0.0), (start, True)) + (((end, False),) if end else ()):
            f = Frame()
            f.prop(path, "visible", on)
            rec.add(t, f)


def build_replay(
    vis: meshcat.Visualizer,
    track: Track,
    fps: float = FPS,
    collision: bool = False,
    debug_target: bool = False,
    autoplay: bool = True,
) -> dict[str, Any]:
    """Draw ``track``'s scene on ``vis`` and set its animation; returns ``{"frames", ...}``."""
    replay = _Replay(track, collision, debug_target)
    replay.setup(vis)
    rec = AnimationRecorder(fps)
    replay.chunks(vis, rec)
    steps = frame_steps(track.time, fps)
    for t in steps:
        rec.add(float(track.time[t]), replay.frame(t))
    vis.set_animation(rec.animation(vis), play=autoplay, repetitions=1)
    return {"frames": len(steps), "steps": len(track), "duration_s": float(track.time[-1])}


def replay(cfg: ReplayConfig) -> dict[str, Any]:
    """Replay episode ``cfg.episode`` of ``cfg.episodes`` (see :class:`ReplayConfig`).

    Returns:
        ``{"world", "frames", "steps", "duration_s", "url", "html", "html_bytes",
        "export_s"}`` (``html*`` only with ``--html``; ``url`` only if the server was held
        open, since it is shut down when this returns).
    """
    check_hold(cfg.hold)  # before any work: a bad value costs nothing
    track = load_track(cfg.episodes, cfg.episode)
    t0 = time.perf_counter()
    with MeshcatServer() as server:
        vis = server.visualizer()
        info = {
            "world": track.world,
            **build_replay(vis, track, cfg.fps, cfg.collision, cfg.debug_target, cfg.autoplay),
            "url": server.web_url,
        }
        if cfg.html:
            info["html"] = cfg.html
            info["html_bytes"] = write_html(vis, cfg.html, compress=cfg.compress)
            info["export_s"] = time.perf_counter() - t0
        hold = cfg.hold if cfg.hold is not None else (0.0 if cfg.html else -1.0)
        if hold != 0:
            print(
                f"meshcat replay at {server.web_url}"
                + (" (Ctrl-C to stop)" if hold < 0 else f" for {hold:g} s"),
                file=sys.stderr,
            )
            _hold(hold)
        else:
            del info["url"]  # the server stops on leaving this block: the URL would be dead
    return info


HOLD_SLICE = 3600.0
"""Longest single sleep [s] of :func:`_hold` (``time.sleep`` overflows above ~9.2e9 s)."""


def _hold(seconds: float) -> None:
    """Sleep ``seconds`` [s] (negative: until Ctrl-C); Ctrl-C ends it quietly.

    Raises:
        ValueError: ``seconds`` is not finite (:func:`sa_arm.viz.commands.check_hold`).
    """
    check_hold(seconds)
    try:
        if seconds < 0:
            while True:
                time.sleep(HOLD_SLICE)
        deadline = time.monotonic() + seconds
        while (left := deadline - time.monotonic()) > 0:
            time.sleep(min(left, HOLD_SLICE))
    except KeyboardInterrupt:
        pass
