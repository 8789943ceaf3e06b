"""Constants of the viewers: rates, sizes and colours, each with its unit."""

from __future__ import annotations

LOOPBACK = "127.0.0.1"
"""The only address meshcat servers started here listen on (ZeroMQ and HTTP/websocket)."""
ROOT = "sa_arm"
"""Root of every node the viewers draw (meshcat path ``/meshcat/sa_arm``)."""

FPS: float = 30.0
"""Rendering rate of live views and frame rate of replays [1/s] (never the control rate)."""
ARROW_SCALE: float = 0.4
"""Arrow length per command speed [m / (m/s)]: 0.35 m/s (the speed limit) draws 0.14 m."""
ARROW_RADIUS: float = 0.0025
"""Radius of an arrow shaft [m]."""
ARROW_HEAD: tuple[float, float] = (0.016, 0.008)
"""Length and radius of an arrow head [m]."""
MIN_ARROW: float = 1e-4
"""Arrows shorter than this [m] are drawn with zero length (hidden)."""
PLACE_DISC_HEIGHT: float = 0.002
"""Thickness of the planar viewer's place disc [m] (it stands on the workspace plane)."""
OVERLAY_LIFT: float = 0.004
"""Height of the heatmap texture above the workspace plane [m]: above the planar place disc's top
(:data:`PLACE_DISC_HEIGHT`) and the arm's place marker (``PLACE_MARKER_HEIGHT``, 0.001 m), so the
texture is coplanar with neither (at 0.002 m it lay on the planar disc's top face and the two
flickered, z-fighting). The trail is drawn at twice this height."""
PLANAR_HEIGHT: float = 0.02
"""Height above the plane at which the planar world draws its arrows [m]."""
BAR_SIZE: tuple[float, float, float] = (0.012, 0.012, 0.10)
"""Footprint (x, y) and full-scale height [m] of the alpha bar and the intent score bars."""
TRAIL_CHUNK: float = 1.0
"""Duration [s] of one chunk of a replay's alpha trail (revealed chunk by chunk)."""
CARRY_CONFIDENCE: float = 1.0
"""Intent confidence while carrying: the goal is the single place location, certain
(:mod:`sa_arm.policy.shared`, README "Confidence")."""
HEATMAP_RATE: float = 5.0
"""Rate [1/s] at which heatmap textures are refreshed (live) or keyed (replay)."""

# Colours (0xRRGGBB), matplotlib's tab10 where it has one.
COLOR_A_U = 0x1F77B4
"""The person's command a_u: blue."""
COLOR_A_R = 0xFF7F0E
"""The robot's command a_r: orange."""
COLOR_A_S = 0x2CA02C
"""The shared command a_s: green."""
COLOR_TARGET = 0xD62728
COLOR_PLACE = 0x2CA02C
COLOR_OBSTACLE = 0x4D4D59
COLOR_GRIPPER = 0x202020
COLOR_WORKSPACE = 0xEDE6D6
OBJECT_COLORS = (0xD94033, 0x3373D9, 0xE6BF33, 0x994DBF)
"""Block colours of the arm world's MJCF (block_0 ... block_3: the rgba of
:func:`sa_arm.worlds.arm.scene_mjcf.add_blocks`), used for the planar world's objects 0 ... 3."""
