"""``sa-arm view``: a live episode in meshcat, rendered off the control loop.

One shared-control episode runs in the chosen world (a simulated participant in direct control
by default, or the scripted operator), paced to real time. At most ``fps`` times per second of
wall time the loop builds a :class:`~sa_arm.viz.frame.Frame` from the world's state (MuJoCo
``xpos/xmat`` and ``geom_xpos/geom_xmat`` on the arm) and hands it to a
:class:`~sa_arm.viz.render_worker.RenderWorker` process, which does the meshcat round trips; a
frame the worker has no time for is dropped, never waited for. The server and the worker are
always shut down (``try``/``finally``).
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from sa_arm.errors import UnknownNameError
from sa_arm.modes import (
    FallbackDirect,
    ModeConfig,
    build_live_mode,
    check_mode,
    preflight_modes,
)
from sa_arm.operators.base import (
    Operator,
    OperatorCommand,
    device_speed,
    read_only,
    validated_act,
)
from sa_arm.scene import Scene, check_family, sample_scene
from sa_arm.viz.commands import ViewConfig, check_hold
from sa_arm.viz.constants import HEATMAP_RATE
from sa_arm.viz.frame import SHAPE, Frame
from sa_arm.viz.overlay import OverlayState
from sa_arm.worlds.base import PlanarView, assistance_view

OPERATORS = ("participant", "scripted")
TRAIL_PERIOD = 0.5
"""Wall time [s] between redraws of the live alpha trail."""


class ScriptedAdapter:
    """The arm's scripted operator (:mod:`sa_arm.worlds.arm.scripted`) as an Operator."""

    def reset(self, scene: Scene) -> None:
        from sa_arm.worlds.arm.scripted import ScriptedOperator

        self._op = ScriptedOperator(scene)

    def act(self, view: PlanarView) -> OperatorCommand:
        return OperatorCommand(*self._op.act(view))


def make_operator(kind: str, participant: str, seed: int) -> Operator:
    """The operator of a live episode: ``participant``, ``scripted`` or ``module:factory``."""
    if ":" in kind:
        from sa_arm.rollout import load_factory, operator_from_factory

        return operator_from_factory(load_factory(kind), seed, kind)
    if kind == "participant":
        from sa_arm.operators.participant import SimulatedParticipant
        from sa_arm.operators.population import participant as lookup

        return SimulatedParticipant(lookup(participant), seed)
    if kind == "scripted":
        return ScriptedAdapter()
    raise UnknownNameError("operator", kind, OPERATORS)


def make_world(name: str, max_steps: int) -> Any:
    if name == "planar":
        from sa_arm.worlds.planar import PlanarWorld

        return PlanarWorld(max_steps)
    if name == "arm":
        from sa_arm.worlds.arm.world import ArmWorld

        return ArmWorld(max_steps=max_steps)
    raise UnknownNameError("world", name, ("planar", "arm"))


class LiveScene:
    """A viewer of a running world: builds frames from its state (no meshcat calls)."""

    def __init__(self, world: Any, scene: Scene, collision: bool, debug_target: bool) -> None:
        from sa_arm.worlds.arm.constants import TABLE_TOP_Z

        self.world = world
        self.arm = hasattr(world, "data")
        self._table_z = TABLE_TOP_Z
        if self.arm:
            from sa_arm.viz.arm_viewer import ArmViewer

            self.viewer: Any = ArmViewer(world.model, scene, collision, debug_target)
        else:
            from sa_arm.viz.planar_viewer import PlanarViewer

            self.viewer = PlanarViewer(scene, debug_target)
        self.trail: list[np.ndarray] = []
        self.alphas: list[float] = []

    def setup(self, vis: Any) -> None:
        if self.arm:
            self.viewer.setup(vis, self.world.data)
        else:
            self.viewer.setup(vis)

    def state(self, view: PlanarView, a_u: np.ndarray, out: Any) -> OverlayState:
        height = 0.02
        if self.arm:
            height = float(self.world.ee_position()[2] - self._table_z)
        scores = None if out.scores is None else np.asarray(out.scores)[0]
        return OverlayState(
            view.position,
            height,
            a_u,
            out.a_r[0],
            out.a_s[0],
            float(out.alpha[0]),
            view.objects,
            view.object_sides,
            scores,
        )

    def frame(self, state: OverlayState) -> Frame:
        if self.arm:
            return self.viewer.frame(self.world.data, state)
        return self.viewer.frame(state)

    def extras(self, out: Any) -> Frame:
        """Heatmap texture (if the mode gives one) and the alpha trail so far."""
        f = Frame()
        ov = self.viewer.overlay
        heatmap = getattr(out, "heatmap", None)
        if heatmap is not None:
            f.object(ov.node(f"heatmap/{SHAPE}"), ov.heatmap_object(np.asarray(heatmap)[0]))
            f.transform(ov.node(f"heatmap/{SHAPE}"), ov.heatmap_pose())
        if len(self.trail) > 1:
            f.object(
                ov.node(f"trail/{SHAPE}"),
                ov.trail_object(np.array(self.trail), np.array(self.alphas)),
            )
        return f


def run_episode(
    world: Any,
    scene: Scene,
    operator: Operator,
    mode: str,
    render: Callable[[LiveScene, PlanarView, np.ndarray, Any], None] | None,
    live: LiveScene | None,
    realtime: bool,
) -> dict[str, Any]:
    """One shared-control episode; ``render(live, view, a_u, out)`` after every decision.

    Returns:
        ``steps``, ``outcome``, ``wall_s`` [s], and the fallback to direct control (alpha = 0)
        as an episode file records it: ``fallback`` (any step), ``fallback_steps`` [steps],
        ``fallback_from_step`` (0-based, None if none) and, if the mode could not be built
        (:class:`~sa_arm.modes.FallbackDirect`), ``fallback_reason``.
    """
    from sa_arm.rollout import _safe  # NaN / inf commands fall back as in the rollouts

    view = world.reset(scene)
    if live is not None:
        live.world = world
    operator.reset(scene)
    assist = build_live_mode(mode, ModeConfig(scenes=scene.family))
    if live is not None and hasattr(assist, "return_heatmap"):
        assist.return_heatmap = True  # the viewer draws the intent heatmap (LiveScene.extras)
    assist.reset(PlanarView.stack([assistance_view(world, view)]), targets=np.array([scene.target]))
    start = time.perf_counter()
    steps, result = 0, None
    fallback_steps, fallback_from = 0, None
    logged = np.zeros(1, dtype=bool)  # the fallback of this episode was logged
    while True:
        cmd = operator.act(read_only(view))  # as in the rollouts (BatchOfOperators)
        checked = validated_act(cmd, type(operator).__name__)
        a_u = device_speed(checked.velocity[None, :])
        networks_view = PlanarView.stack([assistance_view(world, view)])
        out = _safe(assist.step(networks_view, a_u), a_u, logged, steps)
        if bool(out.fallback[0]):
            fallback_steps += 1
            fallback_from = steps if fallback_from is None else fallback_from
        press = checked.grasp or bool(out.grasp is not None and out.grasp[0])
        result = world.step(out.a_s[0], press)
        steps += 1
        if render is not None and live is not None:
            render(live, result.view, a_u[0], out)
        view = result.view
        if result.done:
            break
        if realtime:
            lag = start + steps * world.dt - time.perf_counter()
            if lag > 0:
                time.sleep(lag)
    summary: dict[str, Any] = {
        "steps": steps,
        "outcome": result.outcome.name.lower(),
        "wall_s": time.perf_counter() - start,
        "fallback": fallback_steps > 0,
        "fallback_steps": fallback_steps,
        "fallback_from_step": fallback_from,
    }
    if isinstance(assist, FallbackDirect):
        summary["fallback_reason"] = assist.reason
    return summary


class Throttle:
    """Builds and submits frames at most ``fps`` times per wall-clock second."""

    def __init__(self, worker: Any, fps: float) -> None:
        self.worker = worker
        self.period = 1.0 / fps
        self.next = 0.0
        self.next_extra = 0.0
        self.frames = 0

    def __call__(self, live: LiveScene, view: PlanarView, a_u: np.ndarray, out: Any) -> None:
        now = time.perf_counter()
        live.trail.append(np.asarray(view.position, dtype=float))
        live.alphas.append(float(out.alpha[0]))
        if now < self.next:
            return
        self.next = now + self.period
        frame = live.frame(live.state(view, a_u, out))
        if now >= self.next_extra:
            self.next_extra = now + min(TRAIL_PERIOD, 1.0 / HEATMAP_RATE)
            frame.extend(live.extras(out))
        self.frames += self.worker.submit(frame)


def view(cfg: ViewConfig) -> dict[str, Any]:
    """Run the live episode of ``cfg`` (see :class:`ViewConfig`); returns a summary."""
    from sa_arm.viz.render_worker import RenderWorker
    from sa_arm.viz.server import MeshcatServer

    # every check before the server starts: a typo or a missing checkpoint costs nothing
    check_family(cfg.scenes)
    check_mode(cfg.mode)
    if not (math.isfinite(cfg.fps) and cfg.fps > 0):
        raise ValueError(f"--fps: expected a finite rate > 0, got {cfg.fps}")
    check_hold(cfg.hold)
    # refused like `sa-arm evaluate --modes` refuses it (the loop's build_live_mode would
    # fall back to direct control, silently for the summary)
    preflight_modes([cfg.mode], ModeConfig(scenes=cfg.scenes))
    scene = sample_scene(cfg.scenes, cfg.scene_seed)
    operator = make_operator(cfg.operator, cfg.participant, cfg.seed)
    world = make_world(cfg.world, cfg.max_steps)
    world.reset(scene)
    server = MeshcatServer()
    worker = None
    try:
        vis = server.visualizer()
        print(f"meshcat live view at {server.web_url}", file=sys.stderr)
        live = LiveScene(world, scene, cfg.collision, cfg.debug_target)
        live.setup(vis)
        if cfg.wait:
            print("waiting for a browser to open it (--wait)", file=sys.stderr)
            server.wait_for_browser(vis)
        worker = RenderWorker(server.zmq_url)
        throttle = Throttle(worker, cfg.fps)
        info = run_episode(world, scene, operator, cfg.mode, throttle, live, cfg.realtime)
        info.update(
            world=cfg.world, url=server.web_url, frames=throttle.frames, dropped=worker.dropped
        )
        worker.close()
        if cfg.hold:
            from sa_arm.viz.replay import _hold

            _hold(cfg.hold)
        return info
    finally:
        if worker is not None:
            worker.close()
        server.close()
