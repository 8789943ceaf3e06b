"""A scripted planar operator for the arm world's evaluations: visit, grasp, carry, place.

It visits every non-target object, then the target (and grasps it), then the place location (and
places). Each leg is planned on a 5 mm grid over the workspace whose free cells keep the
gripper's planar footprint (a rectangle: the finger paddles, and the held block during the
carry, inflated by :data:`MARGIN`) clear of every obstacle; the grid path is shortened by line of
sight and followed by a proportional controller, which brakes for each corner one decision
period ahead (:data:`~sa_arm.constants.DT`: the command holds that long) and moves on to the next
waypoint once it is at a corner or beyond it along the next leg. Planar commands only: it sees the
:class:`~sa_arm.worlds.base.PlanarView`, the scene, and the hidden target (it is the operator).
"""

from __future__ import annotations

import heapq

import numpy as np

from sa_arm.constants import DT, WORKSPACE_SIZE
from sa_arm.scene import Scene
from sa_arm.worlds.arm.constants import IK_MIN_DISTANCE
from sa_arm.worlds.arm.footprint import hand_footprint, rectangle_clear
from sa_arm.worlds.base import Phase, PlanarView

RESOLUTION = 0.005
"""Planning grid spacing [m]."""
MARGIN = 0.012
"""Clearance added around the gripper footprint when planning [m]."""
MIN_MARGIN = IK_MIN_DISTANCE + 0.001
"""Smallest planning margin before giving up on clearance [m]: the IK keeps
``IK_MIN_DISTANCE`` from obstacles, so a path with less would block the arm."""
SPEED = 0.3
"""Cruise speed of the script [m/s]."""
GAIN = 4.0
"""Proportional gain towards the goal [1/s]."""
ARRIVED = 0.004
"""Distance to the goal at which the script presses grasp [m]."""
VISITED = 0.006
"""Distance at which a visited (non-target) object counts as visited [m]."""
WAYPOINT_REACHED = 0.003
"""Distance at which the follower moves on to the next waypoint [m]."""
CORNER_SPEED = 0.05
"""Speed at which a waypoint (a corner of the path) is passed [m/s]."""
CORNER_DECEL = 1.0
"""Deceleration towards a corner [m/s^2]: the arm's jerk-limited smoothing would otherwise
swing wide of a sharp turn at full speed (by up to v^2 / 2a = 2 cm). The braking distance is
counted from where the gripper will be at the next decision; counted from where it is, the
gripper reached the corner at 0.16 m/s instead of 0.05 and overshot it by 7 mm (arm-tracking
``obstacles`` seed 38)."""


def footprint(held_side: float | None, margin: float = MARGIN) -> np.ndarray:
    """Planar half extents (x, y) of the gripper at hover height [m], plus ``margin`` [m]
    (:func:`~sa_arm.worlds.arm.footprint.hand_footprint` with the planning margin)."""
    return hand_footprint(held_side, margin)


def free_grid(scene: Scene, half: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Grid cell centres (nx, ny, 2) and whether the footprint there clears every obstacle."""
    nx = round(WORKSPACE_SIZE[0] / RESOLUTION) + 1
    ny = round(WORKSPACE_SIZE[1] / RESOLUTION) + 1
    xs = np.linspace(0.0, WORKSPACE_SIZE[0], nx)
    ys = np.linspace(0.0, WORKSPACE_SIZE[1], ny)
    grid = np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1)
    free = rectangle_clear(grid, half, scene.obstacles)
    return grid, free


def _cell(p: np.ndarray, shape: tuple[int, ...]) -> tuple[int, int]:
    i = int(np.clip(round(p[0] / RESOLUTION), 0, shape[0] - 1))
    j = int(np.clip(round(p[1] / RESOLUTION), 0, shape[1] - 1))
    return i, j


def _line_free(free: np.ndarray, a: tuple[int, int], b: tuple[int, int]) -> bool:
    n = max(abs(b[0] - a[0]), abs(b[1] - a[1])) * 2 + 1
    ii = np.rint(np.linspace(a[0], b[0], n)).astype(int)
    jj = np.rint(np.linspace(a[1], b[1], n)).astype(int)
    return bool(free[ii, jj].all())


def plan(
    scene: Scene, start: np.ndarray, goal: np.ndarray, held_side: float | None
) -> list[np.ndarray]:
    """Waypoints [m] from ``start`` to ``goal`` for the footprint of :func:`footprint`.

    Tries the full :data:`MARGIN`, then smaller margins down to :data:`MIN_MARGIN` (just above
    the IK's collision margin), then none (a goal may lie closer to an obstacle than the margin
    allows); returns ``[goal]`` when no path exists even then.
    """
    for margin in (MARGIN, (MARGIN + MIN_MARGIN) / 2, MIN_MARGIN, 0.0):
        path = _plan(scene, start, goal, footprint(held_side, margin))
        if path is not None:
            return path
    return [np.asarray(goal, dtype=float)]


def _plan(
    scene: Scene, start: np.ndarray, goal: np.ndarray, half: np.ndarray
) -> list[np.ndarray] | None:
    """8-connected Dijkstra on the free grid, shortened by line of sight; None if no path."""
    grid, free = free_grid(scene, half)
    free = free.copy()
    s, g = _cell(start, free.shape), _cell(goal, free.shape)
    for c in (s, g):
        free[c] = True
    dist = np.full(free.shape, np.inf)
    parent: dict[tuple[int, int], tuple[int, int]] = {}
    dist[s] = 0.0
    heap = [(0.0, s)]
    steps = [
        (1, 0, 1.0),
        (-1, 0, 1.0),
        (0, 1, 1.0),
        (0, -1, 1.0),
        (1, 1, 1.4142),
        (1, -1, 1.4142),
        (-1, 1, 1.4142),
        (-1, -1, 1.4142),
    ]
    while heap:
        d, c = heapq.heappop(heap)
        if c == g:
            break
        if d > dist[c]:
            continue
        for di, dj, w in steps:
            n = (c[0] + di, c[1] + dj)
            if 0 <= n[0] < free.shape[0] and 0 <= n[1] < free.shape[1] and free[n]:
                nd = d + w
                if nd < dist[n]:
                    dist[n] = nd
                    parent[n] = c
                    heapq.heappush(heap, (nd, n))
    if not np.isfinite(dist[g]):
        return None
    cells = [g]
    while cells[-1] != s:
        cells.append(parent[cells[-1]])
    cells.reverse()
    keep = [cells[0]]
    i = 0
    while i < len(cells) - 1:
        j = len(cells) - 1
        while j > i + 1 and not _line_free(free, cells[i], cells[j]):
            j -= 1
        keep.append(cells[j])
        i = j
    points = [grid[c] for c in keep[1:-1]]
    return [*points, np.asarray(goal, dtype=float)]


def corner_passed(p: np.ndarray, corner: np.ndarray, after: np.ndarray) -> bool:
    """Whether the follower at ``p`` is done with waypoint ``corner`` [m]: within
    :data:`WAYPOINT_REACHED` of it, or beyond it along the next leg (towards ``after``).

    The second test keeps the follower from circling a corner it overshot: the arm's smoothing
    carries the gripper a few millimetres past a corner between two decisions, more than the
    capture radius, and chasing the corner back swung it by up to 2 cm, towards the obstacle
    the corner goes around.
    """
    to_p, leg = p - corner, after - corner
    return float(np.linalg.norm(to_p)) < WAYPOINT_REACHED or float(to_p @ leg) > 0.0


class ScriptedOperator:
    """Visit every object, grasp the target, place it (see module docstring).

    Args:
        scene: The scene (the operator knows the hidden target).
        speed: Cruise speed [m/s].
    """

    def __init__(self, scene: Scene, speed: float = SPEED) -> None:
        self.scene = scene
        self.speed = speed
        others = [i for i in range(len(scene.objects)) if i != scene.target]
        self.visits = [*others, scene.target]
        self.leg = 0
        self.waypoints: list[np.ndarray] = []
        self._planned_for: tuple[int, int] | None = None

    def _goal(self, view: PlanarView) -> tuple[np.ndarray, bool, float | None]:
        """Current goal, whether it is the target/place (press grasp), held block side."""
        if int(view.phase) in (int(Phase.CARRY), int(Phase.PLACE)):
            return self.scene.place, True, float(self.scene.object_sides[self.scene.target])
        k = self.visits[min(self.leg, len(self.visits) - 1)]
        return np.asarray(view.objects[k]), k == self.scene.target, None

    def act(self, view: PlanarView) -> tuple[np.ndarray, bool]:
        """Planar velocity command (2,) [m/s] and grasp flag for the current view."""
        phase = int(view.phase)
        if phase in (int(Phase.GRASP), int(Phase.PLACE), int(Phase.DONE)):
            return np.zeros(2), False
        goal, press, held = self._goal(view)
        key = (self.leg, phase)
        p = np.asarray(view.position)
        if self._planned_for != key:
            self.waypoints = plan(self.scene, p, goal, held)
            self._planned_for = key
        self.waypoints[-1] = goal
        while len(self.waypoints) > 1 and corner_passed(p, self.waypoints[0], self.waypoints[1]):
            self.waypoints.pop(0)
        to_goal = goal - p
        dist = float(np.linalg.norm(to_goal))
        if not press and dist < VISITED:
            self.leg += 1
            return self.act(view)
        if press and dist < ARRIVED and float(np.linalg.norm(view.velocity)) < 0.01:
            return np.zeros(2), True
        aim = self.waypoints[0] - p
        norm_aim = float(np.linalg.norm(aim))
        remaining = float(np.linalg.norm(aim)) + sum(
            float(np.linalg.norm(b - a)) for a, b in zip(self.waypoints, self.waypoints[1:])
        )
        speed = min(self.speed, GAIN * remaining)
        if len(self.waypoints) > 1:  # a corner ahead
            # the command holds for one decision period: brake for the corner as if the
            # gripper were already where it will be at the next decision
            ahead = max(norm_aim - float(np.linalg.norm(view.velocity)) * DT, 0.0)
            speed = min(speed, float(np.sqrt(CORNER_SPEED**2 + 2 * CORNER_DECEL * ahead)))
        norm = float(np.linalg.norm(aim))
        return (aim / norm * speed if norm > 1e-9 else np.zeros(2)), False
