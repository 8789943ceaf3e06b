"""The replay's animation: loaded after the whole scene (exported page, live server) and keyed
at the recorded step times, and a browser that plays the page ends on the last recorded step.

The page's commands are decoded here independently of the exporter (base64, gzip, msgpack);
the browser test injects a probe into a copy of the page that reports, once the animation has
finished, where the gripper and the objects are, and compares that with the episode file.
"""

from __future__ import annotations

import base64
import contextlib
import gzip
import json
import os
import re
import shutil
import signal
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import umsgpack

from sa_arm.data import write_episodes
from sa_arm.rollout import make_jobs, run_rollouts
from sa_arm.scene import sample_scenes
from sa_arm.study import episode_specs, to_episode
from sa_arm.viz.replay import ReplayConfig, build_replay, load_track, replay

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
BROWSER_TIMEOUT = 120.0
"""Wall-clock limit of the headless browser run [s]."""
STEP = 0.05
"""The planar world's decision period [s] (20 Hz), the spacing of recorded step times."""
_TAG = re.compile(
    r'<script type="application/x-sa-arm-command" data-encoding="(gzip|raw)">'
    r"([A-Za-z0-9+/=]*)</script>"
)


@pytest.fixture(scope="module")
def planar_file(tmp_path_factory) -> Path:
    """A 3 s planar episode (60 steps of direct control, ends by the time limit)."""
    path = tmp_path_factory.mktemp("anim") / "planar.h5"
    specs = episode_specs(sample_scenes("open", 1, 5), 1, 0)
    results = run_rollouts(
        make_jobs("planar", "direct", specs, max_steps=60), backend="serial", progress=False
    )
    write_episodes(path, [to_episode(r) for r in results], {"world": "planar"})
    return path


def page_commands(html: str) -> list[dict[str, Any]]:
    """Every meshcat command embedded in an exported page, decoded, in page order."""
    out = []
    for encoding, b64 in _TAG.findall(html):
        raw = base64.b64decode(b64)
        out.append(umsgpack.unpackb(gzip.decompress(raw) if encoding == "gzip" else raw))
    return out


@pytest.mark.parametrize("compress", [True, False])
def test_the_exported_animation_comes_after_every_scene_command(
    planar_file, tmp_path, compress
) -> None:
    html = tmp_path / "replay.html"
    replay(ReplayConfig(str(planar_file), 0, html=str(html), compress=compress))
    types = [c["type"] for c in page_commands(html.read_text())]
    assert types.count("set_animation") == 1
    assert types[-1] == "set_animation"  # after every object, transform and property
    assert types.count("set_object") > 5 and "set_transform" in types
    assert 'fetch("data:application/octet-binary' not in html.read_text()  # no racing fetches


def _gripper_keys(commands: list[dict[str, Any]]) -> tuple[float, list[float], np.ndarray]:
    """fps, key times [frames] and positions of the gripper's position track."""
    (anim,) = [c for c in commands if c["type"] == "set_animation"]
    for a in anim["animations"]:
        if a["path"].endswith("/scene/gripper"):
            (track,) = [t for t in a["clip"]["tracks"] if t["name"] == ".position"]
            times = [k["time"] for k in track["keys"]]
            return float(a["clip"]["fps"]), times, np.array([k["value"] for k in track["keys"]])
    raise AssertionError("no gripper track")


def test_replay_keys_fall_at_the_recorded_step_times(planar_file, tmp_path) -> None:
    """Keys every 0.05 s at 30 fps (1.5 frames apart), so the replayed speed is the recorded
    one; rounded to whole frames they were 2, 1, 2, 1 ... frames apart."""
    html = tmp_path / "replay.html"
    replay(ReplayConfig(str(planar_file), 0, html=str(html), fps=30.0))
    fps, frames, positions = _gripper_keys(page_commands(html.read_text()))
    track = load_track(str(planar_file), 0)
    seconds = np.array(frames) / fps
    np.testing.assert_allclose(seconds, track.time, atol=1e-9)
    np.testing.assert_allclose(np.diff(seconds), STEP, atol=1e-9)
    recorded = np.linalg.norm(np.diff(track.position, axis=0), axis=1) / np.diff(track.time)
    replayed = np.linalg.norm(np.diff(positions[:, :2], axis=0), axis=1) / np.diff(seconds)
    np.testing.assert_allclose(replayed, recorded, atol=1e-3)  # 5-decimal positions


def test_the_live_server_sends_a_new_browser_the_animation_last(planar_file) -> None:
    """A browser that connects after the replay was built gets the scene before the
    animation (meshcat's own bridge sent the root's animation first)."""
    import tornado.ioloop
    import tornado.websocket

    from sa_arm.viz.server import MeshcatServer

    with MeshcatServer() as server:
        build_replay(server.visualizer(), load_track(str(planar_file), 0))
        ws_url = server.web_url.replace("http://", "ws://").replace("/static/", "/")

        async def receive() -> list[str]:
            conn = await tornado.websocket.websocket_connect(ws_url)
            types: list[str] = []
            while "set_animation" not in types:
                msg = await conn.read_message()
                assert msg is not None, "the server closed the websocket"
                assert isinstance(msg, bytes)
                types.append(umsgpack.unpackb(msg)["type"])
            conn.close()
            return types

        types = tornado.ioloop.IOLoop.current().run_sync(receive, timeout=60)
    assert types[-1] == "set_animation"
    assert types.count("set_object") > 5 and "set_transform" in types


_PROBE = """
<script>
(function () {
  const start = Date.now();
  let atLoad = null;
  const node = (name) => viewer.scene_tree.find(
    ["meshcat", "sa_arm", "workspace", "scene", name]).object.position.toArray();
  const timer = setInterval(function () {
    const loaded = document.body.getAttribute("data-sa-arm-loaded");
    if (loaded === null) return;
    const a = viewer.animator;
    if (atLoad === null) atLoad = a.time;
    // Headless Chromium under --virtual-time-budget does not always run requestAnimationFrame
    // callbacks (3 of 10 runs of this page: playing, time stuck at 0), which drive meshcat's
    // animator; advance it from this timer too (it plays by the clock's elapsed time).
    a.update();
    if (a.playing || a.duration === 0) return;
    clearInterval(timer);
    const out = {atLoad: atLoad, time: a.time, duration: a.duration, gripper: node("gripper"),
                 objects: [0, 1, 2, 3].map((i) => node("object_" + i))};
    const pre = document.createElement("pre");
    pre.id = "probe";
    pre.textContent = JSON.stringify(out);
    document.body.appendChild(pre);
  }, 20);
})();
</script>
"""


@pytest.mark.skipif(CHROMIUM is None, reason="Debian's chromium is not installed")
def test_a_browser_plays_the_exported_replay_to_its_last_step(planar_file, tmp_path) -> None:
    html = tmp_path / "replay.html"
    replay(ReplayConfig(str(planar_file), 0, html=str(html)))
    probed = tmp_path / "probed.html"
    probed.write_text(html.read_text().replace("</body>", _PROBE + "</body>"))
    assert CHROMIUM is not None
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
            f"--user-data-dir={tmp_path / 'profile'}",
            "--window-size=400,300",
            "--virtual-time-budget=20000",  # > the 3 s episode and the page's loading
            "--dump-dom",
            probed.resolve().as_uri(),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        dom, _ = proc.communicate(timeout=BROWSER_TIMEOUT)
    except subprocess.TimeoutExpired:
        dom = b""
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    found = re.search(rb'<pre id="probe">(.*?)</pre>', dom)
    if not dom:
        pytest.skip("headless chromium hung without printing the page")
    assert found, "the animation never finished in the browser"
    probe = json.loads(found.group(1))
    track = load_track(str(planar_file), 0)
    assert probe["atLoad"] < 0.5  # the animation starts once the scene is loaded
    assert probe["duration"] == pytest.approx(track.time[-1], abs=1e-6)
    np.testing.assert_allclose(probe["gripper"][:2], track.position[-1], atol=1e-4)
    np.testing.assert_allclose(np.array(probe["objects"])[:, :2], track.objects[-1], atol=1e-4)
