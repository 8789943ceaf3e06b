"""Visual inspection: meshcat viewers for both worlds, replays as self-contained HTML, the live
view, and static figures.

Public names (imported lazily: meshcat and matplotlib load only when used):

- :class:`ViewConfig`, :func:`view` -- ``sa-arm view``, a live episode (``live.py``; the
  configurations of both commands are in ``commands.py``, which imports no meshcat);
- :class:`ReplayConfig`, :func:`replay`, :func:`build_replay` -- ``sa-arm replay`` (``replay.py``);
- :class:`PlanarViewer`, :class:`ArmViewer` -- the scene drawers (``planar_viewer.py``,
  ``arm_viewer.py``); :class:`OverlayState` -- what the overlay shows (``overlay.py``);
- :class:`MeshcatServer` -- a loopback meshcat server that is always shut down (``server.py``);
- :func:`write_html` -- the compressed self-contained page of a scene (``html.py``);
- :func:`bench_view` -- live-view vs headless control tick time (``bench.py``);
- :func:`plot_episode` -- the paper's Fig. 3 for one episode (``figures.py``).
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "ViewConfig": "sa_arm.viz.commands",
    "view": "sa_arm.viz.live",
    "ReplayConfig": "sa_arm.viz.commands",
    "replay": "sa_arm.viz.replay",
    "build_replay": "sa_arm.viz.replay",
    "PlanarViewer": "sa_arm.viz.planar_viewer",
    "ArmViewer": "sa_arm.viz.arm_viewer",
    "OverlayState": "sa_arm.viz.overlay",
    "MeshcatServer": "sa_arm.viz.server",
    "write_html": "sa_arm.viz.html",
    "bench_view": "sa_arm.viz.bench",
    "plot_episode": "sa_arm.viz.figures",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'sa_arm.viz' has no attribute {name!r}")
