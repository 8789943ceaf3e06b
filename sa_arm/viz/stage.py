"""The stage of every view: camera placement, no grid or axes (they would cut the scene)."""

from __future__ import annotations

import meshcat
import numpy as np


def setup_stage(
    vis: meshcat.Visualizer,
    eye: tuple[float, float, float],
    target: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> None:
    """Hide meshcat's grid and axes; put the camera at ``eye`` [m] looking at ``target`` [m].

    meshcat orbits its camera around the origin of ``/Cameras/default``; the camera itself sits
    at a ``position`` given in the y-up frame of ``/Cameras/default/rotated``.
    """
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)
    m = np.eye(4)
    m[:3, 3] = target
    vis["/Cameras/default"].set_transform(m)
    x, y, z = np.subtract(eye, target)
    vis["/Cameras/default/rotated/<object>"].set_property("position", [x, z, -y])
