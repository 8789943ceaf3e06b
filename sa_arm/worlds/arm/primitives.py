"""The grasp and place primitives: traded control on the vertical axis.

While the operator steers in the plane, the height is held at
:data:`~sa_arm.worlds.arm.constants.HOVER_HEIGHT`. Pressing grasp hands control to a primitive
(the world's phase is GRASP or PLACE and planar commands are ignored); when it finishes, planar
control returns to the operator (CARRY) or the episode ends (SUCCESS).

- Grasp: brake and centre over the block (at most its grasp radius away) -- turning the gripper
  a quarter turn if the opened fingers would otherwise meet an obstacle --, open to the block's
  side plus 6 mm a side, descend to
  :data:`~sa_arm.worlds.arm.constants.GRASP_HEIGHT`, close, verify the grasp (both paddles touch
  the block and the gap equals its side), lift back to hover height (turning back to the nominal
  yaw) and verify the block came along; after a failed grasp (the paddles opened fully to let
  go) they close again at hover height, so the reach goes on with the closed hand the networks'
  grown obstacles assume. The grasp is physical: friction between the paddles
  and the block, squeezed with the URDF's 20 N finger effort; no weld is used.
- Place: descend until the block is 3 mm above the table, open by
  :data:`RELEASE_CLEARANCE` a side (not fully: a block placed against an obstacle would have a
  paddle swing into it), lift.

Each primitive is a generator: one ``next()`` per control tick, so it runs across decision steps.
Its result is in :attr:`PrimitiveContext.result`.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

from sa_arm.scene import Obstacle
from sa_arm.worlds.arm.constants import (
    BLOCK_HEIGHT,
    GRASP_HEIGHT,
    HOVER_HEIGHT,
    IK_MIN_DISTANCE,
    TABLE_TOP_Z,
    arm_limits,
)
from sa_arm.worlds.arm.controller import TaskSpaceController
from sa_arm.worlds.arm.footprint import rectangle_clear
from sa_arm.worlds.arm.gripper import (
    PAD_HALF_WIDTH,
    PAD_INNER_OFFSET,
    PAD_THICKNESS,
    Gripper,
)
from sa_arm.worlds.arm.table_frame import base_to_planar

ALIGN_SPEED = 0.15
"""Speed limit of the centring move over the block [m/s]."""
SETTLE_TIME = 0.03
"""Wait after a move's target has arrived, for the arm to catch up [s]."""
CLOSE_TIME = 0.15
"""Minimum time given to the fingers to close or open [s]."""
GRASP_CLEARANCE = 0.006
"""Gap left on each side of the block by the opened fingers before closing [m] (opening no
wider keeps the paddles clear of obstacles next to the block)."""
RELEASE_CLEARANCE = IK_MIN_DISTANCE - 0.002
"""Gap opened on each side of the block to release it [m]. Less than the margin that the IK
and the networks' grown obstacles keep around the carried block's paddles, so a block placed
against an obstacle is released without a paddle swinging into it (fully open, the paddles
reach 21 mm further out)."""
TURN_TIME = 1.0
"""Duration of a quarter turn of the gripper [s] (peak ~2.5 rad/s at the wrist)."""
STAGE_TIMEOUT = 2.0
"""Longest any stage may take [s]."""
GAP_TOLERANCE = 0.004
"""A grasp is verified when the paddle gap is within this of the block side [m]."""
PLACE_CLEARANCE = 0.003
"""Height of the block's bottom above the table when it is released [m]."""
LIFTED_HEIGHT = 0.03
"""A grasped block must be this much above its resting height after the lift [m]."""

Primitive = Iterator[None]


@dataclass
class PrimitiveContext:
    """What a primitive acts on.

    Attributes:
        controller: The task-space controller (its target is moved in position mode).
        gripper: The fingers.
        data: Physics data (block poses).
        block_body: Physics body id of each block.
        block_geom: Physics geom id of each block.
        sides: Side of each block [m].
        dt: Control period [s].
        obstacles: The scene's obstacles (planar frame), for the grasp yaw.
        result: Filled by the primitive: ``grasped`` / ``placed`` and diagnostics.
    """

    controller: TaskSpaceController
    gripper: Gripper
    data: mujoco.MjData
    block_body: np.ndarray
    block_geom: np.ndarray
    sides: np.ndarray
    dt: float
    obstacles: tuple[Obstacle, ...] = ()
    result: dict[str, Any] = field(default_factory=dict)

    def block_position(self, k: int) -> np.ndarray:
        return self.data.xpos[self.block_body[k]].copy()


def _wait(ctx: PrimitiveContext, done: Callable[[], bool], minimum: float = 0.0) -> Primitive:
    """Yield ticks until ``done()`` (after at least ``minimum`` [s]) or the stage timeout."""
    t = 0.0
    while t < STAGE_TIMEOUT and not (t >= minimum and done()):
        yield
        t += ctx.dt


def _move(ctx: PrimitiveContext, goal: np.ndarray, speed: float | None = None) -> Primitive:
    ctx.controller.set_position(goal, speed)
    yield from _wait(ctx, ctx.controller.position_reached)
    yield from _settle(ctx)


def _settle(ctx: PrimitiveContext) -> Primitive:
    for _ in range(round(SETTLE_TIME / ctx.dt)):
        yield


def _turn(ctx: PrimitiveContext, yaw: float) -> Primitive:
    """Turn the gripper to ``yaw`` [rad] along a half-cosine profile over :data:`TURN_TIME`."""
    c = ctx.controller
    start = c.yaw
    if yaw == start:
        return
    n = max(1, round(TURN_TIME / ctx.dt))
    for i in range(1, n + 1):
        c.set_yaw(start + (yaw - start) * 0.5 * (1.0 - np.cos(np.pi * i / n)))
        yield


def _together(*stages: Primitive) -> Primitive:
    """Run stages in lockstep (one tick each per tick) until all are done."""
    active = list(stages)
    while active:
        for stage in list(active):
            try:
                next(stage)
            except StopIteration:
                active.remove(stage)
        if active:
            yield


def grasp_yaw(ctx: PrimitiveContext, k: int, opening: float) -> float:
    """Gripper yaw [rad] for grasping block ``k`` with fingers opened by ``opening`` [m].

    0 (fingers along planar y) when the opened paddles clear every obstacle by the IK margin
    plus 2 mm; else a quarter turn (fingers along planar x) if that clears, in the direction
    that keeps ``right_w2`` furthest inside its range; else 0.
    """
    center = base_to_planar(ctx.block_position(k)[:2])
    reach = PAD_INNER_OFFSET + opening + PAD_THICKNESS
    margin = IK_MIN_DISTANCE + 0.002
    along_y = np.array([PAD_HALF_WIDTH, reach]) + margin
    if rectangle_clear(center, along_y, ctx.obstacles):
        return 0.0
    if not rectangle_clear(center, along_y[::-1], ctx.obstacles):
        return 0.0
    w2 = ctx.controller.q_cmd[6]
    lim = arm_limits()
    # A positive yaw turns right_w2 negative (gripper z points down).
    room_pos = (w2 - np.pi / 2) - lim.lower[6]
    room_neg = lim.upper[6] - (w2 + np.pi / 2)
    return np.pi / 2 if room_pos >= room_neg else -np.pi / 2


def _opening(ctx: PrimitiveContext, k: int, clearance: float) -> float:
    """Finger opening [m] that leaves ``clearance`` [m] between each paddle and block ``k``."""
    opening = (ctx.sides[k] + 2 * clearance) / 2 - PAD_INNER_OFFSET
    return float(np.clip(opening, 0.0, ctx.gripper.stroke))


def grasp(ctx: PrimitiveContext, k: int) -> Primitive:
    """Descend, close on block ``k``, lift (see module docstring)."""
    c, g = ctx.controller, ctx.gripper
    hover = TABLE_TOP_Z + HOVER_HEIGHT
    low = TABLE_TOP_Z + GRASP_HEIGHT
    xy = ctx.block_position(k)[:2]
    opening = _opening(ctx, k, GRASP_CLEARANCE)
    yaw = grasp_yaw(ctx, k, opening)
    ctx.result["yaw"] = yaw
    yield from _together(_move(ctx, np.array([xy[0], xy[1], hover]), ALIGN_SPEED), _turn(ctx, yaw))
    g.set_opening(opening)
    yield from _wait(ctx, g.at_command, CLOSE_TIME)
    xy = ctx.block_position(k)[:2]
    yield from _move(ctx, np.array([xy[0], xy[1], low]))
    g.close()
    yield from _wait(ctx, g.settled, CLOSE_TIME)
    left, right = g.touching(int(ctx.block_geom[k]))
    gap = g.gap()
    closed_on_block = left and right and abs(gap - ctx.sides[k]) <= GAP_TOLERANCE
    ctx.result.update(touching=(left, right), gap=gap, closed_on_block=closed_on_block)
    if not closed_on_block:
        g.open()
        yield from _wait(ctx, g.at_command, CLOSE_TIME)
    rest_z = ctx.block_position(k)[2]
    target = c.target.copy()
    target[2] = hover
    yield from _together(_move(ctx, target), _turn(ctx, 0.0))
    lifted = ctx.block_position(k)[2] - rest_z >= LIFTED_HEIGHT
    ctx.result["grasped"] = bool(closed_on_block and lifted)
    if not ctx.result["grasped"]:
        # Back to reach with the paddles closed, as the networks' grown obstacles assume
        # (hand_footprint without a block); the paddles were opened to let go of the block.
        g.close()


def place(ctx: PrimitiveContext, k: int) -> Primitive:
    """Lower block ``k`` to just above the table, release it, lift (see module docstring)."""
    c, g = ctx.controller, ctx.gripper
    bottom = ctx.block_position(k)[2] - BLOCK_HEIGHT / 2
    drop = bottom - (TABLE_TOP_Z + PLACE_CLEARANCE)
    target = c.target.copy()
    target[2] -= max(drop, 0.0)
    yield from _move(ctx, target)
    g.set_opening(_opening(ctx, k, RELEASE_CLEARANCE))
    yield from _wait(ctx, g.at_command, CLOSE_TIME)
    target = c.target.copy()
    target[2] = TABLE_TOP_Z + HOVER_HEIGHT
    yield from _move(ctx, target)
    g.close()
    ctx.result["placed"] = True
    ctx.result["block_position"] = ctx.block_position(k)
