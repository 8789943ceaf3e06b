"""meshcat geometry of the viewers: primitives in MuJoCo's conventions, arrows, bars, trails,
heatmap textures.

meshcat's (three.js's) cylinders lie along y; MuJoCo's cylinders and capsules along z. Cylinders
and capsules here are triangle meshes built along z, so a MuJoCo geom's pose applies as is.
"""

from __future__ import annotations

import io
from functools import cache

import meshcat.geometry as g
import numpy as np

from sa_arm.viz.constants import ARROW_HEAD, ARROW_RADIUS

SEGMENTS = 24
"""Segments around a cylinder or capsule."""


def material(color: int, opacity: float = 1.0, **kwargs: object) -> g.MeshLambertMaterial:
    return g.MeshLambertMaterial(color=color, opacity=opacity, **kwargs)


def rgba_color(rgba: np.ndarray | tuple[float, ...]) -> tuple[int, float]:
    """``(0xRRGGBB, opacity)`` of an RGBA tuple in [0, 1]."""
    r, gr, b, a = (float(x) for x in rgba)
    return (int(r * 255) << 16) | (int(gr * 255) << 8) | int(b * 255), a


def _ring(radius: float, z: float) -> np.ndarray:
    t = np.linspace(0.0, 2 * np.pi, SEGMENTS, endpoint=False)
    return np.stack([radius * np.cos(t), radius * np.sin(t), np.full_like(t, z)], axis=1)


def _lathe(
    rings: list[np.ndarray], caps: tuple[np.ndarray | None, np.ndarray | None]
) -> g.TriangularMeshGeometry:
    """A closed surface through rings of SEGMENTS points, with optional cap points."""
    verts = list(rings)
    faces = []
    n = SEGMENTS
    for k in range(len(rings) - 1):
        a, b = k * n, (k + 1) * n
        for i in range(n):
            j = (i + 1) % n
            faces += [(a + i, a + j, b + j), (a + i, b + j, b + i)]
    base = len(rings) * n
    bottom, top = caps
    if bottom is not None:
        verts.append(bottom[None, :])
        faces += [(base, (i + 1) % n, i) for i in range(n)]
        base += 1
    if top is not None:
        verts.append(top[None, :])
        last = (len(rings) - 1) * n
        faces += [(base, last + i, last + (i + 1) % n) for i in range(n)]
    return g.TriangularMeshGeometry(np.vstack(verts), np.array(faces))


def cylinder_z(radius: float, half_length: float) -> g.TriangularMeshGeometry:
    """A closed cylinder along z, centred at the origin [m]."""
    return _lathe(
        [_ring(radius, -half_length), _ring(radius, half_length)],
        (np.array([0, 0, -half_length]), np.array([0, 0, half_length])),
    )


def capsule_z(radius: float, half_length: float, rings: int = 6) -> g.TriangularMeshGeometry:
    """A capsule along z: cylinder of ``half_length`` [m] with hemispherical ends."""
    lo = [
        _ring(radius * np.sin(a), -half_length - radius * np.cos(a))
        for a in np.linspace(0, np.pi / 2, rings + 1)[1:]
    ]
    hi = [
        _ring(radius * np.cos(a), half_length + radius * np.sin(a))
        for a in np.linspace(0, np.pi / 2, rings + 1)[:-1]
    ]
    return _lathe(
        lo + hi, (np.array([0, 0, -half_length - radius]), np.array([0, 0, half_length + radius]))
    )


def cone_x(length: float, radius: float) -> g.TriangularMeshGeometry:
    """A cone along +x from its base at the origin to its tip at ``length`` [m]."""
    ring = _ring(radius, 0.0)[:, [2, 0, 1]]
    n = SEGMENTS
    verts = np.vstack([ring, [[length, 0, 0]], [[0, 0, 0]]])
    faces = [(i, (i + 1) % n, n) for i in range(n)] + [((i + 1) % n, i, n + 1) for i in range(n)]
    return g.TriangularMeshGeometry(verts, np.array(faces))


@cache
def unit_shaft() -> g.TriangularMeshGeometry:
    """An arrow shaft of length 1 [m] along +x from the origin (scaled along x per frame)."""
    body = cylinder_z(ARROW_RADIUS, 0.5)
    v = body.vertices[:, [2, 0, 1]] + np.array([0.5, 0.0, 0.0])
    return g.TriangularMeshGeometry(v, body.faces)


@cache
def arrow_head() -> g.TriangularMeshGeometry:
    return cone_x(*ARROW_HEAD)


def unit_bar(size: tuple[float, float, float]) -> g.Box:
    """A bar of footprint (x, y) and height 1 [m] standing on the origin's plane (scale z)."""
    return g.Box([size[0], size[1], 1.0])


def trail(points: np.ndarray, values: np.ndarray, cmap: str = "coolwarm") -> g.LineSegments:
    """Line segments through ``points`` (N, 3) [m], segment i coloured by ``values[i]`` in
    [0, 1] with the matplotlib colormap ``cmap``."""
    from matplotlib import colormaps

    p = np.asarray(points, dtype=np.float32)
    if len(p) < 2:
        p = np.vstack([p, p]) if len(p) else np.zeros((2, 3), np.float32)
    seg = np.stack([p[:-1], p[1:]], axis=1).reshape(-1, 3)
    v = np.clip(np.asarray(values, dtype=float)[: len(p) - 1], 0.0, 1.0)
    v = np.pad(v, (0, len(p) - 1 - len(v)))
    rgb = colormaps[cmap](v)[:, :3].astype(np.float32)
    colors = np.repeat(rgb, 2, axis=0)
    return g.LineSegments(
        g.PointsGeometry(seg.T, colors.T), g.LineBasicMaterial(vertexColors=True, linewidth=2)
    )


def png_bytes(image: np.ndarray) -> bytes:
    """PNG encoding of an (H, W, 3 or 4) uint8 image (row 0 at the top)."""
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(np.asarray(image, dtype=np.uint8)).save(buf, format="PNG")
    return buf.getvalue()


def heatmap_image(heatmap: np.ndarray, cmap: str = "magma", alpha: float = 0.75) -> np.ndarray:
    """An RGBA image of a (G, G) heatmap whose cell ``[i, j]`` covers planar ``x_i, y_j``.

    The image's row 0 is the top of the workspace (largest y), as a texture expects.
    """
    from matplotlib import colormaps

    h = np.asarray(heatmap, dtype=float)
    lo, hi = float(np.min(h)), float(np.max(h))
    norm = (h - lo) / (hi - lo) if hi > lo else np.zeros_like(h)
    rgba = colormaps[cmap](norm.T[::-1])  # (y, x), y up
    rgba[..., 3] = alpha
    return (rgba * 255).astype(np.uint8)


class PlaneGeometry(g.Geometry):
    """three.js's ``PlaneGeometry`` (in the xy plane, with texture coordinates), which
    meshcat 0.3 lacks."""

    def __init__(self, width: float, height: float) -> None:
        super().__init__()
        self.width = float(width)
        self.height = float(height)

    def lower(self, object_data: object) -> dict[str, object]:
        return {
            "uuid": self.uuid,
            "type": "PlaneGeometry",
            "width": self.width,
            "height": self.height,
            "widthSegments": 1,
            "heightSegments": 1,
        }


def heatmap_plane(heatmap: np.ndarray, size: tuple[float, float]) -> g.Mesh:
    """A plane of ``size`` (x, y) [m] centred at the origin, textured with ``heatmap``."""
    texture = g.ImageTexture(
        image=g.PngImage(png_bytes(heatmap_image(heatmap))), magFilter=1003, minFilter=1003
    )  # THREE.NearestFilter: cells
    mat = g.MeshBasicMaterial(map=texture, transparent=True, opacity=1.0)
    return g.Mesh(PlaneGeometry(*size), mat)
