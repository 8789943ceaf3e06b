"""Replays: errors for bad files and indices, and exported HTML that a browser really draws.

The browser test starts Debian's ``chromium`` headless on the exported file and checks the
screenshot's pixels: meshcat's background is a vertical gradient (one colour per row), so the
pixels that differ from their row's background colour are the drawn scene.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import subprocess
from pathlib import Path

import numpy as np
import pytest

from sa_arm.data import write_episodes
from sa_arm.errors import DataFileError
from sa_arm.rollout import make_jobs, run_rollouts
from sa_arm.scene import sample_scenes
from sa_arm.study import episode_specs, to_episode
from sa_arm.viz.replay import ReplayConfig, frame_steps, load_track, replay

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
SCREENSHOT_TIMEOUT = 150.0
"""Wall-clock limit of one headless screenshot attempt [s] (about 30 s for the arm page on a
slow 2-core machine; software GL draws its ~10^5 mesh triangles)."""
needs_chromium = pytest.mark.skipif(
    CHROMIUM is None, reason="Debian's chromium is not installed (apt-get install -y chromium)"
)


def _episodes(path: Path, world: str, max_steps: int) -> Path:
    specs = episode_specs(sample_scenes("obstacles", 1, 11), 1, 0)
    results = run_rollouts(
        make_jobs(world, "direct", specs, max_steps=max_steps), backend="serial", progress=False
    )
    write_episodes(path, [to_episode(r) for r in results], {"world": world})
    return path


@pytest.fixture(scope="module")
def planar_file(tmp_path_factory) -> Path:
    return _episodes(tmp_path_factory.mktemp("viz") / "planar.h5", "planar", 600)


@pytest.fixture(scope="module")
def arm_file(tmp_path_factory) -> Path:
    return _episodes(tmp_path_factory.mktemp("viz") / "arm.h5", "arm", 40)


def screenshot(html: Path, png: Path, tmp: Path, attempts: int = 2) -> np.ndarray:
    """Chromium's headless screenshot of ``html``; a fresh profile per attempt.

    Headless chromium now and then never ends its virtual-time budget (a known intermittent
    hang; no screenshot is written). On this project's 2-core CI machine it hung on the arm
    page in about half of the full-suite runs and in none of the runs of this file alone, at
    ~4 % CPU (waiting, not drawing); the cause in the test process is not found. An attempt
    that outlives ``SCREENSHOT_TIMEOUT`` is killed and retried; if every attempt hangs, the
    test is skipped, saying so.
    """
    from PIL import Image

    assert CHROMIUM is not None
    for attempt in range(attempts):
        proc = subprocess.Popen(
            [
                CHROMIUM,
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--disable-quic",
                "--no-first-run",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                f"--user-data-dir={tmp / f'chromium-profile-{attempt}'}",
                f"--screenshot={png}",
                "--window-size=800,600",
                "--virtual-time-budget=10000",
                html.resolve().as_uri(),
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
        with contextlib.suppress(subprocess.TimeoutExpired):
            proc.wait(timeout=SCREENSHOT_TIMEOUT)
        # chromium's helpers share its process group: end them whether it exited or hung
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        if png.exists():
            break
    if not png.exists():
        # an infrastructure hang (no screenshot at all), not a drawing fault: a blank or wrong
        # page still writes a screenshot and fails the pixel checks of the callers
        pytest.skip(f"headless chromium hung {attempts} times without writing a screenshot")
    return np.asarray(Image.open(png).convert("RGB"), dtype=int)


def scene_fraction(img: np.ndarray) -> float:
    """Fraction of pixels (below meshcat's 'Open Controls' bar) off their row's background."""
    body = img[30:]
    background = np.median(body, axis=1, keepdims=True)
    return float(np.mean(np.abs(body - background).sum(axis=2) > 40))


def test_bad_episode_index_and_file_are_named(planar_file, tmp_path) -> None:
    with pytest.raises(DataFileError, match=r"no episode 5; valid indices: 0\.\.0"):
        load_track(str(planar_file), 5)
    with pytest.raises(DataFileError, match=r"missing\.h5"):
        load_track(str(tmp_path / "missing.h5"), 0)


def test_frames_are_throttled() -> None:
    times = np.arange(600) * 0.05
    assert frame_steps(times, 30.0) == list(range(600))  # 20 Hz steps: all kept
    kept = frame_steps(times, 5.0)
    assert np.allclose(np.diff(times[kept[:-1]]), 0.2) and kept[-1] == 599


@needs_chromium
@pytest.mark.parametrize("world", ["planar", "arm"])
def test_exported_replay_is_drawn_by_a_browser(world, planar_file, arm_file, tmp_path) -> None:
    path = planar_file if world == "planar" else arm_file
    html = tmp_path / f"{world}.html"
    # the arm page is exported paused: a playing animation makes software-GL chromium redraw
    # ~10^5 mesh triangles every virtual frame (minutes on a loaded CI machine)
    info = replay(ReplayConfig(str(path), 0, html=str(html), autoplay=world == "planar"))
    assert info["html_bytes"] == html.stat().st_size < 20e6
    text = html.read_text()
    assert "http://" not in text.split("<script>")[0] and 'src="http' not in text
    img = screenshot(html, tmp_path / f"{world}.png", tmp_path)
    colours = len(np.unique(img.reshape(-1, 3), axis=0))
    fraction = scene_fraction(img)
    assert fraction > (0.05 if world == "arm" else 0.03), fraction
    assert colours > 200, colours


@needs_chromium
def test_a_blank_meshcat_page_counts_as_blank(tmp_path) -> None:
    """The pixel criterion above does not pass for meshcat's empty scene."""
    from sa_arm.viz.html import write_html
    from sa_arm.viz.server import MeshcatServer
    from sa_arm.viz.stage import setup_stage

    with MeshcatServer() as server:
        vis = server.visualizer()
        setup_stage(vis, (1.0, -1.0, 1.0))
        write_html(vis, tmp_path / "blank.html")
    img = screenshot(tmp_path / "blank.html", tmp_path / "blank.png", tmp_path)
    assert scene_fraction(img) < 0.01


def test_arm_replay_draws_the_fingers_as_the_simulation_holds_them(arm_file) -> None:
    """Closed while reaching (the simulation's gripper command is 0 there), open only in the
    grasp and place phases, and closed on the side of a carried block."""
    from sa_arm.viz.arm_poser import ArmPoser
    from sa_arm.worlds.arm.gripper import PAD_INNER_OFFSET
    from sa_arm.worlds.base import Phase

    track = load_track(str(arm_file), 0)
    poser = ArmPoser(track.scene)
    seen = set()
    for t in range(len(track.time)):
        phase, k = Phase(int(track.phase[t])), int(track.attached[t])
        q = poser.finger_opening(track, t)
        if k >= 0:
            gap = 2 * PAD_INNER_OFFSET + 2 * q  # paddle inner faces 2 q further apart
            assert gap == pytest.approx(track.scene.object_sides[k])
        elif phase in (Phase.REACH, Phase.CARRY):
            assert q == 0.0
        seen.add(phase)
    assert Phase.REACH in seen
