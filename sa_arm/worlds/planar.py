"""The paper's 2-D pick-and-place world: a free-flying point gripper in the plane.

Dynamics, per decision step of ``DT`` [s] (one numpy call steps N episodes):

1. The command ``a_s`` is clipped to the speed limit ``MAX_SPEED`` [m/s].
2. First-order response: ``dv = (v_cmd - v) (1 - exp(-DT / VELOCITY_TIME_CONSTANT))``, with
   ``|dv| <= MAX_ACCEL * DT`` (acceleration limit). ``v' = v + dv`` lies between ``v`` and
   ``v_cmd``, so the speed limit always holds.
3. During the grasp and place phases, and once done, the command is zero (the gripper comes to
   rest within the same limits while closing or opening).
4. The gripper moves by ``v' DT``. The segment is swept against every obstacle exactly
   (:func:`sa_arm.geometry.time_of_impact`): at contact it stops ``CONTACT_SKIN`` short of the
   surface and its velocity is zeroed (an impulsive stop, the one exception to the acceleration
   limit). No speed can tunnel through an obstacle. The workspace edge stops the normal
   velocity component.

The task rules are those of :mod:`sa_arm.worlds.task`; the grasp flag acts on the position at the
start of the step (the one the operator saw when pressing).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from sa_arm.constants import (
    CONTACT_SKIN,
    DT,
    GRASP_DURATION,
    MAX_ACCEL,
    MAX_SPEED,
    MAX_STEPS,
    VELOCITY_TIME_CONSTANT,
    WORKSPACE_SIZE,
)
from sa_arm.errors import InvalidCommandError, check_finite_vector
from sa_arm.geometry import scene_sdf, toi_box, toi_disc
from sa_arm.scene import Scene
from sa_arm.worlds.base import (
    Outcome,
    Phase,
    PlanarView,
    StepResult,
    check_grasp,
    check_max_steps,
    check_scene,
)
from sa_arm.worlds.task import grasp_candidate, in_place_zone

GRASP_STEPS = round(GRASP_DURATION / DT)
"""Steps of the grasp and place phases."""
RESPONSE_GAIN = 1.0 - float(np.exp(-DT / VELOCITY_TIME_CONSTANT))
"""Fraction of the velocity error closed per step by the first-order response."""
_WS = np.array(WORKSPACE_SIZE)
_REACH, _GRASP, _CARRY, _PLACE, _DONE = (int(p) for p in Phase)


class PlanarWorldBatch:
    """N independent planar episodes stepped together.

    Args:
        scenes: One scene per episode.
        max_steps: Time limit [steps] (default ``MAX_STEPS``).

    Attributes:
        held_by_primitive: (N,) bool, the rows whose gripper a grasp or place held during the
            last step, the press step included (``GRASP_STEPS`` steps per grasp or place).
    """

    dt: float = DT

    def __init__(self, scenes: Sequence[Scene], max_steps: int = MAX_STEPS) -> None:
        if len(scenes) == 0:
            raise ValueError("scenes: need at least one scene")
        self.scenes = [check_scene(s) for s in scenes]
        self.n = len(scenes)
        self.max_steps = check_max_steps(max_steps)
        self._object_sides = np.stack([s.object_sides for s in scenes])
        self._radii = self._object_sides / 2.0
        self._place = np.stack([s.place for s in scenes])
        self._place_radius = np.array([s.place_radius for s in scenes])
        self._obstacles = np.stack([s.obstacle_array() for s in scenes])
        self._start = np.stack([s.start for s in scenes])
        self.target = np.array([s.target for s in scenes])
        # The scene's fixed arrays go into every view as they are: read-only, so an operator
        # (or any reader of the view) cannot change what the world and the networks see.
        for fixed in (self._object_sides, self._place, self._place_radius, self._obstacles):
            fixed.flags.writeable = False
        self._start.flags.writeable = False
        self._has_obstacles = bool(self._obstacles[..., 0].any())
        # Broad phase: a bounding circle per obstacle slot (radius -inf for empty slots).
        self._cx = self._obstacles[..., 2].copy()
        self._cy = self._obstacles[..., 3].copy()
        self._sx = self._obstacles[..., 4].copy()
        self._sy = self._obstacles[..., 5].copy()
        self._is_box = self._obstacles[..., 1] > 0.5
        bound = np.where(
            self._obstacles[..., 1] > 0.5,
            np.hypot(self._obstacles[..., 4], self._obstacles[..., 5]),
            self._obstacles[..., 4],
        )
        self._obs_bound = np.where(self._obstacles[..., 0] > 0.5, bound, -np.inf)
        self._obs_bound_t = np.ascontiguousarray(self._obs_bound.T)  # (K, N)
        self._cx_t = np.ascontiguousarray(self._cx.T)
        self._cy_t = np.ascontiguousarray(self._cy.T)
        self.reset()

    # --- state ----------------------------------------------------------------------------
    def reset(self) -> PlanarView:
        """Put every episode back at its start; returns the first view."""
        n = self.n
        self.position = self._start.copy()
        self.velocity = np.zeros((n, 2))
        self.phase = np.full(n, _REACH, dtype=np.int64)
        self.held = np.full(n, -1, dtype=np.int64)
        self.objects = np.stack([s.objects for s in self.scenes]).astype(float)
        self.steps = np.zeros(n, dtype=np.int64)
        self.timer = np.zeros(n, dtype=np.int64)
        self.outcome = np.full(n, int(Outcome.RUNNING), dtype=np.int64)
        self.contact = np.zeros(n, dtype=bool)
        self.held_by_primitive = np.zeros(n, dtype=bool)
        self.done = np.zeros(n, dtype=bool)
        return self.view()

    def view(self) -> PlanarView:
        """The current batched view: the state's arrays are copies, the scene's fixed arrays
        (``object_sides``, ``place``, ``place_radius``, ``obstacles``, ``start``) read-only."""
        return PlanarView(
            time=self.steps * DT,
            position=self.position.copy(),
            velocity=self.velocity.copy(),
            phase=self.phase.copy(),
            held=self.held.copy(),
            objects=self.objects.copy(),
            object_sides=self._object_sides,
            place=self._place,
            place_radius=self._place_radius,
            obstacles=self._obstacles,
            start=self._start,
        )

    # --- step -------------------------------------------------------------------------------
    def step(self, a_s: np.ndarray, grasp: np.ndarray) -> tuple[PlanarView, np.ndarray, np.ndarray]:
        """Advance every running episode by ``DT``.

        Args:
            a_s: Shared-control velocity commands (N, 2) [m/s].
            grasp: Grasp-button presses (N,) [bool].

        Returns:
            ``(view, done, outcome)``; ``done`` and ``outcome`` are (N,) arrays.

        Raises:
            InvalidCommandError: wrong shape, or NaN/inf in a running episode's command. The
                batch is left unchanged.
        """
        a_s = np.asarray(a_s, dtype=float)
        grasp = np.asarray(grasp, dtype=bool)
        if a_s.shape != (self.n, 2):
            raise InvalidCommandError(f"a_s: expected shape ({self.n}, 2), got {a_s.shape}")
        if grasp.shape != (self.n,):
            raise InvalidCommandError(f"grasp: expected shape ({self.n},), got {grasp.shape}")
        if not np.isfinite(a_s).all():
            bad = ~np.isfinite(a_s).all(axis=1) & ~self.done
            if bad.any():
                rows = np.flatnonzero(bad)[:5].tolist()
                raise InvalidCommandError(f"a_s: NaN or inf in the command of episodes {rows}")
        self._step(a_s, grasp)
        return self.view(), self.done.copy(), self.outcome.copy()

    def _step(self, a_s: np.ndarray, grasp: np.ndarray) -> None:
        running = ~self.done
        # Task rules on the position the operator saw. A grasp or place that starts on this
        # step holds the gripper from this step on: the command reads the phase after the
        # rules, of each row alone (it once read an array the rules of other rows could
        # replace, so a place press ended the motion or not depending on the other episodes
        # of the batch).
        self._apply_grasp(grasp & running)
        phase = self.phase
        # The steps a grasp or place holds the gripper, the press step included: GRASP_STEPS
        # each (the view of the press step still shows the phase before it).
        self.held_by_primitive = running & ((phase == _GRASP) | (phase == _PLACE))
        # Command: speed-limited; zero while closing/opening or done. Computed on x and y
        # columns (the same values as on (N, 2) rows, without broadcasting over an axis of 2).
        moving = (phase == _REACH) | (phase == _CARRY)
        ax, ay = a_s[:, 0], a_s[:, 1]
        speed = np.sqrt(ax**2 + ay**2)
        scale = np.where(speed > MAX_SPEED, MAX_SPEED / np.maximum(speed, 1e-12), 1.0)
        scale *= moving
        vx0, vy0 = self.velocity[:, 0], self.velocity[:, 1]
        dvx = (ax * scale - vx0) * RESPONSE_GAIN
        dvy = (ay * scale - vy0) * RESPONSE_GAIN
        dv_norm = np.sqrt(dvx**2 + dvy**2)
        limit = MAX_ACCEL * DT
        gain = np.where(dv_norm > limit, limit / np.maximum(dv_norm, 1e-12), 1.0)
        vel = np.empty((self.n, 2))
        for v0, dv, out in ((vx0, dvx, vel[:, 0]), (vy0, dvy, vel[:, 1])):
            dv *= gain
            dv += v0
            np.multiply(dv, running, out=out)
        delta = vel * DT
        pos = self.position
        new = pos + delta
        contact = np.zeros(self.n, dtype=bool)
        if self._has_obstacles:
            hit = self._sweep(pos, delta)
            if hit is not None:
                rows, t = hit
                contact[rows] = True
                d = delta[rows]
                length = np.sqrt(d[:, 0] ** 2 + d[:, 1] ** 2)
                frac = np.maximum(t - CONTACT_SKIN / np.maximum(length, 1e-12), 0.0)
                stopped = pos[rows] + d * frac[:, None]
                # Never end inside (round-off): stay where it was.
                inside = scene_sdf(stopped, self._obstacles[rows]) <= 0.0
                new[rows] = np.where(inside[:, None], pos[rows], stopped)
                vel[rows] = 0.0
        clipped = np.empty((self.n, 2))
        for a in range(2):
            np.clip(new[:, a], 0.0, _WS[a], out=clipped[:, a])
            vel[clipped[:, a] != new[:, a], a] = 0.0
        self.position = clipped
        self.velocity = vel
        self.contact = contact
        holding = self.held >= 0
        if holding.any():
            rows = np.flatnonzero(holding)
            self.objects[rows, self.held[rows]] = self.position[rows]
        self._advance_phases(running)

    def _sweep(self, pos: np.ndarray, delta: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """Rows whose step segment touches an obstacle, and the contact fraction of each."""
        px = pos[:, 0]
        py = pos[:, 1]
        # Broad phase on (K, N) slot planes; pairs in (row, slot) order.
        reach = np.abs(delta[:, 0]) + np.abs(delta[:, 1]) + self._obs_bound_t
        near = (self._cx_t - px) ** 2 + (self._cy_t - py) ** 2 <= reach * np.abs(reach)
        rows, slots = np.nonzero(near.T)
        if rows.size == 0:
            return None
        args = (
            px[rows],
            py[rows],
            delta[rows, 0],
            delta[rows, 1],
            self._cx[rows, slots],
            self._cy[rows, slots],
        )
        sx = self._sx[rows, slots]
        t = np.where(
            self._is_box[rows, slots],
            toi_box(*args, sx, self._sy[rows, slots]),
            toi_disc(*args, sx),
        )
        touched = t <= 1.0
        if not touched.any():
            return None
        rows, t = rows[touched], t[touched]
        tmin = np.full(self.n, np.inf)
        np.minimum.at(tmin, rows, t)
        rows = np.flatnonzero(tmin <= 1.0)
        return rows, tmin[rows]

    def _apply_grasp(self, press: np.ndarray) -> None:
        """Task rules of a grasp press, evaluated only on the rows that pressed."""
        rows = np.flatnonzero(press)
        if rows.size == 0:
            return
        phase = self.phase[rows]
        reach = rows[phase == _REACH]
        if reach.size:
            k = grasp_candidate(self.position[reach], self.objects[reach], self._radii[reach])
            got = reach[k >= 0]
            k = k[k >= 0]
            self.held[got] = k
            self.phase[got] = _GRASP
            self.timer[got] = GRASP_STEPS
            wrong = np.zeros(self.n, dtype=bool)
            wrong[got[k != self.target[got]]] = True
            self._finish(wrong, Outcome.WRONG_OBJECT)
        carry = rows[phase == _CARRY]
        if carry.size:
            inside = in_place_zone(
                self.position[carry], self._place[carry], self._place_radius[carry]
            )
            self.phase[carry[inside]] = _PLACE
            self.timer[carry[inside]] = GRASP_STEPS
            dropped = np.zeros(self.n, dtype=bool)
            dropped[carry[~inside]] = True
            self._finish(dropped, Outcome.DROPPED)

    def _advance_phases(self, running: np.ndarray) -> None:
        self.steps = self.steps + running
        timed = running & ((self.phase == _GRASP) | (self.phase == _PLACE))
        if timed.any():
            self.timer = np.where(timed, self.timer - 1, self.timer)
            ended = timed & (self.timer <= 0)
            if ended.any():
                self.phase = np.where(ended & (self.phase == _GRASP), _CARRY, self.phase)
                placed = ended & (self.phase == _PLACE)
                if placed.any():
                    rows = np.flatnonzero(placed)
                    self.held[rows] = -1
                    self._finish(placed, Outcome.SUCCESS)
        if self.steps.max() >= self.max_steps:
            self._finish(~self.done & (self.steps >= self.max_steps), Outcome.TIMEOUT)

    def _finish(self, rows: np.ndarray, outcome: Outcome) -> None:
        rows = rows & ~self.done
        if not rows.any():
            # Nothing ends. (The phase array is still replaced, as when rows end: a caller
            # holding the old one must not see later in-place phase changes.)
            self.phase = self.phase.copy()
            return
        self.outcome = np.where(rows, int(outcome), self.outcome)
        self.phase = np.where(rows, _DONE, self.phase)
        self.done = self.done | rows


class PlanarWorld:
    """One planar episode: the :class:`~sa_arm.worlds.base.World` interface over a batch of 1."""

    dt: float = DT

    def __init__(self, max_steps: int = MAX_STEPS) -> None:
        self.max_steps = check_max_steps(max_steps)
        self._batch: PlanarWorldBatch | None = None

    def reset(self, scene: Scene) -> PlanarView:
        self._batch = PlanarWorldBatch([scene], self.max_steps)
        return self._batch.view().row(0)

    def step(self, a_s: np.ndarray, grasp: bool) -> StepResult:
        if self._batch is None:
            raise RuntimeError("call reset(scene) before step()")
        a = check_finite_vector(a_s, "a_s", (2,))
        view, done, outcome = self._batch.step(a[None, :], np.array([check_grasp(grasp)]))
        return StepResult(
            view=view.row(0),
            done=bool(done[0]),
            outcome=Outcome(int(outcome[0])),
            info={"contact": bool(self._batch.contact[0])},
        )
