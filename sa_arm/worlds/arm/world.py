"""The arm world: Baxter's right arm in MuJoCo, presented in the plane.

Implements the :class:`~sa_arm.worlds.base.World` protocol exactly like the planar world: one
:meth:`ArmWorld.step` advances ``dt = sa_arm.constants.DT`` [s], the task rules are those of
:mod:`sa_arm.worlds.task` (grasp flag acts on the position at the start of the step; WRONG_OBJECT
and DROPPED end the episode at once; SUCCESS after the place; TIMEOUT after ``max_steps``).

A step runs ``CONTROL_RATE * DT`` control ticks (:meth:`ArmWorld.tick`: ruckig + mink + joint
targets + ``PHYSICS_SUBSTEPS`` MuJoCo steps). In REACH and CARRY the planar command (speed-clipped
to ``MAX_SPEED``, flagged ``clipped``) is the end-effector velocity in the table plane at hover
height; in GRASP and PLACE the primitives of :mod:`sa_arm.worlds.arm.primitives` run and the
command is ignored. Physics that diverges ends the episode with FAULT (``info["fault"]``).
A grasp that fails verification reopens, lifts and returns to REACH
(``info["grasp_failed"]``); a held block that slips out during the carry ends the episode DROPPED,
and so does a place that leaves the block off the table or away from under the gripper.

The view is planar: the gripper frame and the blocks projected onto the table through the rigid
map of :mod:`sa_arm.worlds.arm.table_frame`.

**Obstacles seen by the networks (the one adapter beyond the rigid map).** The planar world's
gripper is a point; the arm's is the finger paddles (and, while carrying, the block between
them), which the IK keeps ``IK_MIN_DISTANCE`` from every obstacle. A point-gripper policy
routes closer to obstacles than the paddles fit: the arm stops up to ~2.7 cm short of a surface
the view shows free, and the assisted command keeps pushing into it (measured in
``sa_arm/worlds/arm/README.md``). :meth:`ArmWorld.assistance_view` is the view the assistance
networks read: each obstacle grown by that footprint
(:func:`~sa_arm.worlds.arm.footprint.configuration_space_obstacles` of
:func:`~sa_arm.worlds.arm.footprint.hand_footprint` plus ``IK_MIN_DISTANCE``), the obstacles of
the point the networks steer, so that touching one is where the arm stops, as in the planar
world. :meth:`ArmWorld.view` (what the person, the gym env and the records see), the physics, the
IK and the task rules keep the real obstacles. ``configuration_space_view=False`` gives the
networks the real obstacles too.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import mujoco
import numpy as np

from sa_arm.constants import DT, MAX_SPEED, MAX_STEPS, WORKSPACE_SIZE
from sa_arm.errors import SaArmError, check_finite_vector
from sa_arm.scene import Scene
from sa_arm.worlds.arm import primitives
from sa_arm.worlds.arm.checks import check_count
from sa_arm.worlds.arm.constants import (
    ARM_JOINTS,
    BLOCK_HEIGHT,
    CONTROL_RATE,
    EE_FRAME,
    EE_MAX_JERK,
    HOVER_HEIGHT,
    IK_MIN_DISTANCE,
    JOINT_KP,
    JOINT_KV,
    PHYSICS_SUBSTEPS,
    TABLE_TOP_Z,
)
from sa_arm.worlds.arm.controller import TaskSpaceController, TickReport, check_jerk
from sa_arm.worlds.arm.footprint import configuration_space_obstacles, hand_footprint
from sa_arm.worlds.arm.gripper import Gripper
from sa_arm.worlds.arm.ik import solve_pose
from sa_arm.worlds.arm.primitives import Primitive, PrimitiveContext
from sa_arm.worlds.arm.scene_models import build_scene_models
from sa_arm.worlds.arm.table_frame import (
    base_to_planar,
    base_vector_to_planar,
    planar_to_base,
    planar_to_point,
    planar_vector_to_base,
)
from sa_arm.worlds.base import (
    Outcome,
    Phase,
    PlanarView,
    StepResult,
    check_grasp,
    check_scene,
)
from sa_arm.worlds.task import grasp_candidate, in_place_zone

FEEDFORWARD = np.array(JOINT_KV) / np.array(JOINT_KP)
"""Velocity lead [s] added to the position targets: ``ctrl = q_cmd + (kv/kp) qd_cmd`` makes the
position actuator a PD on (q_cmd, qd_cmd)."""
INV_KP = 1.0 / np.array(JOINT_KP)
"""Inverse stiffness of the arm position actuators [rad / (N m)]."""
DROP_HEIGHT = 0.01
"""A held block whose bottom is within this of the table during the carry has been dropped [m]."""
_DIVERGENCE_WARNINGS = (
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADQACC,
)
"""MuJoCo's warnings for a state it found bad and reset (:meth:`ArmWorld._divergence`)."""


def _as_slice(indices: list[int]) -> slice | np.ndarray:
    """``indices`` as a slice when they are consecutive (a view, no gather), else an array."""
    a = np.asarray(indices, dtype=int)
    if a.size and np.array_equal(a, np.arange(a[0], a[0] + a.size)):
        return slice(int(a[0]), int(a[0]) + a.size)
    return a


class ArmWorldError(SaArmError, RuntimeError):
    """The arm world was used out of order (e.g. ``step`` before ``reset``)."""


class ArmWorld:
    """One pick-and-place episode on the Baxter arm, seen in the plane.

    Args:
        control_rate: Control ticks per second [Hz].
        substeps: Physics steps per control tick.
        max_steps: Episode time limit [steps of ``dt``].
        record: Keep per-tick tracking records in :attr:`records` (for the evaluation).
        configuration_space_view: Give the assistance networks the obstacles grown by the
            gripper's footprint (:meth:`assistance_view`, module docstring); False gives them
            the real obstacles.
        ee_max_jerk: Jerk limit of ruckig's smoothed end-effector target [m/s^3]: how fast the
            arm takes up a change of the planar command (``sa_arm/worlds/arm/README.md``,
            "Response to the command").
    """

    dt: float = DT

    def __init__(
        self,
        control_rate: float = CONTROL_RATE,
        substeps: int = PHYSICS_SUBSTEPS,
        max_steps: int = MAX_STEPS,
        record: bool = False,
        configuration_space_view: bool = True,
        ee_max_jerk: float = EE_MAX_JERK,
    ) -> None:
        self.ee_max_jerk = check_jerk(ee_max_jerk, "ee_max_jerk")
        real = isinstance(control_rate, int | float | np.integer | np.floating)
        if isinstance(control_rate, bool) or not (
            real and math.isfinite(control_rate) and control_rate > 0.0
        ):
            raise ValueError(f"control_rate: expected a positive rate [Hz], got {control_rate!r}")
        substeps = check_count(substeps, "substeps")
        self.control_rate = float(control_rate)
        self.configuration_space_view = bool(configuration_space_view)
        self.substeps = int(substeps)
        self.tick_dt = 1.0 / self.control_rate
        self.ticks_per_step = round(DT * self.control_rate)
        if abs(self.ticks_per_step * self.tick_dt - DT) > 1e-9:
            raise ValueError(f"control_rate: {control_rate} Hz does not divide DT = {DT} s")
        self.max_steps = check_count(max_steps, "max_steps")
        self.record = record
        self.records: list[np.ndarray] = []
        self.scene: Scene | None = None

    # --- reset ---------------------------------------------------------------------------------
    def reset(self, scene: Scene) -> PlanarView:
        """Build the scene's models, put the gripper at hover height over ``scene.start``.

        Raises:
            TypeError: ``scene`` is not a :class:`~sa_arm.scene.Scene`.
            sa_arm.errors.SceneError: the scene cannot be built on the table
                (:func:`~sa_arm.worlds.arm.scene_models.build_scene_models`). The world is
                then unchanged: the episode before it (if any) goes on.
        """
        models = build_scene_models(check_scene(scene))
        self.scene = scene
        model = models.physics
        model.opt.timestep = self.tick_dt / self.substeps
        self.model = model
        self.data = mujoco.MjData(model)
        self._warnings_seen = [0] * len(_DIVERGENCE_WARNINGS)
        self.ik_model = models.ik
        jids = [model.joint(n).id for n in ARM_JOINTS]
        self._qadr = _as_slice([model.jnt_qposadr[j] for j in jids])
        self._dadr = _as_slice([model.jnt_dofadr[j] for j in jids])
        self._act = _as_slice([model.actuator(n).id for n in ARM_JOINTS])
        self._site = model.site(EE_FRAME).id
        self._qacc = np.zeros(model.nv)
        self._tau = np.zeros(model.nv)
        self._mass = np.zeros((model.nv, model.nv))
        self._rel_quat = np.zeros(4)
        self._block_body = np.array([model.body(f"block_{i}").id for i in range(4)])
        self._block_geom = np.array([model.geom(f"block_{i}").id for i in range(4)])
        arm_geom = model.geom_contype == 4
        env_geom = model.geom_contype == 1
        # (ngeom, ngeom): the pair is arm-vs-environment, in either order.
        self._arm_env_pair = np.outer(arm_geom, env_geom) | np.outer(env_geom, arm_geom)
        lo = planar_to_base(np.zeros(2))
        hi = planar_to_base(np.array(WORKSPACE_SIZE))
        self.controller = TaskSpaceController(
            self.ik_model,
            self.tick_dt,
            (np.minimum(lo, hi), np.maximum(lo, hi)),
            self.ee_max_jerk,
        )
        start = solve_pose(self.ik_model, planar_to_point(scene.start, HOVER_HEIGHT))
        self.data.qpos[self._qadr] = start.q
        self.gripper = Gripper(model, self.data)
        self.gripper.close()
        self.data.qpos[self.gripper.qadr] = 0.0
        self.data.ctrl[self._act] = start.q
        mujoco.mj_forward(model, self.data)
        self.controller.reset(start.q)
        self._ctx = PrimitiveContext(
            self.controller,
            self.gripper,
            self.data,
            self._block_body,
            self._block_geom,
            scene.object_sides.copy(),
            self.tick_dt,
            scene.obstacles,
        )
        self._primitive: Primitive | None = None
        self.phase = Phase.REACH
        self.held = -1
        self.outcome = Outcome.RUNNING
        self.done = False
        self.steps = 0
        self.records = []
        self._radii = scene.grasp_radii
        self._view_obstacles = self._grown_obstacles()
        return self.view()

    def _grown_obstacles(self) -> dict[int, np.ndarray]:
        """The networks' obstacle encoding per held object (-1: none) (module docstring)."""
        assert self.scene is not None
        s = self.scene
        real = s.obstacle_array()

        def grown(held_side: float | None) -> np.ndarray:
            if not self.configuration_space_view:
                return real
            return configuration_space_obstacles(real, hand_footprint(held_side, IK_MIN_DISTANCE))

        return {-1: grown(None)} | {k: grown(side) for k, side in enumerate(s.object_sides)}

    def _reset_scene(self, what: str) -> Scene:
        """The scene of the running episode, or an :class:`ArmWorldError` naming ``what`` when
        :meth:`reset` has not (successfully) been called: the models do not exist yet."""
        if self.scene is None:
            raise ArmWorldError(f"call reset(scene) before {what}()")
        return self.scene

    # --- sensing ---------------------------------------------------------------------------------
    # The Cartesian quantities below (site and body poses, contacts) are MuJoCo's from the start
    # of the last physics substep: ``mj_step`` computes them before it integrates, so after a
    # tick they lag the joint state by one substep (1 ms at 500 Hz: 0.35 mm at full speed),
    # against the 50 ms decision step and the operators' 100-200 ms feedback delay.
    def joint_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Arm joint positions [rad] and velocities [rad/s], (7,) each (physics)."""
        self._reset_scene("joint_state")
        return self.data.qpos[self._qadr].copy(), self.data.qvel[self._dadr].copy()

    def ee_position(self) -> np.ndarray:
        """Gripper frame position in the base frame (3,) [m] (physics)."""
        self._reset_scene("ee_position")
        return self.data.site_xpos[self._site].copy()

    def ee_velocity(self) -> np.ndarray:
        """Gripper frame linear velocity in the base frame (3,) [m/s] (physics)."""
        self._reset_scene("ee_velocity")
        res = np.zeros(6)
        mujoco.mj_objectVelocity(
            self.model, self.data, mujoco.mjtObj.mjOBJ_SITE, self._site, res, 0
        )
        return res[3:]

    def block_positions(self) -> np.ndarray:
        """Block centres in the base frame (4, 3) [m]."""
        self._reset_scene("block_positions")
        return self.data.xpos[self._block_body].copy()

    def arm_contacts(self) -> int:
        """Penetrating contacts between the arm and the table or an obstacle (should be 0)."""
        self._reset_scene("arm_contacts")
        d = self.data
        if d.ncon == 0:
            return 0
        c = d.contact  # one struct-of-arrays view per call (indexing it per contact is slow)
        return int(np.count_nonzero(self._arm_env_pair[c.geom1, c.geom2] & (c.dist < 0.0)))

    def view(self) -> PlanarView:
        """The current planar view."""
        s = self._reset_scene("view")
        return PlanarView(
            time=np.asarray(self.steps * DT),
            position=base_to_planar(self.ee_position()[:2]),
            velocity=base_vector_to_planar(self.ee_velocity()[:2]),
            phase=np.asarray(int(self.phase)),
            held=np.asarray(self.held),
            objects=base_to_planar(self.block_positions()[:, :2]),
            object_sides=s.object_sides.copy(),
            place=s.place.copy(),
            place_radius=np.asarray(s.place_radius),
            obstacles=s.obstacle_array(),
            start=s.start.copy(),
        )

    def assistance_view(self, view: PlanarView) -> PlanarView:
        """``view`` (this world's current view) with the obstacles the assistance networks
        read: grown by the gripper's footprint for the current phase (module docstring)."""
        self._reset_scene("assistance_view")
        held = self.held if self.phase in (Phase.CARRY, Phase.PLACE) else -1
        return replace(view, obstacles=self._view_obstacles[held].copy())

    # --- one control tick ----------------------------------------------------------------------
    def tick(self) -> TickReport:
        """One control tick: ruckig + mink, joint targets, ``substeps`` physics steps."""
        self._reset_scene("tick")
        c = self.controller
        c.set_finger_opening(self.data.qpos[self.gripper.qadr[0]])
        if self.phase == Phase.CARRY:
            self._sync_held_proxy()
        qd_prev = c.qd_cmd
        d = self.data
        arm = self._dadr
        mujoco.mj_fullM(self.model, d, self._mass)
        bias = d.qfrc_bias[arm] - d.qfrc_passive[arm]
        c.set_dynamics(self._mass[arm][:, arm], bias)  # the step's feed-forward within the effort
        report = c.tick()
        # Inverse-dynamics feed-forward: tau = M(q) qdd_cmd + bias - passive (Coriolis and
        # gravity, less gravcomp and joint damping), passed through the position actuator as an
        # offset of its target; the actuator's force is still clipped to the URDF effort.
        # The PD reference is the command at the middle of the tick, the time average of the
        # held target: position q_cmd - qd_cmd dt / 2 (q_cmd is where the tick ends), velocity
        # (qd_prev + qd_cmd) / 2 (the feed-forward's constant acceleration). Referenced to the
        # tick's end instead, the PD pushed on top of the feed-forward and the joints ran ~0.7
        # tick ahead of their command, past the velocity limits at the IK's 0.97 of them.
        self._qacc[arm] = (c.qd_cmd - qd_prev) * self.control_rate
        mujoco.mj_mulM(self.model, d, self._tau, self._qacc)
        tau = self._tau[arm] + bias
        q_ref = c.q_cmd - (0.5 * self.tick_dt) * c.qd_cmd
        d.ctrl[self._act] = q_ref + FEEDFORWARD * (0.5 * (c.qd_cmd + qd_prev)) + tau * INV_KP
        for _ in range(self.substeps):
            mujoco.mj_step(self.model, self.data)
        if self.record:
            self._record(report)
        return report

    def _divergence(self) -> str:
        """Why the physics diverged since the last check ("" if it did not).

        MuJoCo does not leave a blown-up state in ``data``: on a bad position, velocity or
        acceleration it warns (``data.warning``) and resets the state to the model's ``qpos0``
        inside ``mj_step``, so the joint positions are finite again afterwards. A new count of
        one of these warnings is therefore the divergence; non-finite positions are checked too.
        """
        counts = [int(self.data.warning[w].number) for w in _DIVERGENCE_WARNINGS]
        new = [
            w.name.removeprefix("mjWARN_")
            for w, n, seen in zip(_DIVERGENCE_WARNINGS, counts, self._warnings_seen, strict=True)
            if n > seen
        ]
        self._warnings_seen = counts
        if new:
            return f"MuJoCo warning {', '.join(new)}: the state was reset"
        if not np.all(np.isfinite(self.data.qpos)):
            return "non-finite joint positions"
        return ""

    def _sync_held_proxy(self) -> None:
        """Give the IK's held-block proxy the physical block's pose in the gripper frame."""
        d = self.data
        R = d.site_xmat[self._site].reshape(3, 3)
        body = self._block_body[self.held]
        rel = R.T @ (d.xpos[body] - d.site_xpos[self._site])
        mujoco.mju_mat2Quat(self._rel_quat, (R.T @ d.xmat[body].reshape(3, 3)).ravel())
        self.controller.set_held_pose(rel, self._rel_quat)

    def _record(self, report: TickReport) -> None:
        d = self.data
        moving = self._primitive is None and self.phase in (Phase.REACH, Phase.CARRY)
        self.records.append(
            np.concatenate(
                [
                    [
                        float(moving),
                        float(self.phase),
                        float(report.ik_failed),
                        float(self.arm_contacts()),
                    ],
                    d.site_xpos[self._site],
                    self.controller.target,
                    d.qpos[self._qadr],
                    d.qvel[self._dadr],
                    self.controller.qd_cmd,
                ]
            )
        )

    # --- decision step ---------------------------------------------------------------------------
    def step(self, a_s: np.ndarray, grasp: bool) -> StepResult:
        """Apply the planar command ``a_s`` (2,) [m/s] and the grasp flag for ``dt``.

        Raises:
            sa_arm.errors.InvalidCommandError: ``a_s`` is not a finite (2,) vector.
            ArmWorldError: :meth:`reset` was not called.
        """
        self._reset_scene("step")
        a = check_finite_vector(a_s, "a_s", (2,))
        grasp = check_grasp(grasp)
        info: dict[str, Any] = {
            "clipped": False,
            "ik_failed": False,
            "no_solution": False,
            "edge_stop": False,
            "speed_limited": False,
            "grasp_failed": False,
            "primitive_time": 0.0,
            "target_error_max": 0.0,
            "arm_contacts": 0,
        }
        if self.done:
            return self._result(info)
        speed = float(np.hypot(a[0], a[1]))
        if speed > MAX_SPEED:
            a = a * (MAX_SPEED / speed)
            info["clipped"] = True
        if grasp:
            self._apply_grasp(info)
        if not self.done:
            v = np.append(planar_vector_to_base(a), 0.0)
            if self._primitive is None:
                self.controller.set_velocity(v)
            for _ in range(self.ticks_per_step):
                if self._primitive is not None:
                    info["primitive_time"] += self.tick_dt
                    self._advance_primitive(info)
                    if self.done:
                        break
                report = self.tick()
                info["ik_failed"] |= report.ik_failed
                info["no_solution"] |= report.no_solution
                info["edge_stop"] |= report.edge_stop
                info["speed_limited"] |= report.speed_limited
                info["target_error_max"] = max(info["target_error_max"], report.target_error)
            info["arm_contacts"] = self.arm_contacts()
            self.steps += 1
            diverged = self._divergence()
            if diverged:
                info["fault"] = f"physics diverged ({diverged})"
                self._finish(Outcome.FAULT)
            self._check_drop()
            if not self.done and self.steps >= self.max_steps:
                self._finish(Outcome.TIMEOUT)
        return self._result(info)

    def _result(self, info: dict[str, Any]) -> StepResult:
        info["q"], info["qdot"] = self.joint_state()
        info["ee_position"] = self.ee_position()
        info["ee_target"] = self.controller.target.copy()
        return StepResult(self.view(), self.done, self.outcome, info)

    def _apply_grasp(self, info: dict[str, Any]) -> None:
        assert self.scene is not None
        position = base_to_planar(self.ee_position()[:2])
        if self.phase == Phase.REACH:
            objects = base_to_planar(self.block_positions()[:, :2])
            k = int(grasp_candidate(position, objects, self._radii))
            if k < 0:
                return
            self.held = k
            if k != self.scene.target:
                self._finish(Outcome.WRONG_OBJECT)
                return
            self.phase = Phase.GRASP
            self._start(primitives.grasp(self._ctx, k))
        elif self.phase == Phase.CARRY:
            if in_place_zone(position, self.scene.place, self.scene.place_radius):
                self.phase = Phase.PLACE
                self._start(primitives.place(self._ctx, self.held))
            else:
                self._finish(Outcome.DROPPED)

    def _start(self, primitive: Primitive) -> None:
        self._ctx.result = {}
        self._primitive = primitive

    def _advance_primitive(self, info: dict[str, Any]) -> None:
        assert self._primitive is not None
        try:
            next(self._primitive)
            return
        except StopIteration:
            self._primitive = None
        result = self._ctx.result
        info["primitive_result"] = dict(result)
        self.controller.set_velocity(np.zeros(3))
        if self.phase == Phase.GRASP:
            if result.get("grasped"):
                self.phase = Phase.CARRY
                self.controller.set_held(True)
            else:
                info["grasp_failed"] = True
                self.phase = Phase.REACH
                self.held = -1
        elif self.phase == Phase.PLACE:
            k = self.held
            self.controller.set_held(False)
            self.held = -1
            self._finish(Outcome.SUCCESS if self._placed(k) else Outcome.DROPPED)

    def _placed(self, k: int) -> bool:
        """Block ``k`` was set down where the press put it (after the place primitive).

        Where is the planar world's rule (the press inside the place radius, checked before the
        primitive starts), so both worlds score the same task. This checks that the physics
        did it: the block rests on the table (bottom within :data:`DROP_HEIGHT`, not on another
        block or an obstacle) under the gripper (centre within half its side of the gripper
        axis in the plane, as in the carry).
        """
        centre = self.block_positions()[k]
        on_table = centre[2] - BLOCK_HEIGHT / 2 - TABLE_TOP_Z < DROP_HEIGHT
        return bool(on_table and self._under_gripper(k, centre))

    def _under_gripper(self, k: int, centre: np.ndarray) -> bool:
        """Block ``k``'s centre (base frame) lies within half its side of the gripper axis."""
        assert self.scene is not None
        off_axis = np.hypot(*(centre[:2] - self.ee_position()[:2]))
        return bool(off_axis <= self.scene.object_sides[k] / 2)

    def _check_drop(self) -> None:
        """DROPPED when the held block left the gripper during the carry: it is down on the
        table (bottom within :data:`DROP_HEIGHT`), or its centre is outside the paddles (more
        than half its side from the gripper axis in the plane, e.g. caught on an obstacle)."""
        if self.phase != Phase.CARRY or self.held < 0:
            return
        centre = self.block_positions()[self.held]
        bottom = centre[2] - BLOCK_HEIGHT / 2
        if bottom - TABLE_TOP_Z < DROP_HEIGHT or not self._under_gripper(self.held, centre):
            self._finish(Outcome.DROPPED)

    def _finish(self, outcome: Outcome) -> None:
        self.outcome = outcome
        self.phase = Phase.DONE
        self.done = True
        self._primitive = None
