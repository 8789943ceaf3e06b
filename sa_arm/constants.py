"""Constants of the planar pick-and-place task, each with its unit and source.

Every number that more than one module needs lives here. The arm world maps the planar
workspace onto a table rectangle of exactly this size (a rigid offset, no rescaling), so these
numbers are shared by both worlds.

Sources:
- The paper (Oh, Toussaint, Mainprice, RSS 2019 workshop) fixes: 4 candidate objects, one place
  location, a 28 x 28 intent grid over the workspace, obstacles in the second task.
- The workspace size was chosen so that the whole rectangle is reachable by Baxter's right arm
  with the gripper pointing down (checked with Pinocchio on example-robot-data's URDF; see the
  arm world's reachability check).
- Speeds and accelerations are those of a teleoperated gripper driven by hand velocity (Leap
  Motion style rate control); they are design choices of this package, documented here.
"""

from __future__ import annotations

# --- Workspace -----------------------------------------------------------------------------
WORKSPACE_SIZE: tuple[float, float] = (0.40, 0.40)
"""Width (x) and depth (y) of the planar workspace [m]; origin at its lower-left corner."""

INTENT_GRID: int = 28
"""Cells per side of the intent heatmap (the paper's 28 x 28 grid)."""

# --- Task ----------------------------------------------------------------------------------
N_OBJECTS: int = 4
"""Candidate objects per scene (the paper's four square objects)."""

MAX_OBSTACLES: int = 3
"""Obstacles per scene at most; the fixed-size obstacle encoding has this many slots."""

OBJECT_SIDE_RANGE: tuple[float, float] = (0.03, 0.05)
"""Side length of a square object [m], sampled per object."""

PLACE_RADIUS: float = 0.03
"""Radius of the place location [m]: releasing the object within it completes the task."""

MAX_PLACE_RADIUS: float = 0.5 * min(WORKSPACE_SIZE)
"""Largest place radius a scene may have [m] (0.2): a wider place location would take in
most of the workspace, so releasing anywhere would count as placing."""

STILL_RADIUS: float = 0.005
"""The gripper counts as still while it stays within this distance of where it stopped [m]
(:class:`sa_arm.stillness.Stillness`: the rollouts' ``still_time_at_end``, the override's
stall detection)."""

# --- Planar gripper dynamics -----------------------------------------------------------------
DT: float = 0.05
"""Decision period of the planar world [s] (20 Hz: operator, networks and world step)."""

MAX_SPEED: float = 0.35
"""Speed limit of the gripper [m/s]."""

MAX_ACCEL: float = 2.0
"""Acceleration limit of the gripper [m/s^2]."""

VELOCITY_TIME_CONSTANT: float = 0.08
"""Time constant of the first-order response of the gripper velocity to the command [s]."""

GRASP_DURATION: float = 0.2
"""Time the gripper holds still while closing or opening [s] (the grasp and place phases)."""

TIMEOUT: float = 30.0
"""Episode time limit [s]."""

MAX_STEPS: int = round(TIMEOUT / DT)
"""Episode step limit [steps]."""

CONTACT_SKIN: float = 1e-6
"""Distance kept between the gripper and an obstacle surface after a contact stop [m]."""
