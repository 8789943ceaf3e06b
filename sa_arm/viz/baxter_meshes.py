"""Baxter's visual geometry from example-robot-data's URDF, mapped onto the MuJoCo bodies.

Each URDF ``<visual>`` (a Collada ``.DAE`` mesh, which meshcat loads, or a primitive) belongs to
a link. The MuJoCo model (:mod:`sa_arm.worlds.arm.build`, ``fusestatic``) keeps a body per moving
link with the link's name and frame; links without joints (torso, head, the parked left arm,
fixed gripper parts) are fused into a parent body. :func:`link_anchors` therefore walks the
generated MJCF tree and returns, for every link, the compiled body it is fused into and the
link's fixed pose in that body's frame, so a link is posed as
``X_world_link = X_world_body (xpos, xmat) @ X_body_link``.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import meshcat.geometry as g
import mujoco
import numpy as np

from sa_arm.worlds.arm.build import BuildOptions, robot_tree
from sa_arm.worlds.arm.constants import urdf_path
from sa_arm.worlds.arm.urdf import UrdfError, rpy_to_matrix

PACKAGE_DIR = "baxter_description/"
"""Mesh URIs are ``package://example-robot-data/robots/baxter_description/<relative path>``."""
MIN_VISUAL_SIZE = 0.002
"""Visual primitives smaller than this [m] are skipped (the URDF's 1 mm marker spheres)."""
DEFAULT_RGBA: tuple[float, float, float, float] = (0.75, 0.75, 0.78, 1.0)
"""Colour of visuals without a URDF material (the electric gripper) [0..1]."""


@dataclass(frozen=True)
class VisualItem:
    """One URDF visual.

    Attributes:
        link: The link it belongs to.
        index: Its index among the link's visuals.
        kind: ``mesh``, ``box``, ``cylinder`` or ``sphere``.
        size: ``box``: full extents [m]; ``cylinder``: (radius, length) [m]; ``sphere``:
            (radius,) [m]; ``mesh``: ().
        mesh: The ``.DAE`` file, for ``mesh``.
        origin: Pose of the visual in its link frame (4, 4).
        rgba: Colour [0..1].
    """

    link: str
    index: int
    kind: str
    size: tuple[float, ...]
    mesh: Path | None
    origin: np.ndarray
    rgba: tuple[float, float, float, float]


def _floats(text: str | None, default: tuple[float, ...]) -> tuple[float, ...]:
    try:
        return tuple(float(x) for x in text.split()) if text else default
    except ValueError:
        raise UrdfError(f"expected numbers, got {text!r}") from None


def parse_rgba(text: str | None, where: str) -> tuple[float, float, float, float]:
    """A URDF ``rgba`` attribute: four numbers in [0, 1] (:data:`DEFAULT_RGBA` if absent).

    Raises:
        UrdfError: not four finite numbers in [0, 1]; the message names ``where``.
    """
    if not text:
        return DEFAULT_RGBA
    try:
        values = tuple(float(x) for x in text.split())
    except ValueError:
        values = ()
    if len(values) != 4 or not all(0.0 <= v <= 1.0 for v in values):  # NaN fails too
        raise UrdfError(f"{where}: rgba must be four numbers in [0, 1], got {text!r}")
    return values[0], values[1], values[2], values[3]


def _origin(el: ET.Element | None) -> np.ndarray:
    m = np.eye(4)
    if el is not None:
        m[:3, :3] = rpy_to_matrix(_floats(el.get("rpy"), (0.0, 0.0, 0.0)))
        m[:3, 3] = _floats(el.get("xyz"), (0.0, 0.0, 0.0))
    return m


@cache
def urdf_visuals() -> tuple[VisualItem, ...]:
    """Every visual of the Baxter URDF (primitives under :data:`MIN_VISUAL_SIZE` skipped).

    Raises:
        UrdfError: a mesh file the URDF names is not installed.
    """
    path = urdf_path()
    root = ET.parse(path).getroot()
    colors = {m.get("name"): m.find("color") for m in root.iter("material")}
    share = path.parent.parent
    items = []
    for link in root.iter("link"):
        for k, vis in enumerate(link.findall("visual")):
            geo = vis.find("geometry")
            if geo is None or len(geo) == 0:
                continue
            shape = geo[0]
            mat = vis.find("material")
            color = mat.find("color") if mat is not None else None
            if color is None and mat is not None:
                color = colors.get(mat.get("name"))
            rgba = parse_rgba(
                color.get("rgba") if color is not None else None,
                f"visual {k} of link {link.get('name')!r}",
            )
            mesh = None
            if shape.tag == "mesh":
                uri = shape.get("filename", "")
                mesh = share / uri.split(PACKAGE_DIR, 1)[-1]
                if not mesh.is_file():
                    raise UrdfError(
                        f"visual mesh {uri!r} of link {link.get('name')!r} not found at {mesh}"
                    )
                size: tuple[float, ...] = ()
            elif shape.tag == "box":
                size = _floats(shape.get("size"), (0.0, 0.0, 0.0))
            elif shape.tag == "cylinder":
                size = (float(shape.get("radius", 0)), float(shape.get("length", 0)))
            elif shape.tag == "sphere":
                size = (float(shape.get("radius", 0)),)
            else:
                continue
            if shape.tag != "mesh" and max(size) < MIN_VISUAL_SIZE:
                continue
            items.append(
                VisualItem(
                    str(link.get("name")),
                    k,
                    shape.tag,
                    size,
                    mesh,
                    _origin(vis.find("origin")),
                    rgba,
                )
            )
    return tuple(items)


def _body_name_id(model: mujoco.MjModel, name: str) -> int:
    return int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name))


def _local(el: ET.Element) -> np.ndarray:
    from sa_arm.viz.pose import quat_pose

    pos = _floats(el.get("pos"), (0.0, 0.0, 0.0))
    quat = _floats(el.get("quat"), (1.0, 0.0, 0.0, 0.0))
    return quat_pose(np.array(pos), np.array(quat))


def link_anchors(model: mujoco.MjModel) -> dict[str, tuple[int, np.ndarray]]:
    """For every URDF link: ``(body id, X_body_link)`` of the compiled body it lives in."""
    tree = robot_tree(BuildOptions())
    world = tree.find("worldbody")
    assert world is not None
    out: dict[str, tuple[int, np.ndarray]] = {}

    def walk(el: ET.Element, anchor: int, x_anchor_parent: np.ndarray) -> None:
        for child in el.findall("body"):
            name = str(child.get("name"))
            x = x_anchor_parent @ _local(child)
            body = _body_name_id(model, name)
            if body >= 0:
                out[name] = (body, np.eye(4))
                walk(child, body, np.eye(4))
            else:
                out[name] = (anchor, x)
                walk(child, anchor, x)

    walk(world, 0, np.eye(4))
    return out


@cache
def mesh_geometry(path: Path) -> g.MeshGeometry:
    """The Collada file as meshcat geometry (its text is sent as is; cached per file)."""
    return g.MeshGeometry(path.read_text(encoding="utf-8", errors="replace"), "dae")


def visual_geometry(item: VisualItem) -> g.Geometry:
    """meshcat geometry of a visual, in its visual frame (URDF cylinders lie along z)."""
    from sa_arm.viz import shapes

    if item.kind == "mesh":
        assert item.mesh is not None
        return mesh_geometry(item.mesh)
    if item.kind == "box":
        return g.Box(list(item.size))
    if item.kind == "cylinder":
        return shapes.cylinder_z(item.size[0], item.size[1] / 2)
    return g.Sphere(item.size[0])
