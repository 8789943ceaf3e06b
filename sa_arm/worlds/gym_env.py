"""gymnasium wrappers of the worlds, registered as ``sa_arm/PlanarPickPlace-v0`` (and the arm's
``sa_arm/BaxterPickPlace-v0`` when the arm world is installed).

Action: ``Box(3)`` = ``[vx, vy, grasp]`` with velocities in m/s and grasp pressed when > 0.5.
Observation: the planar view flattened (see :func:`flatten_view`). Reward: 1 on success, else 0.
``reset(seed=...)`` samples a scene of the configured family from that seed, unless a scene is
passed in ``options={"scene": Scene}`` (the only option). A ``step`` after the episode ended
(before the next ``reset``) leaves the world as it is, warns once per episode, as gymnasium's own
environments do, and returns the final observation with reward 0 and the same end flags: the
success reward is paid once.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from sa_arm.constants import MAX_OBSTACLES, MAX_SPEED, N_OBJECTS
from sa_arm.errors import check_finite_vector
from sa_arm.scene import Scene, check_family, sample_scene
from sa_arm.worlds.base import Outcome, PlanarView, World

OBS_SIZE = 2 + 2 + 1 + 1 + 1 + N_OBJECTS * 3 + 3 + MAX_OBSTACLES * 6 + 2


def flatten_view(view: PlanarView) -> np.ndarray:
    """position (2), velocity (2), time (1), phase (1), held (1), objects (x, y, side) x 4,
    place (x, y, r), obstacles (3 x 6), start (2): a float32 vector of length :data:`OBS_SIZE`.

    Units: positions and sizes [m], velocity [m/s], time [s]; phase and held as numbers."""
    parts = [
        np.atleast_1d(view.position),
        np.atleast_1d(view.velocity),
        np.atleast_1d(view.time),
        np.atleast_1d(view.phase),
        np.atleast_1d(view.held),
        np.column_stack([view.objects, view.object_sides]).ravel(),
        np.atleast_1d(view.place),
        np.atleast_1d(view.place_radius),
        np.asarray(view.obstacles).ravel(),
        np.atleast_1d(view.start),
    ]
    return np.concatenate([np.asarray(p, dtype=np.float32).ravel() for p in parts])


def check_render_mode(render_mode: str | None) -> None:
    """``None``, the only render mode of these environments (``metadata["render_modes"]`` is
    empty: episodes are watched in meshcat with ``sa-arm view`` / ``sa-arm replay``).

    Raises:
        ValueError: any other ``render_mode``, named.
    """
    if render_mode is not None:
        raise ValueError(
            f"render_mode {render_mode!r}: these environments do not render (render_modes "
            "[]); watch episodes in meshcat with `sa-arm view` or `sa-arm replay`"
        )


class PickPlaceEnv(gym.Env):
    """A :class:`~sa_arm.worlds.base.World` as a gymnasium environment.

    Action ``[vx, vy, grasp]``: the velocity command [m/s] and a grasp press (> 0.5). The box
    bounds each axis by ``MAX_SPEED``; the world caps the command's norm at ``MAX_SPEED`` as
    well, so a diagonal command inside the box (norm up to ``sqrt(2) MAX_SPEED``) is scaled
    down to the speed limit. A finite action outside the box is accepted the same way: its
    velocity scaled down to norm ``MAX_SPEED`` (direction kept), its grasp pressed when > 0.5.
    NaN, inf or another shape than (3,) is refused. Observation: :func:`flatten_view`
    (unbounded box: scene sizes and positions are bounded by the workspace, the time by the
    time limit). Reward 1 on success, else 0; ``truncated`` on timeout, ``terminated`` on any
    other end.

    ``info`` of ``reset``: ``scene``, the episode's :class:`~sa_arm.scene.Scene` (its hidden
    ``target`` included). ``info`` of ``step``: ``outcome``, the lower-case name of the
    :class:`~sa_arm.worlds.base.Outcome` (``running`` until the end, then ``success``,
    ``wrong_object``, ``dropped``, ``timeout`` or ``fault``), and the world's step info: the
    planar world's ``contact`` (the step's segment touched an obstacle); the arm's are listed
    in :mod:`sa_arm.worlds.arm.gym_env`.
    """

    metadata = {"render_modes": []}

    def __init__(
        self, world: World | None = None, scenes: str = "open", render_mode: str | None = None
    ) -> None:
        """Args: ``world`` (default: a :class:`~sa_arm.worlds.planar.PlanarWorld`), the
        ``scenes`` family sampled on reset, and gymnasium's ``render_mode``: only ``None``;
        watch episodes with ``sa-arm view`` / ``sa-arm replay`` (meshcat) instead.

        Raises:
            ValueError: another ``render_mode``.
        """
        from sa_arm.worlds.planar import PlanarWorld

        check_render_mode(render_mode)
        self.render_mode = render_mode

        self.world = world if world is not None else PlanarWorld()
        self.family = check_family(scenes)
        high = np.array([MAX_SPEED, MAX_SPEED, 1.0], dtype=np.float32)
        self.action_space = gym.spaces.Box(-high, high, dtype=np.float32)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (OBS_SIZE,), np.float32)
        self._ended: tuple[np.ndarray, bool, bool, dict[str, Any]] | None = None
        """After the end of an episode: its final observation, flags and info."""
        self._warned = False

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode; returns its first observation and ``{"scene": Scene}``.

        The scene is ``options["scene"]`` when given, else one of the family sampled from
        ``self.np_random`` (seeded by ``seed``; without one it continues, as gymnasium
        documents).

        Raises:
            TypeError: ``options["scene"]`` is not a :class:`~sa_arm.scene.Scene`.
            ValueError: another key in ``options`` (a misspelt ``scene`` would otherwise run
                a sampled scene instead of the one given).
        """
        unknown = sorted(map(str, set(options or {}) - {"scene"}))
        if unknown:
            raise ValueError(f"options: unknown key(s) {unknown}; the only option is 'scene'")
        super().reset(seed=seed)
        scene = (options or {}).get("scene")
        if scene is None:
            scene = sample_scene(self.family, int(self.np_random.integers(2**31 - 1)))
        if not isinstance(scene, Scene):
            raise TypeError(f"options['scene']: expected a Scene, got {type(scene).__name__}")
        view = self.world.reset(scene)
        self._ended = None
        self._warned = False
        return flatten_view(view), {"scene": scene}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Apply ``[vx, vy, grasp]`` (m/s, m/s, pressed when > 0.5) for one step.

        After the episode ended: the final observation again, reward 0, the same end flags and
        info, and a warning (once per episode) to call ``reset``.

        Raises:
            InvalidCommandError: an action of another shape than (3,), not numeric, or with
                NaN or inf in it.
        """
        action = check_finite_vector(action, "action [vx, vy, grasp]", (3,))
        if self._ended is not None:
            if not self._warned:
                gym.logger.warn(
                    "step() called after the episode ended (terminated or truncated); call "
                    "reset() first. Returning the final observation with reward 0."
                )
                self._warned = True
            obs, terminated, truncated, info = self._ended
            return obs.copy(), 0.0, terminated, truncated, dict(info)
        result = self.world.step(action[:2], bool(action[2] > 0.5))
        success = result.outcome == Outcome.SUCCESS
        truncated = result.outcome == Outcome.TIMEOUT
        terminated = result.done and not truncated
        info = {"outcome": result.outcome.name.lower(), **result.info}
        obs = flatten_view(result.view)
        if result.done:
            self._ended = (obs.copy(), terminated, truncated, dict(info))
        return obs, float(success), terminated, truncated, info

    def render(self) -> None:
        """Nothing to render (``render_mode`` is always ``None``): returns ``None`` with a
        warning, as gymnasium's own environments do without a render mode (gymnasium's
        ``Env.render`` raised a bare ``NotImplementedError``). Watch episodes in meshcat with
        ``sa-arm view`` or ``sa-arm replay``."""
        gym.logger.warn(
            "render(): these environments do not render (render_mode None); watch episodes "
            "in meshcat with `sa-arm view` or `sa-arm replay`"
        )


def register() -> None:
    """Register the environments with gymnasium (idempotent)."""
    if "sa_arm/PlanarPickPlace-v0" not in gym.registry:
        gym.register(
            id="sa_arm/PlanarPickPlace-v0", entry_point="sa_arm.worlds.gym_env:PickPlaceEnv"
        )
    try:
        from sa_arm.worlds.arm import gym_env as arm_gym
    except ImportError:
        return
    fn = getattr(arm_gym, "register", None)
    if callable(fn):
        fn()
