"""The configurations of ``sa-arm view`` and ``sa-arm replay``, apart from the viewers.

The command line builds every command's configuration at start; here they import no meshcat
(about 0.7 s with IPython), which loads only when a viewer runs. Re-exported by
:mod:`sa_arm.viz.live` and :mod:`sa_arm.viz.replay`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from tyro.conf import Positional

from sa_arm.constants import MAX_STEPS
from sa_arm.viz.constants import FPS


def check_hold(hold: float | None) -> None:
    """Refuse a ``--hold`` [s] that is not a finite number (None: the command's default).

    Negative values mean "until Ctrl-C" (documented), so only NaN and infinities are refused;
    they used to fail after the episode or the export, as an ``OverflowError`` traceback (inf)
    or a message naming no flag (NaN).

    Raises:
        ValueError: naming ``--hold`` and the value given.
    """
    if hold is not None and not math.isfinite(hold):
        raise ValueError(
            f"--hold: expected a finite number of seconds (negative: until Ctrl-C), got {hold!r}"
        )


@dataclass(frozen=True)
class ViewConfig:
    """``sa-arm view``: run one live episode and watch it in meshcat (the URL is printed).

    Attributes:
        world: ``planar`` or ``arm``.
        scenes: Scene family of the sampled scene (``open`` or ``obstacles``).
        scene_seed: Seed of the scene.
        operator: ``participant`` (a simulated participant), ``scripted``, or your own model as
            ``module:factory`` (``factory(seed)`` returns an Operator, as for ``sa-arm
            evaluate --operator``).
        participant: Name of the simulated participant (e.g. ``H01``).
        mode: Shared-control mode.
        seed: Seed of the operator's randomness.
        realtime: Pace the episode to wall-clock time (else as fast as possible).
        fps: Rendering rate [1/s] (frames are dropped, never waited for).
        collision: Also draw the compiled MuJoCo geoms of the robot (arm).
        debug_target: Colour the operator's hidden target (debugging only).
        wait: Wait for a browser to connect before starting the episode (at most 600 s,
            :data:`sa_arm.viz.server.BROWSER_TIMEOUT`; then a ViewerError).
        hold: Seconds to keep the server up after the episode (negative: until Ctrl-C).
        max_steps: Episode time limit [steps].
    """

    world: str = "planar"
    scenes: str = "open"
    scene_seed: int = 0
    operator: str = "participant"
    participant: str = "H01"
    mode: str = "direct"
    seed: int = 0
    realtime: bool = True
    fps: float = FPS
    collision: bool = False
    debug_target: bool = False
    wait: bool = False
    hold: float = 5.0
    max_steps: int = MAX_STEPS


@dataclass(frozen=True)
class ReplayConfig:
    """``sa-arm replay``: replay a recorded episode in meshcat, optionally export it as HTML.

    Attributes:
        episodes: The HDF5 episode file.
        episode: Index of the episode in the file (0-based).
        html: Write a self-contained HTML page here (opens in a browser with no Python).
        fps: Frame rate of the animation [1/s]; steps are throttled to it.
        collision: Also draw the compiled MuJoCo geoms of the robot (arm episodes).
        debug_target: Colour the operator's hidden target (debugging only).
        hold: Seconds to keep the live server up after loading (URL printed); default: until
            Ctrl-C without ``--html``, not at all with it. Negative: until Ctrl-C.
        compress: Gzip the commands inside the HTML page (about 3x smaller for the arm).
        autoplay: Start the animation when the page opens (else press play in the
            Animations panel).
    """

    episodes: Positional[str]
    episode: int = 0
    html: str | None = None
    fps: float = FPS
    collision: bool = False
    debug_target: bool = False
    hold: float | None = None
    compress: bool = True
    autoplay: bool = True
