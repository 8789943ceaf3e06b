"""The motion policy's deadlock rescue: a shortest-path fallback when pi_r is stuck.

The motion network imitates a trajectory optimizer. In a few obstacle layouts it drives the
gripper into an obstacle, or into a concave corner between two, where the clearance shield
(:mod:`sa_arm.policy.motion_shield`) cancels the inward command. The gripper then stays there
until the time limit, whoever steers: with the simulated participants, ``autonomy`` (pi_r alone
toward the true goal) timed out this way in 5 of the 200 ``obstacles`` evaluation scenes:
still in 77, 112, 123 and 151 in the carry, and sliding to and fro along an obstacle in 134 in
the reach (so the evaluation's still-gripper stall count gives 4). The linear modes stalled in
these scenes and a few more (``linear-aggressive``: 72, 77, 80, 112, 123, 148 and 151), and so
did the noisily optimal operator of :mod:`sa_arm.operators.pursuit`.

**Rule**, per episode row. The row is *blocked* when the gripper has made no progress for
:data:`DETECT_TIME` of reach or carry (its distance to the goal has not fallen below its best
of the phase by :data:`PROGRESS`: it stands still, or slides to and fro along an obstacle),
while at least :data:`MIN_GOAL_DISTANCE` from the goal and within :data:`BLOCK_DISTANCE` of an
obstacle, and the network's unshielded command (at least :data:`MIN_COMMAND`) points into that
obstacle (negative along the gradient of the signed distance). When the goal moves by more
than :data:`PROGRESS` (g* changes), progress is measured from the distance to the new goal,
without starting the count again (a g* that flips while the gripper stays put is no
progress). From then on, until the phase ends, a_r is the rescue command: toward the point
:data:`~sa_arm.pathfield.LOOKAHEAD` ahead on the shortest grid path to the goal
(:class:`~sa_arm.pathfield.PathField`, clearance :data:`CLEARANCE`; when the goal itself lies
inside an obstacle, as a place can inside the obstacles the arm's networks see grown by the
held block, to the free cell within :data:`MIN_GOAL_DISTANCE` nearest it), or straight at the
goal where that segment is clear, at :data:`RESCUE_SPEED`, slowed in proportion within
:data:`SLOW_RADIUS` of the goal, through the same shield. A person who merely holds still
near an obstacle is not blocked: the network then points along or away from it, not into it.

The values were fixed before the first evaluation with the rescue and not changed after it.
The rule was revised twice, after looking at deadlocks it had missed: it first asked for a
still gripper (one slid to and fro under an obstacle), and then started its count again when
g* changed (one g* flipped while the gripper stayed put). Because the rule was written on the
evaluation scenes, it was then checked, unchanged, on 200 fresh ``obstacles`` scenes (seed
20261217; README, "Motion deadlock rescue"): ``autonomy`` 96.0 -> 99.5 %, the linear modes
98.0-98.5 -> 100 %.
Rows that never block get bit-identical a_r. The hindsight action a_h (the label of the learned
arbiter and of the oracle rows' alpha) stays the network's own.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from sa_arm.constants import DT, MAX_SPEED, PLACE_RADIUS, STILL_RADIUS
from sa_arm.geometry import scene_sdf, sdf_gradient
from sa_arm.pathfield import PathAims
from sa_arm.policy.motion import MotionPolicy
from sa_arm.policy.motion_shield import shield_np
from sa_arm.scene import PATH_CLEARANCE

DETECT_TIME = 1.0
"""Time of reach or carry without progress after which a pushing network is blocked [s]."""
DETECT_STEPS = round(DETECT_TIME / DT)
BLOCK_DISTANCE = 0.02
"""A blocked gripper is this close to an obstacle surface or closer [m]."""
PROGRESS = STILL_RADIUS
"""Decrease of the distance to the goal that counts as progress [m]."""
MIN_COMMAND = 0.05
"""Smallest unshielded network command that counts as pushing [m/s]."""
MIN_GOAL_DISTANCE = PLACE_RADIUS
"""A gripper closer than this to its goal is arriving, not blocked [m] (the place radius)."""
CLEARANCE = PATH_CLEARANCE
"""Clearance of the rescue path from obstacles [m]: the one every sampled scene leaves between
the start and each object and the place location (so the goal is reachable with it)."""
RESCUE_SPEED = 0.5 * MAX_SPEED
"""Speed of the rescue command away from the goal [m/s]."""
SLOW_RADIUS = 0.04
"""Within this distance of the goal the rescue speed falls in proportion to it [m]."""
REACH, CARRY = 0, 2


def _maybe_near(p: np.ndarray, obstacles: np.ndarray) -> bool:
    """Whether an obstacle may lie within :data:`BLOCK_DISTANCE` of ``p`` [m]: False only when
    every obstacle's bounding circle is farther (its signed distance is then farther still).

    A cheap test in plain floats before the exact signed distance (the check runs on every
    step a gripper rests, in reach or carry, after :data:`DETECT_TIME`).
    """
    px, py = float(p[0]), float(p[1])
    for present, is_box, cx, cy, sx, sy in obstacles.tolist():
        if present <= 0.5:
            continue
        bound = math.sqrt(sx * sx + sy * sy) if is_box > 0.5 else sx
        dx, dy = px - cx, py - cy
        if math.sqrt(dx * dx + dy * dy) - bound <= BLOCK_DISTANCE + 1e-9:
            return True
    return False


class MotionRescue:
    """The deadlock rescue of ``motion`` over N episodes (see the module docstring).

    Attributes:
        active: Rows under rescue (N,) [bool].
    """

    def __init__(self, motion: MotionPolicy) -> None:
        self.motion = motion
        self.reset(0)

    def reset(self, n: int) -> None:
        """Start ``n`` episodes: nothing blocked, no path fields."""
        self.active = np.zeros(n, dtype=bool)
        self._phase = np.full(n, -1, dtype=np.int64)
        self._goal = np.full((n, 2), np.inf)
        self._best = np.full(n, np.inf)  # smallest distance to the goal this phase [m]
        self._since = np.zeros(n, dtype=np.int64)  # steps since it last fell by PROGRESS
        self._paths = PathAims(CLEARANCE, MIN_GOAL_DISTANCE)

    def __call__(self, obs: Any, goal: np.ndarray, a_r: np.ndarray) -> np.ndarray:
        """a_r (N, 2) [m/s] with the rescue command on the blocked rows (a copy if any).

        Args:
            obs: The batched planar observation of the step.
            goal: The goal pi_r was asked for (N, 2) [m].
            a_r: pi_r's (shielded) command (N, 2) [m/s].
        """
        phase = np.asarray(obs.phase, dtype=np.int64)
        position = np.asarray(obs.position, dtype=float)
        if len(self.active) != len(phase):
            self.reset(len(phase))
        if len(phase) == 1:  # the live loops: the same sums in Python floats (~10x faster)
            waiting_one = self._track_one(int(phase[0]), position[0].tolist(), goal[0].tolist())
            if waiting_one:
                self.active[0] = self._blocked(obs, 0, goal[0])
            if not self.active[0]:
                return a_r
            out = a_r.copy()
            out[0] = self._command(obs, 0, goal[0])
            return out
        changed = phase != self._phase
        if changed.any():
            self.active &= ~changed
            self._phase = phase.copy()
        live = (phase == REACH) | (phase == CARRY)
        d = np.linalg.norm(goal - position, axis=1)
        moved = np.linalg.norm(goal - self._goal, axis=1) > PROGRESS
        if moved.any() or changed.any():  # a new goal: progress is measured from here on
            self._goal = np.where(moved[:, None], goal, self._goal)
            self._best = np.where(moved | changed, d, self._best)
        better = d < self._best - PROGRESS
        self._best = np.where(better, d, self._best)
        since = np.where(better, 0, self._since + 1)
        self._since = np.where(live & ~changed, since, 0)
        waiting = live & ~self.active & (self._since >= DETECT_STEPS)
        for i in np.flatnonzero(waiting):
            self.active[i] = self._blocked(obs, int(i), goal[i])
        self.active &= live
        if not self.active.any():
            return a_r
        out = a_r.copy()
        for i in np.flatnonzero(self.active):
            out[i] = self._command(obs, int(i), goal[i])
        return out

    def _track_one(self, phase: int, p: list[float], g: list[float]) -> bool:
        """:meth:`__call__`'s progress count for one row, in Python floats (the same IEEE
        operations as the array path); returns whether the row waits to be checked."""
        changed = phase != int(self._phase[0])
        if changed:
            self.active[0] = False
            self._phase[0] = phase
        live = phase in (REACH, CARRY)
        dx, dy = g[0] - p[0], g[1] - p[1]
        d = math.sqrt(dx * dx + dy * dy)
        ex, ey = g[0] - float(self._goal[0, 0]), g[1] - float(self._goal[0, 1])
        moved = math.sqrt(ex * ex + ey * ey) > PROGRESS
        best = float(self._best[0])
        if moved:
            self._goal[0] = g
        if moved or changed:
            best = d
        better = d < best - PROGRESS
        if better:
            best = d
        self._best[0] = best
        since = 0 if better else int(self._since[0]) + 1
        since = since if live and not changed else 0
        self._since[0] = since
        if not live:
            self.active[0] = False
        return live and not self.active[0] and since >= DETECT_STEPS

    def _blocked(self, obs: Any, i: int, goal: np.ndarray) -> bool:
        p = np.asarray(obs.position[i], dtype=float)
        o = np.asarray(obs.obstacles[i], dtype=float)
        if np.linalg.norm(goal - p) < MIN_GOAL_DISTANCE or not _maybe_near(p, o):
            return False
        if scene_sdf(p, o) > BLOCK_DISTANCE:
            return False
        v = np.asarray(obs.velocity[i], dtype=float)
        raw = self.motion.act(p, v, goal, o, check=False, shield=False)
        if np.linalg.norm(raw) < MIN_COMMAND:
            return False
        return float(raw @ sdf_gradient(p, o)) < 0.0

    def _command(self, obs: Any, i: int, goal: np.ndarray) -> np.ndarray:
        p = np.asarray(obs.position[i], dtype=float)
        o = np.asarray(obs.obstacles[i], dtype=float)
        direction = self._paths.aim(p, goal, o) - p
        norm = float(np.linalg.norm(direction))
        d = float(np.linalg.norm(goal - p))
        speed = RESCUE_SPEED * min(1.0, d / SLOW_RADIUS)
        u = speed * direction / norm if norm > 1e-9 else np.zeros(2)
        if self.motion.shield:
            u = shield_np(p, np.asarray(obs.velocity[i], dtype=float), u, o)
        return u
