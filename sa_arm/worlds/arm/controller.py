"""Task-space control of the gripper: ruckig smoothing, then mink differential IK.

One control tick (period ``dt`` [s], 2 ms by default):

1. **Smoothing.** A 3-DoF ruckig generator holds the end-effector *target* (position, velocity,
   acceleration in the base frame). In velocity mode it tracks a commanded end-effector velocity
   (the planar command; vertically, a return to the height velocity mode began at, with time
   constant :data:`~sa_arm.worlds.arm.constants.HEIGHT_HOLD_TIME`: the height is held); in
   position mode it moves
   to a point (the grasp / place primitives), jerk-limited either way.
2. **Edge stop.** In velocity mode the commanded velocity towards each edge of the table
   rectangle is limited to ``sqrt(2 a d)`` (``d`` the distance to that edge, ``a`` =
   :data:`~sa_arm.worlds.arm.constants.EDGE_BRAKE_ACCEL`), and an axis whose jerk-limited stop
   must begin is braked: its velocity target towards the edge is zero and it leaves ruckig's
   time synchronisation (:mod:`sa_arm.worlds.arm.edge_stop`), so it comes to rest on or before
   the edge within the acceleration and jerk limits. The target is finally clamped to the
   rectangle, a safety net that is counted (:attr:`TickReport.edge_stop`).
3. **Speed limit.** In velocity mode the edge-limited velocity is then scaled down, its
   direction kept, to :data:`~sa_arm.worlds.arm.constants.IK_SPEED_MARGIN` of the speed the
   joints can follow along it at ``q_cmd`` within their IK velocity caps
   (:mod:`sa_arm.worlds.arm.speed_limit`), so a stretched arm does not fall behind its target;
   counted (:attr:`TickReport.speed_limited`). Position mode (the primitives) is not scaled.
4. **IK.** mink solves one QP step on the commanded configuration ``q_cmd``: FrameTask (target
   pose: smoothed position, gripper pointing down, yaw held), PostureTask (ready posture),
   ConfigurationLimit, VelocityLimit (97 % of the URDF velocity limits) and a
   CollisionAvoidanceLimit (:class:`~sa_arm.worlds.arm.collision_limit.
   DisplacementCollisionLimit`: gripper and hand vs. table and obstacles, the held-block proxy
   vs. obstacles) and a :class:`~sa_arm.worlds.arm.torque_limit.TorqueLimit` (the step's
   inverse-dynamics feed-forward within :data:`~sa_arm.worlds.arm.constants.
   IK_EFFORT_FRACTION` of the URDF effort; dropped for a tick that has no step within it),
   solver daqp (called directly: :mod:`sa_arm.worlds.arm.qp`).
   ``q_cmd += v dt``.
   The IK target is the smoothed target, but at most
   :data:`~sa_arm.worlds.arm.constants.IK_STEP_LIMIT` from the commanded frame.
5. **Failure.** ``mink.NoSolutionFound``: ``q_cmd`` holds (zero velocity) and the tick is flagged.
   When the commanded frame ends up more than
   :data:`~sa_arm.worlds.arm.constants.IK_FAIL_DISTANCE` from the target (unreachable, or blocked
   by the collision limit) the tick is flagged ``ik_failed`` and the target is pulled back to the
   commanded frame at rest, so the arm holds position instead of chasing a target it cannot reach.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mink
import mujoco
import numpy as np
import ruckig

from sa_arm.errors import InvalidCommandError, check_finite_vector
from sa_arm.worlds.arm.collision_limit import DisplacementCollisionLimit
from sa_arm.worlds.arm.constants import (
    ARM_JOINTS,
    EDGE_BRAKE_ACCEL,
    EE_FRAME,
    EE_MAX_ACCEL,
    EE_MAX_JERK,
    EE_MAX_SPEED,
    EE_ROTATION,
    HEIGHT_HOLD_TIME,
    IK_COLLISION_TIME_CONSTANT,
    IK_DAMPING,
    IK_DETECTION_DISTANCE,
    IK_EFFORT_FRACTION,
    IK_FAIL_DISTANCE,
    IK_MIN_DISTANCE,
    IK_ORIENTATION_COST,
    IK_POSITION_COST,
    IK_POSTURE_COST,
    IK_SPEED_MARGIN,
    IK_STEP_LIMIT,
    READY_POSTURE,
    VERTICAL_ACCEL,
    VERTICAL_SPEED,
    arm_limits,
    finger_limits,
    ik_velocity_limit,
)
from sa_arm.worlds.arm.edge_stop import brake_distance, must_brake
from sa_arm.worlds.arm.qp import IkProblem
from sa_arm.worlds.arm.scene_mjcf import HELD_PROXY, PROXY_PARKED_POS
from sa_arm.worlds.arm.speed_limit import achievable_speed
from sa_arm.worlds.arm.torque_limit import TorqueLimit
from sa_arm.worlds.arm.urdf import matrix_to_quaternion

GRIPPER_GEOMS = (
    "r_gripper_l_finger_pad",
    "r_gripper_r_finger_pad",
    "right_gripper_base_link_0",
    "right_hand_link_0",
)
"""IK-model geoms kept away from the table and the obstacles."""


MIN_JERK = 0.01
"""Smallest jerk limit accepted [m/s^3]. At 0.01 a speed change of 0.35 m/s already takes
``2 sqrt(0.35 / 0.01)`` = 12 s; far below it ruckig's time calculation fails (at 1e-12 it
returns its error -101 instead of a trajectory)."""


def check_jerk(max_jerk: float, name: str = "max_jerk") -> float:
    """``max_jerk`` [m/s^3] as a float, or a ValueError naming ``name`` (finite and at least
    :data:`MIN_JERK`)."""
    try:
        j = float(max_jerk) if not isinstance(max_jerk, bool | str) else math.nan
    except (TypeError, ValueError):
        j = math.nan
    if not (math.isfinite(j) and j >= MIN_JERK):
        raise ValueError(
            f"{name}: expected a finite jerk limit >= {MIN_JERK} m/s^3, got {max_jerk!r}"
        )
    return j


@dataclass
class TickReport:
    """What one control tick did.

    Attributes:
        ik_failed: The QP had no solution, or the commanded frame is off the target.
        no_solution: ``mink.NoSolutionFound`` was raised.
        effort_relaxed: No step within the actuators' effort exists, so the step without that
            limit was kept (:class:`~sa_arm.worlds.arm.torque_limit.TorqueLimit`).
        edge_stop: The moving target was clamped at the table-rectangle edge (the safety net
            behind the edge brake, which stops it on the edge: :mod:`sa_arm.worlds.arm.
            edge_stop`). Not set for a target restarted outside the rectangle (``ik_failed``).
        speed_limited: The commanded velocity was scaled down to the speed the joints can
            follow (:mod:`sa_arm.worlds.arm.speed_limit`).
        target_error: Distance from the commanded frame to the smoothed target [m].
    """

    ik_failed: bool = False
    no_solution: bool = False
    effort_relaxed: bool = False
    edge_stop: bool = False
    speed_limited: bool = False
    target_error: float = 0.0


class TaskSpaceController:
    """Smoothed end-effector target -> commanded arm joint positions and velocities.

    Args:
        ik_model: The 7-DoF IK model of the scene (:func:`sa_arm.worlds.arm.scene_mjcf.ik_mjcf`).
        dt: Control period [s].
        bounds: Table rectangle in the base frame, ``(lo, hi)`` each (2,) [m] (x, y).
        max_jerk: Jerk limit of the smoothed target [m/s^3] (:data:`EE_MAX_JERK` by default),
            in both the velocity and the position mode.
    """

    def __init__(
        self,
        ik_model: mujoco.MjModel,
        dt: float,
        bounds: tuple[np.ndarray, np.ndarray],
        max_jerk: float = EE_MAX_JERK,
    ) -> None:
        self.model = ik_model
        self.max_jerk = check_jerk(max_jerk)
        self.dt = float(dt)
        self.lo = np.asarray(bounds[0], dtype=float)
        self.hi = np.asarray(bounds[1], dtype=float)
        self._lo = [float(x) for x in self.lo]
        self._hi = [float(x) for x in self.hi]
        self.configuration = mink.Configuration(ik_model)
        self.frame_task = mink.FrameTask(
            EE_FRAME, "site", position_cost=IK_POSITION_COST, orientation_cost=IK_ORIENTATION_COST
        )
        self.posture_task = mink.PostureTask(ik_model, cost=IK_POSTURE_COST)
        self.posture_task.set_target(np.asarray(READY_POSTURE))
        self._tasks: list[mink.tasks.BaseTask] = [self.frame_task, self.posture_task]
        lim = arm_limits()
        env = [
            ik_model.geom(i).name
            for i in range(ik_model.ngeom)
            if ik_model.geom(i).name == "table" or ik_model.geom(i).name.startswith("obstacle")
        ]
        obstacles = [g for g in env if g != "table"]
        pairs: list[tuple[list[str], list[str]]] = [(list(GRIPPER_GEOMS), env)]
        if obstacles:
            pairs.append(([HELD_PROXY], obstacles))
        self._speed_cap = ik_velocity_limit()
        self._jacobian = np.zeros((6, ik_model.nv))
        self.limits: list[mink.Limit] = [
            mink.ConfigurationLimit(ik_model),
            mink.VelocityLimit(ik_model, dict(zip(ARM_JOINTS, self._speed_cap.tolist()))),
            DisplacementCollisionLimit(
                ik_model,
                pairs,
                time_constant=IK_COLLISION_TIME_CONSTANT,
                minimum_distance_from_collisions=IK_MIN_DISTANCE,
                collision_detection_distance=IK_DETECTION_DISTANCE,
            ),
        ]
        self.effort_limit = TorqueLimit(lim.effort, IK_EFFORT_FRACTION)
        # Two assemblies of the QP: without the effort rows (most ticks need no more), and
        # with them (:meth:`_solve`)
        self._ik_free = IkProblem(self.configuration, self._tasks, self.limits, self.dt, IK_DAMPING)
        self.limits.append(self.effort_limit)
        self._ik = IkProblem(self.configuration, self._tasks, self.limits, self.dt, IK_DAMPING)
        self._proxy = ik_model.geom(HELD_PROXY).id
        # The proxy and the paddles are re-posed at run time: their frames must be computed
        # from geom_pos / geom_quat, not copied from the body (MuJoCo's "sameframe" shortcut).
        for name in (HELD_PROXY, *GRIPPER_GEOMS[:2]):
            ik_model.geom_sameframe[ik_model.geom(name).id] = 0
        self._site = ik_model.site(EE_FRAME).id
        # Finger paddles: the IK model welds them fully open; keep their closed positions and
        # the finger axis (site y, in the fused wrist body) to follow the physical opening.
        self._pads = np.array([ik_model.geom(n).id for n in GRIPPER_GEOMS[:2]])
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, ik_model.site_quat[self._site])
        self._finger_axis = R.reshape(3, 3)[:, 1]
        self._site_pos = ik_model.site_pos[self._site].copy()
        self._site_rot = R.reshape(3, 3).copy()
        self._quat_buf = np.zeros(4)
        stroke = float(finger_limits().upper[0])
        self._pad_closed = ik_model.geom_pos[self._pads].copy()
        self._pad_closed[0] -= self._finger_axis * stroke
        self._pad_closed[1] += self._finger_axis * stroke
        self._finger_opening = math.nan  # the model's paddles are where the IK model put them
        self.set_yaw(0.0)
        self._otg = ruckig.Ruckig(3, self.dt)
        self._inp = ruckig.InputParameter(3)
        self._out = ruckig.OutputParameter(3)
        self._inp.max_jerk = [self.max_jerk] * 3
        self._velocity_command = np.zeros(3)
        self._velocity_list = [0.0, 0.0, 0.0]
        # Farther than this [m] from an edge no stop towards it can be due: the brake distance
        # at full speed and acceleration (it grows with both).
        self._brake_reach = brake_distance(
            EE_MAX_SPEED, EE_MAX_ACCEL, self.dt, EE_MAX_ACCEL, self.max_jerk
        )
        self._braking: tuple[bool, bool] = (False, False)
        self.hold_height = math.nan
        """Height [m] (base frame) velocity mode holds the target at: where it began."""
        self.q_cmd = np.asarray(READY_POSTURE, dtype=float).copy()
        self.qd_cmd = np.zeros(7)
        self.target = np.zeros(3)
        self.target_velocity = np.zeros(3)
        self.position_mode = False

    # --- state ---------------------------------------------------------------------------------
    def reset(self, q: np.ndarray) -> None:
        """Start from configuration ``q`` [rad] at rest, the target on the commanded frame."""
        self.q_cmd = np.asarray(q, dtype=float).copy()
        self.qd_cmd = np.zeros(7)
        self.configuration.update(self.q_cmd)
        self.target = self.frame_position()
        self._hold_target(self.target)
        self.set_velocity(np.zeros(3))
        self.hold_height = float(self.target[2])
        self.set_held(False)
        self.set_yaw(0.0)

    def frame_position(self) -> np.ndarray:
        """Position of the gripper frame at ``q_cmd`` in the base frame (3,) [m]."""
        return self.configuration.data.site_xpos[self._site].copy()

    def set_held(self, held: bool) -> None:
        """Switch the held-block proxy in (at the gripper frame) or out (parked far away)."""
        if held:
            self.set_held_pose(np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]))
        else:
            self.model.geom_pos[self._proxy] = self._site_pos + self._site_rot @ PROXY_PARKED_POS

    def set_held_pose(self, position: np.ndarray, quaternion: np.ndarray) -> None:
        """Pose the held-block proxy like the physical block, relative to the gripper frame.

        Args:
            position: Block centre in the gripper frame (3,) [m].
            quaternion: Block orientation in the gripper frame (w, x, y, z).
        """
        m = self.model
        m.geom_pos[self._proxy] = self._site_pos + self._site_rot @ position
        mujoco.mju_mulQuat(self._quat_buf, m.site_quat[self._site], quaternion)
        m.geom_quat[self._proxy] = self._quat_buf

    def set_yaw(self, yaw: float) -> None:
        """Turn the commanded gripper orientation by ``yaw`` [rad] about the base z axis (0: the
        nominal :data:`~sa_arm.worlds.arm.constants.EE_ROTATION`)."""
        c, s = np.cos(yaw), np.sin(yaw)
        Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        self._quat = matrix_to_quaternion(Rz @ np.asarray(EE_ROTATION))
        self.yaw = float(yaw)

    def set_finger_opening(self, q: float) -> None:
        """Place the IK model's finger paddles at opening ``q`` [m] (0 closed) of each finger."""
        if q == self._finger_opening:
            return
        self._finger_opening = q
        self.model.geom_pos[self._pads[0]] = self._pad_closed[0] + self._finger_axis * q
        self.model.geom_pos[self._pads[1]] = self._pad_closed[1] - self._finger_axis * q

    def _hold_target(self, position: np.ndarray) -> None:
        self._inp.current_position = [float(x) for x in position]
        self._inp.current_velocity = [0.0, 0.0, 0.0]
        self._inp.current_acceleration = [0.0, 0.0, 0.0]
        self.target = np.asarray(position, dtype=float).copy()
        self.target_velocity = np.zeros(3)

    # --- commands -------------------------------------------------------------------------------
    def set_velocity(self, velocity: np.ndarray) -> None:
        """Track an end-effector velocity (3,) [m/s] in the base frame (velocity mode).

        Entering velocity mode (from position mode) fixes :attr:`hold_height` at the target's
        height; the vertical velocity returns the target to it (:meth:`_edge_limited`).

        Raises:
            sa_arm.errors.InvalidCommandError: ``velocity`` is not a finite (3,) vector (the
                controller is then unchanged).
        """
        velocity = check_finite_vector(velocity, "velocity", (3,))
        if self.position_mode:
            self.hold_height = float(self.target[2])
        self.position_mode = False
        self._velocity_command = np.asarray(velocity, dtype=float).copy()
        self._velocity_list = [float(x) for x in self._velocity_command]
        self._inp.control_interface = ruckig.ControlInterface.Velocity
        self._inp.max_velocity = [EE_MAX_SPEED, EE_MAX_SPEED, VERTICAL_SPEED]
        self._inp.max_acceleration = [EE_MAX_ACCEL] * 3

    def set_position(self, position: np.ndarray, speed: float | None = None) -> None:
        """Move the target to ``position`` (3,) [m] and stop there (position mode).

        Args:
            position: Goal of the gripper frame in the base frame [m].
            speed: Speed limit per axis [m/s] (default: planar limit in x, y and the vertical
                limit in z).

        Raises:
            sa_arm.errors.InvalidCommandError: ``position`` is not a finite (3,) vector, or
                ``speed`` not a finite positive number (the controller is then unchanged).
        """
        position = check_finite_vector(position, "position", (3,))
        if speed is not None and not (math.isfinite(speed) and speed > 0.0):
            raise InvalidCommandError(f"speed: expected a finite speed > 0 m/s, got {speed!r}")
        self.position_mode = True
        self._set_braking((False, False))
        self._inp.control_interface = ruckig.ControlInterface.Position
        vxy = EE_MAX_SPEED if speed is None else speed
        vz = VERTICAL_SPEED if speed is None else min(speed, VERTICAL_SPEED)
        self._inp.max_velocity = [vxy, vxy, vz]
        self._inp.max_acceleration = [EE_MAX_ACCEL, EE_MAX_ACCEL, VERTICAL_ACCEL]
        self._inp.target_position = [float(x) for x in position]
        self._inp.target_velocity = [0.0, 0.0, 0.0]
        self._inp.target_acceleration = [0.0, 0.0, 0.0]

    def position_reached(self, tolerance: float = 1e-4) -> bool:
        """In position mode: the target is at rest within ``tolerance`` [m] of its goal."""
        goal = np.asarray(self._inp.target_position)
        return bool(
            np.linalg.norm(self.target - goal) <= tolerance
            and np.linalg.norm(self.target_velocity) <= 1e-3
        )

    # --- one tick ---------------------------------------------------------------------------------
    def _set_braking(self, braking: tuple[bool, bool]) -> None:
        """Take the braked axes out of ruckig's time synchronisation (the others keep it), so
        each braked axis follows its own time-optimal stop."""
        if braking == self._braking:
            return
        self._braking = braking
        if braking == (False, False):
            self._inp.per_dof_synchronization = None
        else:
            free, timed = ruckig.Synchronization.No, ruckig.Synchronization.Time
            self._inp.per_dof_synchronization = [
                free if braking[0] else timed,
                free if braking[1] else timed,
                timed,
            ]

    def _speed_limited(self, v: list[float], report: TickReport) -> list[float]:
        """The velocity ``v`` (3,) [m/s] scaled down (direction kept) to
        :data:`~sa_arm.worlds.arm.constants.IK_SPEED_MARGIN` of the speed the joints can follow
        along it at ``q_cmd`` (:func:`~sa_arm.worlds.arm.speed_limit.achievable_speed`), and
        ``report.speed_limited`` set. ``v`` itself where that speed is not exceeded. Scaling
        keeps each component between zero and itself, so the edge limits ``v`` met still hold."""
        speed = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
        if speed == 0.0:
            return v
        J = self._jacobian
        mujoco.mj_jacSite(self.model, self.configuration.data, J[:3], J[3:], self._site)
        cap = IK_SPEED_MARGIN * achievable_speed(J, np.array(v), self._speed_cap)
        if speed <= cap:
            return v
        report.speed_limited = True
        k = cap / speed
        return [x * k for x in v]

    def _edge_limited(self) -> list[float]:
        """The commanded velocity (3,) [m/s] with its x and y components towards each edge
        limited to ``sqrt(2 a d)``, and zero towards an edge whose stop must begin
        (:func:`~sa_arm.worlds.arm.edge_stop.must_brake`, from the target's velocity and
        acceleration; the braked axes are set apart in ruckig), and the vertical return to
        :attr:`hold_height`. In Python floats: the operations of ``np.clip`` (``max`` then
        ``min``, keeping the first operand on ties) on scalars, at a fraction of the cost."""
        out = list(self._velocity_list)
        gain = 2.0 * EDGE_BRAKE_ACCEL
        inp = self._inp
        reach, dt, A, J = self._brake_reach, self.dt, EE_MAX_ACCEL, self.max_jerk
        braking = [False, False]
        for i in (0, 1):
            p = float(self.target[i])
            d_lo = p - self._lo[i]
            d_hi = self._hi[i] - p
            low = -math.sqrt(gain * (d_lo if d_lo >= 0.0 else 0.0))
            high = math.sqrt(gain * (d_hi if d_hi >= 0.0 else 0.0))
            if d_hi <= reach or d_lo <= reach:
                v = float(inp.current_velocity[i])
                a = float(inp.current_acceleration[i])
                if d_hi <= reach and must_brake(d_hi, v, a, dt, A, J):
                    high = 0.0
                    braking[i] = True
                if d_lo <= reach and must_brake(d_lo, -v, -a, dt, A, J):
                    low = 0.0
                    braking[i] = True
            v = out[i]
            v = v if v > low else low
            out[i] = v if v < high else high
        self._set_braking((braking[0], braking[1]))
        dz = self.hold_height - float(self.target[2])
        if dz != 0.0:  # only after an IK failure moved the target off the hold height
            vz = out[2] + dz / HEIGHT_HOLD_TIME
            out[2] = max(-VERTICAL_SPEED, min(VERTICAL_SPEED, vz))
        return out

    def _smooth(self, report: TickReport) -> None:
        """Advance the ruckig target by one tick; sets ``report.edge_stop`` when the clamp to
        the rectangle stopped it at the edge, and ``report.speed_limited``. A target that
        starts the tick outside the rectangle was restarted there, at rest on the arm's frame
        after an IK failure (a blocked arm's frame can be a few mm past an edge); it is clamped
        onto the edge too, but that is part of the restart (counted as the IK failure), not the
        stop of a moving target."""
        inp, out = self._inp, self._out
        t0, t1 = self.target[0], self.target[1]
        inside = self._lo[0] <= t0 <= self._hi[0] and self._lo[1] <= t1 <= self._hi[1]
        if not self.position_mode:
            inp.target_velocity = self._speed_limited(self._edge_limited(), report)
            inp.target_acceleration = [0.0, 0.0, 0.0]
        result = self._otg.update(inp, out)
        if result not in (ruckig.Result.Working, ruckig.Result.Finished):
            self._hold_target(self.target)  # invalid input: hold still
            return
        out.pass_to_input(inp)
        new = out.new_position
        x, y = new[0], new[1]
        cx = x if x > self._lo[0] else self._lo[0]
        cx = cx if cx < self._hi[0] else self._hi[0]
        cy = y if y > self._lo[1] else self._lo[1]
        cy = cy if cy < self._hi[1] else self._hi[1]
        p = np.array((cx, cy, new[2]))
        vel = np.array(out.new_velocity)
        edge = cx != x or cy != y
        if edge:
            acc = np.array(out.new_acceleration)
            hit = [cx != x, cy != y, False]
            vel[hit] = 0.0
            acc[hit] = 0.0
            inp.current_position = p.tolist()
            inp.current_velocity = vel.tolist()
            inp.current_acceleration = acc.tolist()
        self.target_velocity = vel
        self.target = p
        report.edge_stop = edge and inside

    def set_dynamics(self, mass: np.ndarray, bias: np.ndarray) -> None:
        """The arm's joint-space inertia (7, 7) [kg m^2] and bias less passive forces (7,)
        [N m] at the present state, for the next tick's effort limit (:class:`~sa_arm.worlds.
        arm.torque_limit.TorqueLimit`; without them the step is not limited by effort)."""
        self.effort_limit.set_dynamics(mass, bias, self.qd_cmd)

    def _solve(self, report: TickReport) -> np.ndarray:
        """One IK step within the effort limit; without it if no step within it exists.

        The QP is strictly convex (damped), so when the optimum without the effort rows
        satisfies them it is also the optimum with them: the rows are only assembled and solved
        for the ticks whose unlimited step would need more than the effort fraction.
        """
        v = self._ik_free.solve()
        limit = self.effort_limit
        if not limit.has_dynamics or limit.admits(v, self.dt):
            return v
        try:
            return self._ik.solve()
        except mink.NoSolutionFound:
            report.effort_relaxed = True
            return v

    def tick(self) -> TickReport:
        """Smooth the target, solve one IK step and integrate ``q_cmd``."""
        report = TickReport()
        self._smooth(report)
        task = self.frame_task
        cfg = self.configuration
        # The IK chases the target from at most IK_STEP_LIMIT away, so a blocked or jumping
        # target cannot ask for a jerk in the joints (and saturate the actuators).
        frame = cfg.data.site_xpos[self._site]
        lead = self.target - frame
        dist = float(np.sqrt(lead @ lead))
        goal = self.target if dist <= IK_STEP_LIMIT else frame + lead * (IK_STEP_LIMIT / dist)
        task.set_target(mink.SE3(np.concatenate([self._quat, goal])))
        try:
            v = self._solve(report)
        except mink.NoSolutionFound:
            report.no_solution = True
            v = np.zeros(7)
        self.qd_cmd = v
        if not report.no_solution:
            cfg.integrate_inplace(v, self.dt)
            self.q_cmd = cfg.q.copy()
        frame = cfg.data.site_xpos[self._site]
        err = frame - self.target
        report.target_error = math.sqrt(err @ err)  # np.linalg.norm's own formula for (3,)
        if report.no_solution or report.target_error > IK_FAIL_DISTANCE:
            report.ik_failed = True
            self._hold_target(frame.copy())
        return report
