"""The simulated participant: a goal-directed person model grounded in human motor control.

The person steers the gripper by rate control (hand velocity -> gripper velocity) toward their
hidden target, presses grasp over it, then carries it to the place location and presses again.
The model (parameters in :mod:`sa_arm.operators.params`):

- **Aimed submovements** (Meyer et al. 1988). Each movement is planned from where the person
  sees the gripper, extrapolated over their feedback delay by an internal forward model. It
  follows a private path (:mod:`sa_arm.operators.paths`: curved, around obstacles) with the
  minimum-jerk timing ``s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5`` (bell-shaped speed profile;
  Flash & Hogan 1985). Its duration is ``duration_ref (L / 0.1 m)^duration_exponent`` [s], longer
  if the planned peak speed would exceed ``peak_speed`` (the planned one: corrective steering,
  endpoint noise and the next submovement's onset add to it: in direct control on the
  evaluation scenes commands exceed it on 10-16 % of the steps, by up to 1.42 x; the command
  itself is capped at ``MAX_SPEED``), and longer still where the goal is small: the
  person slows down until the expected endpoint SD is at most ``caution`` x the tolerance
  (the speed-accuracy trade-off of the optimized-submovement model, Meyer et al. 1988).
- **Signal-dependent noise** (Harris & Wolpert 1998): the planned endpoint misses the goal by a
  Gaussian error with SD ``noise_gain x L / D`` along the movement (and half that across), so
  fast movements are imprecise and precise positioning takes corrective submovements. This
  iterative correction is what makes movement time follow Fitts' law; the law itself is not in
  the model, and `sa-arm fitts` checks it.
- After each submovement the person pauses (``dwell``), looks: if the gripper appears within
  ``accuracy`` x the grasp radius (or place radius), they press grasp; otherwise they make a
  corrective submovement.
- **Feedback delay**: the person sees the gripper ``feedback_delay`` late.
- **Corrective steering**: during a submovement, the command adds ``feedback_gain`` x (intended
  position - seen position), both at the delayed time. A gripper that drifts off the intended
  path (because the assistance bends the command, or the gripper is stopped at an obstacle) is
  steered back: this is the person "fighting the controller".
- **Heading noise**: the command direction carries a slowly varying error
  (Ornstein-Uhlenbeck, SD ``heading_noise``, correlation time 0.3 s).
- **Reaction time** before the first movement. Optional behaviours: one **hesitation** pause
  during the reach, and a **first move toward another object** (a decoy) that the person
  abandons part-way.

All randomness of row ``i`` comes from ``seeds[i]`` at :meth:`SimulatedParticipants.reset`, drawn
up front, so an episode is bit-identical whatever batch it runs in.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from sa_arm.constants import DT, MAX_SPEED, MAX_STEPS, N_OBJECTS
from sa_arm.geometry import scene_sdf, sdf_gradient
from sa_arm.operators.base import OperatorCommand
from sa_arm.operators.params import (
    DURATION_BOUNDS,
    HEADING_CORRELATION_TIME,
    MIN_JERK_PEAK,
    PERPENDICULAR_NOISE_RATIO,
    REFERENCE_AMPLITUDE,
    ParticipantParams,
)
from sa_arm.operators.paths import (
    bezier_length,
    bezier_planes,
    bezier_tangent_planes,
    plan_control_point,
    plan_via_point,
)
from sa_arm.scene import Scene
from sa_arm.worlds.base import Phase, PlanarView

VIA_TOLERANCE = 0.05
"""Tolerance of a via-point or back-off submovement [m] (no precision needed)."""
VIA_BLEND = 0.8
"""Fraction of a via-point (or back-off) submovement after which the next one is planned."""
MAX_SUBMOVEMENTS = 96
"""Pre-drawn endpoint-noise samples per episode (later submovements reuse them cyclically)."""
_REACH, _GRASP, _CARRY, _PLACE, _DONE = (int(p) for p in Phase)
_WAIT, _MOVE = 0, 1
_OU_DECAY = float(np.exp(-DT / HEADING_CORRELATION_TIME))
_OU_INNOVATION = float(np.sqrt(1.0 - _OU_DECAY**2))


def _steps(seconds: np.ndarray) -> np.ndarray:
    return np.maximum(np.round(seconds / DT), 0).astype(np.int64)


class SimulatedParticipants:
    """A batch of simulated participants, one row per episode (an :class:`OperatorBatch`).

    Args:
        params: One :class:`ParticipantParams` per row.
        max_steps: Episode length the noise is drawn for [steps]; a longer episode (a world
            with a larger ``max_steps``) reuses the heading innovations cyclically.
    """

    def __init__(self, params: Sequence[ParticipantParams], max_steps: int = MAX_STEPS) -> None:
        self.params = list(params)
        self.n = len(self.params)
        self.max_steps = max_steps
        p = {
            k: np.array([getattr(q, k) for q in self.params], dtype=float)
            for k in ParticipantParams.__dataclass_fields__
            if k != "name"
        }
        self._p = p
        self.delay = np.maximum(_steps(p["feedback_delay"]), 1)
        self.history = int(self.delay.max()) + 2
        self.dwell = np.maximum(_steps(p["dwell"]), 1)
        self.hesitation_steps = _steps(p["hesitation_duration"])
        self.peak = p["peak_speed"] * MAX_SPEED
        # Flat index into the (history, N) ring buffer of the sample row i sees at t % history.
        h = np.arange(self.history)[:, None]
        self._seen_index = ((h - self.delay) % self.history) * self.n + np.arange(self.n)

    def describe(self, i: int) -> dict[str, Any]:
        return {"model": "SimulatedParticipant", **self.params[i].to_dict()}

    # --- episode start ----------------------------------------------------------------------
    def reset(self, scenes: Sequence[Scene], seeds: Sequence[int]) -> None:
        if len(scenes) != self.n or len(seeds) != self.n:
            raise ValueError(f"expected {self.n} scenes and seeds, got {len(scenes)}, {len(seeds)}")
        n, p = self.n, self._p
        T = self.max_steps + 1
        self.endpoint_noise = np.empty((n, MAX_SUBMOVEMENTS, 2))
        self.heading_innov = np.empty((n, T))
        self.curv_noise = np.empty((n, MAX_SUBMOVEMENTS))
        u = np.empty((n, 4))
        decoy_pick = np.empty(n, dtype=np.int64)
        for i, seed in enumerate(seeds):
            rng = np.random.default_rng([int(seed), 0x0BE7A7])
            self.endpoint_noise[i] = rng.standard_normal((MAX_SUBMOVEMENTS, 2))
            self.heading_innov[i] = rng.standard_normal(T)
            self.curv_noise[i] = rng.standard_normal(MAX_SUBMOVEMENTS)
            u[i] = rng.random(4)
            decoy_pick[i] = rng.integers(N_OBJECTS - 1)
        self.target = np.array([s.target for s in scenes])
        self._obstacles_present = any(s.obstacles for s in scenes)
        self._innovation = np.ascontiguousarray(self.heading_innov.T)  # (T, N): one row a step
        self.left_first = u[:, 0] < p["left_bias"]
        self.hesitate = u[:, 1] < p["hesitation_probability"]
        self.hesitate_at = 1 + (u[:, 2] * 2).astype(np.int64)  # after submovement 1 or 2
        self.decoy = u[:, 3] < p["decoy_probability"]
        self.decoy_object = np.where(decoy_pick >= self.target, decoy_pick + 1, decoy_pick)
        start = np.stack([s.start for s in scenes])
        # What the person has seen: position x, y and velocity x, y planes, (4, history, N).
        self.hist = np.zeros((4, self.history, n))
        self.hist[0:2] = start.T[:, None, :]
        self.t = 0
        self.mode = np.full(n, _WAIT)
        self.wait_until = _steps(p["reaction_time"])
        self.t0 = np.zeros(n, dtype=np.int64)
        self.duration = np.ones(n)
        self.abort_tau = np.ones(n)
        # The current submovement's path, as (2, N) x/y planes.
        self.p0 = start.T.copy()
        self.c = start.T.copy()
        self.p2 = start.T.copy()
        self.n_sub = np.zeros(n, dtype=np.int64)
        self.presses = np.zeros(n, dtype=np.int64)
        self.heading = np.zeros(n)
        self.last_phase = np.full(n, _REACH)
        self.rows = np.arange(n)

    # --- one step ---------------------------------------------------------------------------
    def act(self, view: PlanarView) -> tuple[np.ndarray, np.ndarray]:
        t = self.t
        h = self.history
        slot = t % h
        self.hist[0:2, slot] = view.position.T
        self.hist[2:4, slot] = view.velocity.T
        seen = np.take(self.hist.reshape(4, -1), self._seen_index[slot], axis=1)  # (4, N)
        phase = view.phase
        active = (phase == _REACH) | (phase == _CARRY)
        # Phase changes the person sees (grasp closed, object placed): plan anew after a dwell.
        changed = phase != self.last_phase
        if changed.any():
            self.mode = np.where(changed, _WAIT, self.mode)
            self.wait_until = np.where(changed, t + self.dwell, self.wait_until)
            self.presses = np.where(changed, 0, self.presses)
            self.last_phase = phase.copy()
        # End of a submovement (or the abandoned decoy movement).
        tau = (t - self.t0) * DT / self.duration
        ending = (self.mode == _MOVE) & (tau >= self.abort_tau)
        if ending.any():
            aborted = ending & (self.abort_tau < 1.0)
            pause = np.where(aborted, 0, self.dwell)
            hes = ending & self.hesitate & (phase == _REACH) & (self.n_sub == self.hesitate_at)
            pause = pause + np.where(hes, self.hesitation_steps, 0)
            self.hesitate &= ~hes
            self.mode = np.where(ending, _WAIT, self.mode)
            self.wait_until = np.where(ending, t + pause, self.wait_until)
            self.abort_tau = np.where(ending, 1.0, self.abort_tau)
        grasp = np.zeros(self.n, dtype=bool)
        deciding = active & (self.mode == _WAIT) & (t >= self.wait_until)
        if deciding.any():
            grasp = self._decide(np.flatnonzero(deciding), view, seen)
        # Command, on x/y planes.
        moving = active & (self.mode == _MOVE)
        if moving.any():
            vx, vy = self._submovement_velocity(t, seen[0:2]) * moving
        else:
            vx = vy = np.zeros(self.n)
        innovation = self._innovation[t % self._innovation.shape[0]]  # cyclic past max_steps
        self.heading = _OU_DECAY * self.heading + _OU_INNOVATION * innovation
        angle = self.heading * self._p["heading_noise"]
        cos, sin = np.cos(angle), np.sin(angle)
        rx = cos * vx - sin * vy
        ry = sin * vx + cos * vy
        speed = np.sqrt(rx**2 + ry**2)
        scale = np.minimum(1.0, MAX_SPEED / np.maximum(speed, 1e-12))
        vel = np.empty((self.n, 2))
        np.multiply(rx, scale, out=vel[:, 0])
        np.multiply(ry, scale, out=vel[:, 1])
        self.t = t + 1
        return vel, grasp

    def _goal(
        self, rows: np.ndarray, view: PlanarView
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Goal position, tolerance [m] and whether it is a decoy, for ``rows``."""
        carry = view.phase[rows] == _CARRY
        decoy = ~carry & self.decoy[rows] & (self.n_sub[rows] == 0)
        obj = np.where(decoy, self.decoy_object[rows], self.target[rows])
        obj_pos = view.objects[rows, obj]
        obj_tol = view.object_sides[rows, obj] / 2.0
        goal = np.where(carry[:, None], view.place[rows], obj_pos)
        tol = np.where(carry, view.place_radius[rows], obj_tol) * self._p["accuracy"][rows]
        return goal, tol, decoy

    def _decide(self, rows: np.ndarray, view: PlanarView, seen: np.ndarray) -> np.ndarray:
        """Press grasp where the gripper looks on the goal, else plan the next submovement.

        ``seen`` holds the seen position and velocity planes (4, N) [m, m/s].
        """
        grasp = np.zeros(self.n, dtype=bool)
        goal, tol, decoy = self._goal(rows, view)
        seen = seen[:, rows].T  # (R, 4)
        here = seen[:, 0:2]
        err = np.linalg.norm(goal - here, axis=-1)
        press = (err <= tol) & ~decoy & (self.presses[rows] < 2)
        pr = rows[press]
        grasp[pr] = True
        self.presses[pr] += 1
        self.wait_until[pr] = self.t + self.delay[pr] + 1  # look whether it worked
        keep = ~press
        plan = rows[keep]
        if plan.size:
            seen = seen[keep]
            self._plan(plan, goal[keep], tol[keep], decoy[keep], seen[:, 0:2], seen[:, 2:4], view)
        return grasp

    def _plan(
        self,
        rows: np.ndarray,
        goal: np.ndarray,
        tol: np.ndarray,
        decoy: np.ndarray,
        seen_pos: np.ndarray,
        seen_vel: np.ndarray,
        view: PlanarView,
    ) -> None:
        p = self._p
        start = seen_pos + seen_vel * (self.delay[rows] * DT)[:, None]  # forward model
        k = self.n_sub[rows] % MAX_SUBMOVEMENTS
        curv = self.curv_noise[rows, k] * p["path_curvature"][rows]
        obstacles = view.obstacles[rows]
        margin = p["path_margin"][rows]
        intermediate = decoy.copy()
        if self._obstacles_present:
            # Stuck against an obstacle: first back off along the surface normal.
            stuck = scene_sdf(seen_pos, obstacles) < 0.3 * margin
            if stuck.any():
                away = sdf_gradient(seen_pos[stuck], obstacles[stuck])
                start[stuck] = seen_pos[stuck]
                goal = goal.copy()
                goal[stuck] = start[stuck] + away * margin[stuck, None]
                intermediate |= stuck
        c, failed = plan_control_point(start, goal, obstacles, margin, curv, self.left_first[rows])
        if failed.size:
            # No single curve clears: head for a via point beside an obstacle first.
            goal = goal.copy()
            goal[failed] = plan_via_point(
                start[failed], goal[failed], obstacles[failed], margin[failed]
            )
            c[failed] = 0.5 * (start[failed] + goal[failed])
            intermediate[failed] = True
        length = bezier_length(start, c, goal)
        duration = (
            p["duration_ref"][rows]
            * (np.maximum(length, 1e-4) / REFERENCE_AMPLITUDE) ** p["duration_exponent"][rows]
        )
        duration = np.maximum(duration, MIN_JERK_PEAK * length / self.peak[rows])
        # Speed-accuracy trade-off (optimized submovements): slow enough that the endpoint SD
        # is at most ``caution`` x the tolerance; via points and back-offs need no precision.
        tol = np.where(intermediate, VIA_TOLERANCE, tol)
        duration = np.maximum(duration, p["noise_gain"][rows] * length / (p["caution"][rows] * tol))
        duration = np.clip(duration, *DURATION_BOUNDS)
        # Signal-dependent endpoint noise, elongated along the final approach direction.
        sd_along = p["noise_gain"][rows] * length / duration
        approach = goal - c
        approach /= np.maximum(np.linalg.norm(approach, axis=-1), 1e-9)[:, None]
        across = np.stack([-approach[:, 1], approach[:, 0]], axis=-1)
        z = self.endpoint_noise[rows, k]
        end = goal + approach * (sd_along * z[:, 0])[:, None]
        end += across * (PERPENDICULAR_NOISE_RATIO * sd_along * z[:, 1])[:, None]
        self.p0[:, rows] = start.T
        self.c[:, rows] = (c + (end - goal) * 0.5).T
        self.p2[:, rows] = end.T
        self.duration[rows] = duration
        self.t0[rows] = self.t
        self.abort_tau[rows] = np.where(
            decoy, p["decoy_switch"][rows], np.where(intermediate, VIA_BLEND, 1.0)
        )
        self.mode[rows] = _MOVE
        self.n_sub[rows] += 1
        self.presses[rows] = 0

    def _submovement_velocity(self, t: int, seen_pos: np.ndarray) -> np.ndarray:
        """Feed-forward plus corrective velocity of every row, as (2, N) planes [m/s]."""
        tau = np.clip((t - self.t0) * DT / self.duration, 0.0, 1.0)
        s = tau**3 * (10 - 15 * tau + 6 * tau**2)
        ds = 30 * tau**2 * (1 - tau) ** 2
        v_ff = bezier_tangent_planes(self.p0, self.c, self.p2, s) * (ds / self.duration)
        tau_seen = np.clip((t - self.delay - self.t0) * DT / self.duration, 0.0, 1.0)
        s_seen = tau_seen**3 * (10 - 15 * tau_seen + 6 * tau_seen**2)
        intended = bezier_planes(self.p0, self.c, self.p2, s_seen)
        return v_ff + (intended - seen_pos) * self._p["feedback_gain"]


class SimulatedParticipant:
    """One simulated participant in the single-episode :class:`Operator` form.

    Args:
        params: The participant.
        seed: Seed of its randomness; episode ``k`` after construction uses ``seed + k``.
    """

    def __init__(self, params: ParticipantParams, seed: int = 0) -> None:
        self.params = params
        self.seed = int(seed)
        self._episodes = 0
        self._batch = SimulatedParticipants([params])

    def reset(self, scene: Scene) -> None:
        self._batch.reset([scene], [self.seed + self._episodes])
        self._episodes += 1

    def act(self, view: PlanarView) -> OperatorCommand:
        vel, grasp = self._batch.act(PlanarView.stack([view]))
        return OperatorCommand(vel[0], bool(grasp[0]))

    def describe(self) -> dict[str, Any]:
        return self._batch.describe(0)
