"""A small reader for the parts of a URDF that the arm world needs.

Reads links (inertial, collision primitives) and joints (type, origin, axis, limits) into
frozen dataclasses, and converts URDF ``rpy`` origins into rotation matrices and quaternions.
Meshes are recorded by file name only: MuJoCo cannot load the Collada ``.DAE`` files of
example-robot-data's Baxter, so :mod:`sa_arm.worlds.arm.build` replaces them by primitives.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cache

import numpy as np

from sa_arm.errors import SaArmError


class UrdfError(SaArmError, ValueError):
    """A URDF that is missing, malformed, or lacks a link or joint the arm world needs."""


@dataclass(frozen=True)
class Origin:
    """A URDF ``<origin>``: translation ``xyz`` [m] and fixed-axis ``rpy`` [rad]."""

    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def rotation(self) -> np.ndarray:
        """Rotation matrix (3, 3): ``Rz(yaw) @ Ry(pitch) @ Rx(roll)`` (URDF convention)."""
        return rpy_to_matrix(self.rpy)

    @property
    def quaternion(self) -> np.ndarray:
        """Unit quaternion (w, x, y, z) of :attr:`rotation`."""
        return matrix_to_quaternion(self.rotation)


@dataclass(frozen=True)
class Geometry:
    """A collision or visual primitive.

    Attributes:
        kind: ``box``, ``cylinder``, ``sphere`` or ``mesh``.
        size: ``box``: full extents (x, y, z) [m]; ``cylinder``: (radius, length) [m];
            ``sphere``: (radius,) [m]; ``mesh``: () .
        origin: Pose of the primitive in its link frame.
        mesh: Mesh file name for ``mesh``, else ``""``.
    """

    kind: str
    size: tuple[float, ...]
    origin: Origin
    mesh: str = ""


@dataclass(frozen=True)
class Inertial:
    """Mass [kg], centre of mass frame, and inertia (ixx, iyy, izz, ixy, ixz, iyz) [kg m^2]."""

    mass: float
    origin: Origin
    inertia: tuple[float, float, float, float, float, float]


@dataclass(frozen=True)
class Link:
    name: str
    inertial: Inertial | None
    collisions: tuple[Geometry, ...] = ()


@dataclass(frozen=True)
class Limit:
    """Joint limits: position [rad or m], velocity [rad/s or m/s], effort [N m or N]."""

    lower: float
    upper: float
    velocity: float
    effort: float


@dataclass(frozen=True)
class Joint:
    name: str
    type: str
    parent: str
    child: str
    origin: Origin
    axis: tuple[float, float, float] = (1.0, 0.0, 0.0)
    limit: Limit | None = None
    damping: float = 0.0


@dataclass(frozen=True)
class Robot:
    """A parsed URDF: links and joints by name, and the children of each link."""

    name: str
    links: dict[str, Link]
    joints: dict[str, Joint]
    children: dict[str, tuple[str, ...]] = field(default_factory=dict)

    @property
    def root(self) -> str:
        """The one link that is nobody's child."""
        childs = {j.child for j in self.joints.values()}
        roots = [n for n in self.links if n not in childs]
        if len(roots) != 1:
            raise UrdfError(f"expected one root link, found {roots}")
        return roots[0]

    def joint(self, name: str) -> Joint:
        try:
            return self.joints[name]
        except KeyError:
            raise UrdfError(
                f"joint {name!r} not in the URDF; joints: {', '.join(sorted(self.joints))}"
            ) from None


# --- rotations ---------------------------------------------------------------------------------
def rpy_to_matrix(rpy: Sequence[float] | np.ndarray) -> np.ndarray:
    """URDF fixed-axis roll-pitch-yaw [rad] (three numbers) to a rotation matrix ``Rz Ry Rx``."""
    r, p, y = (float(a) for a in rpy)
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def matrix_to_quaternion(R: np.ndarray) -> np.ndarray:
    """Rotation matrix to a unit quaternion (w, x, y, z) with ``w >= 0`` (Shepperd's method)."""
    R = np.asarray(R, dtype=float)
    tr = np.trace(R)
    if tr > 0.0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * np.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q = [(R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s]
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * np.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        q = [(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s]
    else:
        s = 2.0 * np.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        q = [(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s]
    quat = np.array(q)
    quat /= np.linalg.norm(quat)
    return quat if quat[0] >= 0 else -quat


def axis_angle_matrix(axis: tuple[float, float, float] | np.ndarray, angle: float) -> np.ndarray:
    """Rotation by ``angle`` [rad] about the unit ``axis`` (Rodrigues' formula)."""
    k = np.asarray(axis, dtype=float)
    k = k / np.linalg.norm(k)
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * (K @ K)


# --- parsing -------------------------------------------------------------------------------------
def _floats(text: str | None, n: int, default: float = 0.0) -> tuple[float, ...]:
    if text is None:
        return (default,) * n
    vals = tuple(float(v) for v in text.split())
    if len(vals) != n:
        raise UrdfError(f"expected {n} numbers, got {text!r}")
    return vals


def _origin(el: ET.Element | None) -> Origin:
    if el is None:
        return Origin()
    xyz = _floats(el.get("xyz"), 3)
    rpy = _floats(el.get("rpy"), 3)
    return Origin((xyz[0], xyz[1], xyz[2]), (rpy[0], rpy[1], rpy[2]))


def _geometry(el: ET.Element) -> Geometry:
    origin = _origin(el.find("origin"))
    geo = el.find("geometry")
    if geo is None or len(geo) == 0:
        raise UrdfError("a collision element without geometry")
    g = geo[0]
    if g.tag == "box":
        return Geometry("box", _floats(g.get("size"), 3), origin)
    if g.tag == "cylinder":
        return Geometry("cylinder", (float(g.get("radius", 0)), float(g.get("length", 0))), origin)
    if g.tag == "sphere":
        return Geometry("sphere", (float(g.get("radius", 0)),), origin)
    if g.tag == "mesh":
        return Geometry("mesh", (), origin, mesh=g.get("filename", ""))
    raise UrdfError(f"unsupported geometry <{g.tag}>")


def _inertial(el: ET.Element | None) -> Inertial | None:
    if el is None:
        return None
    mass = el.find("mass")
    inertia = el.find("inertia")
    if mass is None or inertia is None:
        raise UrdfError("an <inertial> without <mass> or <inertia>")
    keys = ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")
    values = tuple(float(inertia.get(k, 0.0)) for k in keys)
    return Inertial(float(mass.get("value", 0.0)), _origin(el.find("origin")), values)  # type: ignore[arg-type]


def parse_urdf(text: str) -> Robot:
    """Parse URDF text into a :class:`Robot`."""
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise UrdfError(f"not valid XML: {exc}") from None
    links = {}
    for el in root.findall("link"):
        name = el.get("name", "")
        cols = tuple(_geometry(c) for c in el.findall("collision"))
        links[name] = Link(name, _inertial(el.find("inertial")), cols)
    joints = {}
    children: dict[str, list[str]] = {}
    for el in root.findall("joint"):
        name = el.get("name", "")
        parent_el, child_el = el.find("parent"), el.find("child")
        if parent_el is None or child_el is None:
            raise UrdfError(f"joint {name!r}: missing <parent> or <child>")
        lim_el = el.find("limit")
        limit = None
        if lim_el is not None:
            limit = Limit(
                float(lim_el.get("lower", 0.0)),
                float(lim_el.get("upper", 0.0)),
                float(lim_el.get("velocity", 0.0)),
                float(lim_el.get("effort", 0.0)),
            )
        axis_el = el.find("axis")
        axis = _floats(axis_el.get("xyz") if axis_el is not None else "1 0 0", 3)
        dyn = el.find("dynamics")
        damping = float(dyn.get("damping", 0.0)) if dyn is not None else 0.0
        joint = Joint(
            name,
            el.get("type", "fixed"),
            parent_el.get("link", ""),
            child_el.get("link", ""),
            _origin(el.find("origin")),
            (axis[0], axis[1], axis[2]),
            limit,
            damping,
        )
        joints[name] = joint
        children.setdefault(joint.parent, []).append(name)
    return Robot(root.get("name", ""), links, joints, {k: tuple(v) for k, v in children.items()})


@cache
def load_urdf(path: str | os.PathLike[str]) -> Robot:
    """Parse the URDF file at ``path`` (cached per path)."""
    try:
        with open(path, encoding="utf-8") as f:
            text = f.read()
    except OSError as exc:
        raise UrdfError(f"{path}: cannot read the URDF ({exc})") from None
    return parse_urdf(text)
