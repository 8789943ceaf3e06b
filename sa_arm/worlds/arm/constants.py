"""Constants of the Baxter arm world, each with its unit and source.

Robot numbers (joint axes, origins, position / velocity / effort limits, inertias) are *read* from
example-robot-data's Baxter URDF (:func:`urdf_path`), never retyped: :func:`arm_limits` returns
them. Everything else here is a design choice of this package, documented where it is defined.

Frames. The MuJoCo world frame is Baxter's ``base`` frame (x forward, y to the robot's left,
z up). The planar workspace ``[0, W] x [0, H]`` of :mod:`sa_arm.constants` is mapped onto a table
rectangle by the rigid transform of :mod:`sa_arm.worlds.arm.table_frame`: planar ``y`` points away
from the robot's chest (base ``+x``), planar ``x`` to the robot's right (base ``-y``), a rotation
of -90 degrees about z plus the offset :data:`TABLE_ORIGIN`; the operator looks over the robot's
shoulder, "up" on the screen is "forward" for the arm.
"""

from __future__ import annotations

import importlib.metadata
from functools import cache
from pathlib import Path
from typing import NamedTuple

import numpy as np

from sa_arm.constants import MAX_ACCEL, MAX_SPEED
from sa_arm.worlds.arm.urdf import Robot, UrdfError, load_urdf

# --- robot description -----------------------------------------------------------------------
URDF_DISTRIBUTION = "example-robot-data"
URDF_RELATIVE_PATH = (
    "cmeel.prefix/share/example-robot-data/robots/baxter_description/urdf/baxter.urdf"
)
"""Location of Baxter's URDF inside the installed ``example-robot-data`` distribution."""

ARM_JOINTS: tuple[str, ...] = (
    "right_s0",
    "right_s1",
    "right_e0",
    "right_e1",
    "right_w0",
    "right_w1",
    "right_w2",
)
"""The 7 actuated joints of the right arm, in chain order."""

FINGER_JOINTS: tuple[str, str] = ("r_gripper_l_finger_joint", "r_gripper_r_finger_joint")
"""The two prismatic finger joints of the right electric gripper (the URDF mimics r = -l)."""

EE_FRAME = "right_gripper"
"""End-effector frame of the URDF (``right_endpoint`` fixed joint): between the fingertips."""

LEFT_ARM_PARK: dict[str, float] = {
    "left_s0": 0.9,
    "left_s1": -0.4,
    "left_e0": 0.0,
    "left_e1": 2.3,
    "left_w0": 0.0,
    "left_w1": -0.4,
    "left_w2": 0.0,
}
"""Parked left arm [rad]: folded to the robot's left, away from the table rectangle."""


def urdf_path() -> Path:
    """Path of Baxter's URDF in the installed example-robot-data distribution.

    Raises:
        UrdfError: example-robot-data is not installed, or the file is not where expected.
    """
    try:
        dist = importlib.metadata.distribution(URDF_DISTRIBUTION)
    except importlib.metadata.PackageNotFoundError:
        raise UrdfError(
            f"the {URDF_DISTRIBUTION!r} distribution is not installed (pip install "
            f"{URDF_DISTRIBUTION})"
        ) from None
    path = Path(str(dist.locate_file(URDF_RELATIVE_PATH)))
    if not path.is_file():
        raise UrdfError(f"Baxter URDF not found at {path} (inside {URDF_DISTRIBUTION})")
    return path


def baxter_urdf() -> Robot:
    """The parsed Baxter URDF (cached)."""
    return load_urdf(str(urdf_path()))


class JointLimits(NamedTuple):
    """Limits of a set of joints, from the URDF ``<limit>`` tags.

    Attributes:
        lower: Lower position limits [rad] (or [m] for fingers).
        upper: Upper position limits [rad] (or [m]).
        velocity: Velocity limits [rad/s] (or [m/s]).
        effort: Effort limits [N m] (or [N]).
    """

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray


@cache
def _limits(names: tuple[str, ...]) -> JointLimits:
    robot = baxter_urdf()
    rows = []
    for n in names:
        lim = robot.joint(n).limit
        if lim is None:
            raise UrdfError(f"joint {n!r} has no <limit> in the URDF")
        rows.append((lim.lower, lim.upper, lim.velocity, lim.effort))
    arr = np.array(rows, dtype=float)
    arr.setflags(write=False)
    return JointLimits(arr[:, 0], arr[:, 1], arr[:, 2], arr[:, 3])


def arm_limits() -> JointLimits:
    """Limits of :data:`ARM_JOINTS` read from the URDF (velocity 1.5 / 4.0 rad/s, effort 50 /
    15 N m)."""
    return _limits(ARM_JOINTS)


def finger_limits() -> JointLimits:
    """Limits of :data:`FINGER_JOINTS` read from the URDF (stroke 20.833 mm, 20 N)."""
    return _limits(FINGER_JOINTS)


# --- table and scene layout ---------------------------------------------------------------------
TABLE_ORIGIN: tuple[float, float] = (0.42, -0.10)
"""Base-frame (x, y) [m] of the planar workspace origin (0, 0): the rectangle is
x in [0.42, 0.82], y in [-0.50, -0.10]. Shifted 2 cm forward and 5 cm right of the first guess
(x in [0.40, 0.80], y in [-0.45, -0.05]), where the near-left corner needed ``right_s0`` at its
limit; here every joint keeps >= 0.119 rad from its limits on a 6 x 6 x 2 grid (``sa-arm
arm-reachability --per-side 6``)."""
TABLE_ROTATION: float = -np.pi / 2
"""Rotation [rad] about base z from planar axes to base axes (planar x -> base -y)."""
TABLE_TOP_Z: float = -0.115
"""Height of the table top in the base frame [m] (reachable band z in [-0.10, 0.0] for the
gripper frame pointing down, measured with Pinocchio DLS IK, lies just above it)."""
TABLE_EXTENT: tuple[float, float, float, float] = (0.25, 1.00, -0.65, 0.25)
"""Table top (x_min, x_max, y_min, y_max) in the base frame [m]; it contains the rectangle."""
TABLE_THICKNESS: float = 0.04
"""Thickness of the table top [m]."""
HOVER_HEIGHT: float = 0.10
"""Height of the gripper frame above the table top during planar motion [m]: the fingertips
(5 mm below the frame) clear a held 4 cm block over the other blocks by 1.5 cm."""
GRASP_HEIGHT: float = 0.02
"""Height of the gripper frame above the table top when closing on a block [m]: the finger
paddles (ending 5 mm below the frame) overlap the block's lower 2.5 cm, 15 mm above the table."""
BLOCK_HEIGHT: float = 0.04
"""Height of every block [m]."""
BLOCK_DENSITY: float = 600.0
"""Block density [kg/m^3] (wood): a 4 cm block weighs about 38 g."""
OBSTACLE_HEIGHT: float = 0.11
"""Height of the obstacle columns above the table [m]. They stop the fingers (lowest 5 mm below
the gripper frame) and a held block at hover height, like the planar world's obstacles stop the
point gripper, while the gripper body (its base capsule >= 0.124 m above the table even at grasp
height) always passes over them: only the finger paddles and the held block can meet them."""
PLACE_MARKER_HEIGHT: float = 0.001
"""Thickness of the place-location marker disc [m] (visual only)."""

EE_ROTATION: tuple[tuple[float, float, float], ...] = (
    (0.0, 1.0, 0.0),
    (1.0, 0.0, 0.0),
    (0.0, 0.0, -1.0),
)
"""Commanded orientation of the gripper frame in the base frame (rows of the matrix): z down,
fingers closing along base x (planar y), so the fingers are only 1 cm wide along planar x, the
direction across the gaps between obstacles that the gripper threads through."""
READY_POSTURE: tuple[float, ...] = (1.087, -0.987, -0.379, 1.935, 0.329, 0.683, 1.293)
"""Arm posture [rad] with the gripper pointing down above the middle of the rectangle; the
seed of every static IK solve and the PostureTask target."""

# --- control ------------------------------------------------------------------------------------
CONTROL_RATE: float = 500.0
"""Control ticks per second [Hz] (ruckig + mink + joint targets)."""
PHYSICS_SUBSTEPS: int = 2
"""MuJoCo steps per control tick (time step 1 ms at 500 Hz)."""
EE_MAX_SPEED: float = MAX_SPEED
"""Planar speed limit of the end effector [m/s] (the planar world's)."""
EE_MAX_ACCEL: float = MAX_ACCEL
"""Acceleration limit of the smoothed end-effector target [m/s^2] (the planar world's)."""
EE_MAX_JERK: float = 30.0
"""Jerk limit of the smoothed end-effector target [m/s^3]."""
EDGE_BRAKE_ACCEL: float = 0.5 * MAX_ACCEL
"""Deceleration [m/s^2] of the ``sqrt(2 a d)`` cap on the commanded velocity towards a
table-rectangle edge (half the acceleration limit, leaving room for the jerk-limited ramp). It
is the cap's, not the target's: an axis whose jerk-limited stop must begin brakes within
:data:`EE_MAX_ACCEL` and :data:`EE_MAX_JERK` (:mod:`sa_arm.worlds.arm.edge_stop`; checked in
``tests/test_arm_edge_stop.py``), so its deceleration can reach :data:`EE_MAX_ACCEL`."""
VERTICAL_SPEED: float = 0.15
"""Speed limit of the grasp / place descents and lifts [m/s]."""
VERTICAL_ACCEL: float = 1.0
"""Acceleration limit of the descents and lifts [m/s^2]."""
HEIGHT_HOLD_TIME: float = 0.2
"""Time constant [s] with which velocity mode returns the target to the height it entered
velocity mode at: its vertical velocity is ``(hold height - target height) / HEIGHT_HOLD_TIME``
within :data:`VERTICAL_SPEED`. Exactly 0 while nothing moves the target vertically; after an IK
failure restarts the target on the commanded frame, height included, it removes the drift
(before it, up to 20 mm over 100 assisted ``obstacles`` episodes). Slow against the smoothing's
own response (``EE_MAX_ACCEL / EE_MAX_JERK`` = 0.067 s), so the height loop does not ring."""
ALIGN_TOLERANCE: float = 0.003
"""Planar distance [m] from the block centre at which the grasp descent may start."""

JOINT_KP: tuple[float, ...] = (1500.0, 1500.0, 800.0, 800.0, 200.0, 200.0, 100.0)
"""Stiffness of the joint position actuators [N m / rad]."""
JOINT_KV: tuple[float, ...] = (60.0, 60.0, 30.0, 30.0, 6.0, 6.0, 3.0)
"""Damping of the joint position actuators [N m s / rad]."""
JOINT_ARMATURE: tuple[float, ...] = (0.5, 0.5, 0.2, 0.2, 0.05, 0.05, 0.05)
"""Reflected rotor inertia of each arm joint [kg m^2] (a design choice; Baxter's series-elastic
actuators are not modelled)."""
FINGER_KP: float = 2000.0
"""Stiffness of each finger's position actuator [N/m]; its force is clipped to the URDF
effort limit (20 N)."""
FINGER_KV: float = 20.0
"""Damping of each finger's position actuator [N s/m]."""
FINGER_ARMATURE: float = 0.05
"""Reflected inertia of each finger slide [kg]."""

IK_VELOCITY_FRACTION: float = 0.97
"""Fraction of the URDF joint velocity limits given to mink's VelocityLimit: the physical
joints track the commanded velocity closely and must stay within the URDF limits themselves.
Until 2026-12-17 the joint PD was referenced to the end of each tick, and at this limit a joint
ran up to 11 % past the URDF limit (`learned` with the noisily optimal operator on the arm,
joint ``right_e0``: 1.52-1.67 rad/s against 1.455 commanded and 1.5 allowed; 23 ticks in 40
episodes). With the mid-tick reference (:meth:`~sa_arm.worlds.arm.world.ArmWorld.tick`) those
episodes have none. The re-aggregated arbiters of 2026-12-17 found another cause (35 ticks in
the same 40 episodes): a joint's jump at another's velocity cap needing more than the
actuators' effort, now excluded by :data:`IK_EFFORT_FRACTION`. Counted as
``velocity_limit_violations`` in ``sa-arm transfer``."""


def ik_velocity_limit() -> np.ndarray:
    """The IK's joint velocity caps (7,) [rad/s]: :data:`IK_VELOCITY_FRACTION` of the URDF
    limits of :data:`ARM_JOINTS` (mink's VelocityLimit, and the speed limit's estimate)."""
    return IK_VELOCITY_FRACTION * arm_limits().velocity


IK_SPEED_MARGIN: float = 0.9
"""Fraction of the speed the joints can follow along the commanded direction (within their IK
velocity caps, :func:`~sa_arm.worlds.arm.speed_limit.achievable_speed`) that the velocity-mode
target may move at. Below 1 because the IK's QP also holds the posture and the collision
margins and so needs a little more joint speed than the minimum-norm estimate (0.9 was set
before any evaluation run and not tuned on one). The limit acts
where the arm is stretched, away from the robot: along base +x from scene ``open`` 4 at full
speed it starts at x = 0.65 m (estimate 0.39 m/s). ``sa-arm arm-reachability`` (9 x 9 grid,
two heights, worst of 32 planar directions): full speed is slowed in some direction at 74 of
162 points, in the half of the rectangle away from the robot; the slowest point allows
0.10 m/s."""
IK_EFFORT_FRACTION: float = 0.8
"""Fraction of the URDF effort limits the IK step's inverse-dynamics feed-forward may use
(:class:`~sa_arm.worlds.arm.torque_limit.TorqueLimit`); the rest is left to the joint PD's
corrections, which stay within a few N m while the joints track (measured on the arm)."""
IK_POSITION_COST: float = 1.0
"""FrameTask position cost [cost / m]."""
IK_ORIENTATION_COST: float = 0.5
"""FrameTask orientation cost [cost / rad]."""
IK_POSTURE_COST: float = 1e-2
"""PostureTask cost [cost / rad]."""
IK_DAMPING: float = 1e-4
"""Levenberg-Marquardt damping of the IK [unitless]."""
IK_MIN_DISTANCE: float = 0.005
"""Distance mink keeps between gripper geoms and the table / obstacles [m]."""
IK_COLLISION_TIME_CONSTANT: float = 0.05
"""Time constant of the approach to the collision margin [s]: the gripper brakes over the last
centimetres (about 4 m/s^2 from 0.2 m/s) instead of stopping within one tick, which the
physical arm would overshoot."""
IK_DETECTION_DISTANCE: float = 0.03
"""Distance at which mink's collision avoidance becomes active [m]."""
IK_STEP_LIMIT: float = 0.002
"""Largest distance [m] between the commanded frame and the goal given to the IK in one tick
(tracking at full speed leads by 0.7 mm)."""
IK_FAIL_DISTANCE: float = 0.005
"""Distance [m] between the commanded frame and the smoothed target above which the step is
flagged ``ik_failed`` (unreachable or blocked target)."""

SLEEP_TOLERANCE = 1e-3
"""Speed under which a block at rest falls asleep [m/s, rad/s] (MuJoCo's default, 1 mm/s).

A sleeping block costs nothing per physics step: no contacts with the table, no constraint
rows (the four resting blocks are 16 contacts and 64 rows of the solver otherwise). A contact
with an awake body (the fingers, a held block) wakes it. The arm's own tree never sleeps (it is
actuated). Measured: one ``mj_step`` with the four blocks asleep 17.5 us, awake 37.3 us."""
