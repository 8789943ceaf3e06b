"""The arm's edge stop: the jerk-limited stop distance against ruckig's own profiles, the
one-tick-ahead braking rule against exact constant-jerk kinematics, and the controller driving
its target into the table rectangle's edges within ruckig's limits."""

from __future__ import annotations

import numpy as np
import pytest
import ruckig

from sa_arm.scene import sample_scene
from sa_arm.worlds.arm.constants import (
    EDGE_BRAKE_ACCEL,
    EE_MAX_ACCEL,
    EE_MAX_JERK,
    EE_MAX_SPEED,
)
from sa_arm.worlds.arm.edge_stop import brake_distance, must_brake, stop_distance
from sa_arm.worlds.arm.world import ArmWorld

A, J = EE_MAX_ACCEL, EE_MAX_JERK
STIFF_JERK = 1e6
"""A jerk limit [m/s^3] whose ramp to the acceleration limit (2 us) is far shorter than a tick."""
SPEED = 0.25
"""Command speed [m/s] of the controller tests: at the full 0.35 m/s forward the IK fails near
the far edge (a known limit of the arm, not of the edge stop)."""


def _ruckig_stop(v: float, a: float) -> tuple[float, float]:
    """Final and largest position of ruckig's time-optimal stop of one axis from (0, v, a)."""
    otg = ruckig.Ruckig(1)
    inp = ruckig.InputParameter(1)
    inp.control_interface = ruckig.ControlInterface.Velocity
    inp.current_position, inp.current_velocity, inp.current_acceleration = [0.0], [v], [a]
    inp.target_velocity, inp.target_acceleration = [0.0], [0.0]
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = [EE_MAX_SPEED], [A], [J]
    traj = ruckig.Trajectory(1)
    otg.calculate(inp, traj)
    return traj.at_time(traj.duration)[0][0], traj.position_extrema[0].max


def test_stop_distance_is_ruckigs_stop() -> None:
    rng = np.random.default_rng(0)
    for _ in range(300):
        v, a = rng.uniform(0.0, EE_MAX_SPEED), rng.uniform(-A, A)
        final, furthest = _ruckig_stop(v, a)
        s = stop_distance(v, a, A, J)
        if a < 0.0 and v < a * a / (2 * J):  # braking harder than needed: its furthest point
            assert s == pytest.approx(furthest, abs=1e-12)
        else:
            assert s == pytest.approx(final, abs=1e-12)
    assert stop_distance(0.0, 0.0, A, J) == 0.0
    assert stop_distance(-0.1, -1.0, A, J) == 0.0
    # at full speed: v^2 / (2A) plus the jerk ramps' v A / (2J)
    assert stop_distance(EE_MAX_SPEED, 0.0, A, J) == pytest.approx(
        EE_MAX_SPEED**2 / (2 * A) + EE_MAX_SPEED * A / (2 * J), rel=1e-12
    )


def _after(v: float, a: float, j: float, dt: float) -> tuple[float, float, float]:
    """Exact distance, velocity and acceleration after ``dt`` of constant jerk ``j``."""
    return v * dt + a * dt**2 / 2 + j * dt**3 / 6, v + a * dt + j * dt**2 / 2, a + j * dt


@pytest.mark.parametrize("J", [J, STIFF_JERK])
def test_not_braking_leaves_a_stop_that_fits_after_any_tick(J: float) -> None:
    """Where ``must_brake`` says no, every admissible tick (jerk within +-J, acceleration within
    +-A) ends in a state whose stop still fits in the remaining gap: by induction no edge is
    passed. Where it says yes, braking now fits."""
    rng = np.random.default_rng(1)
    dt = 0.002
    n_no = n_yes = 0
    for _ in range(20000):
        v = rng.uniform(-EE_MAX_SPEED, EE_MAX_SPEED)
        a = rng.uniform(-A, A)
        gap = rng.uniform(0.0, 0.05)
        if must_brake(gap, v, a, dt, A, J):
            n_yes += 1
            continue
        n_no += 1
        j_hi = min(J, (A - a) / dt)
        j_lo = max(-J, (-A - a) / dt)
        for j in (j_lo, 0.0 if j_lo <= 0.0 <= j_hi else j_lo, j_hi, rng.uniform(j_lo, j_hi)):
            ds, v1, a1 = _after(v, a, j, dt)
            assert ds + stop_distance(v1, a1, A, J) <= gap + 1e-15
    assert n_no > 1000 and n_yes > 1000


@pytest.fixture(scope="module")
def world() -> ArmWorld:
    return ArmWorld()


def _drive(world: ArmWorld, commands: list[np.ndarray], ticks: int) -> np.ndarray:
    """Tick with each command for ``ticks`` ticks; the target's (x, y) at every tick. Fails on a
    clamp or an IK failure."""
    c = world.controller
    p = [c.target[:2].copy()]
    for cmd in commands:
        c.set_velocity(cmd)
        for _ in range(ticks):
            r = world.tick()
            assert not r.edge_stop, "the target was clamped at the edge"
            assert not r.ik_failed
            p.append(c.target[:2].copy())
    return np.array(p)


def _check_limits(p: np.ndarray, rate: float, lo: np.ndarray, hi: np.ndarray) -> None:
    v = np.diff(p, axis=0) * rate
    a = np.diff(v, axis=0) * rate
    jerk = np.diff(a, axis=0) * rate
    assert np.abs(v).max() <= EE_MAX_SPEED * (1 + 1e-6)
    assert np.abs(a).max() <= A * (1 + 1e-6)
    assert np.abs(jerk).max() <= J * (1 + 1e-3)
    assert np.all(p >= lo - 1e-12) and np.all(p <= hi + 1e-12)


@pytest.mark.parametrize("angle_deg", [0, 45, 90, 135, 180, 225, 270, 315, 20])
def test_full_speed_into_an_edge_or_corner_stops_on_it_within_the_limits(
    world: ArmWorld, angle_deg: float
) -> None:
    world.reset(sample_scene("open", 4))
    c = world.controller
    th = np.deg2rad(angle_deg)
    cmd = np.array([np.cos(th), np.sin(th), 0.0]) * SPEED
    p = _drive(world, [cmd], 2500)  # 5 s: every edge is reached
    _check_limits(p, world.control_rate, c.lo, c.hi)
    # at rest on the edge (or corner) it was pushed into, within 1 mm
    for i in (0, 1):
        if abs(cmd[i]) > 0.05:
            edge = c.hi[i] if cmd[i] > 0 else c.lo[i]
            assert abs(p[-1, i] - edge) < 1e-3
    assert np.abs(c.target_velocity[:2]).max() < 1e-3 or abs(cmd[0] * cmd[1]) < 1e-9


@pytest.mark.parametrize(("axis", "sign"), [(0, -1.0), (1, 1.0), (0, 1.0)])
def test_the_command_towards_an_edge_is_capped_at_sqrt_2_a_d(
    world: ArmWorld, axis: int, sign: float
) -> None:
    """``_edge_limited``'s documented approach limit: the velocity command handed to ruckig
    towards an edge is at most ``sqrt(2 EDGE_BRAKE_ACCEL d)``, ``d`` the target's distance to
    that edge at the start of the tick (the brake's zeros lie below it). Driven at 0.25 m/s
    into the near -x and +y edges of the start (base frame) and the far +x edge; the cap is
    below the commanded speed on the last ~3 cm (0.25^2 / 2) and binds there on many ticks,
    before the brake's zero takes over."""
    world.reset(sample_scene("open", 4))
    c = world.controller
    cmd = np.zeros(3)
    cmd[axis] = sign * SPEED
    c.set_velocity(cmd)
    edge = c.hi[axis] if sign > 0 else c.lo[axis]
    capped = 0
    for _ in range(1000):
        d = sign * (edge - c.target[axis])
        r = world.tick()
        assert not (r.edge_stop or r.ik_failed)
        towards = sign * c._inp.target_velocity[axis]
        cap = np.sqrt(2 * EDGE_BRAKE_ACCEL * max(d, 0.0))
        assert towards <= cap + 1e-12, (d, towards, cap)
        capped += 1e-3 < towards < SPEED - 1e-3
    assert capped > 50
    assert abs(c.target[axis] - edge) < 1e-3  # and it arrived


def test_random_commands_near_the_edges_keep_the_limits(world: ArmWorld) -> None:
    """Commands held for random spans (as a laggy operator repeats them), many of them towards
    an edge; no clamp, no IK failure, ruckig's limits on every axis."""
    rng = np.random.default_rng(3)
    world.reset(sample_scene("open", 5))
    c = world.controller
    cmds = []
    for _ in range(150):
        th = rng.uniform(0.0, 2 * np.pi)
        speed = 0.0 if rng.random() < 0.2 else rng.uniform(0.1, SPEED)
        cmds.append(np.array([np.cos(th), np.sin(th), 0.0]) * speed)
    p = _drive(world, cmds, 40)
    _check_limits(p, world.control_rate, c.lo, c.hi)
    at_edge = (p <= c.lo + 1e-4) | (p >= c.hi - 1e-4)
    assert at_edge.any(axis=1).sum() > 100  # the edges were reached


def test_at_rest_on_an_edge_it_leaves_as_soon_as_commanded_away(world: ArmWorld) -> None:
    """Pushed onto the +x edge, then commanded away: the target follows ruckig's free start from
    rest, as it would anywhere else (no hold at the edge)."""
    world.reset(sample_scene("open", 6))
    c = world.controller
    _drive(world, [np.array([SPEED, 0.0, 0.0])], 1000)
    assert c.target[0] == pytest.approx(c.hi[0], abs=1e-3)
    x0 = c.target[0]
    # Slow enough that the stretched arm's speed limit does not act (checked): at 0.2 m/s it
    # does (sa_arm.worlds.arm.speed_limit), and the target is not ruckig's free start then.
    c.set_velocity(np.array([-0.1, 0.0, 0.0]))
    rows = [c.target[:2].copy()]
    for _ in range(150):
        r = world.tick()
        assert not (r.edge_stop or r.ik_failed or r.speed_limited)
        rows.append(c.target[:2].copy())
    p = np.array(rows)
    otg = ruckig.Ruckig(1, 1.0 / world.control_rate)
    inp, out = ruckig.InputParameter(1), ruckig.OutputParameter(1)
    inp.control_interface = ruckig.ControlInterface.Velocity
    inp.current_position = [x0]
    inp.current_velocity, inp.current_acceleration = [0.0], [0.0]
    inp.target_velocity, inp.target_acceleration = [-0.1], [0.0]
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = [EE_MAX_SPEED], [A], [J]
    free = [x0]
    for _ in range(150):
        otg.update(inp, out)
        out.pass_to_input(inp)
        free.append(out.new_position[0])
    np.testing.assert_allclose(p[:, 0], free, atol=2e-5)
    assert p[-1, 0] < x0 - 0.015


def test_pushed_into_an_edge_it_slides_along_it(world: ArmWorld) -> None:
    """Diagonally into the -y edge: y stops on it while x goes on at the commanded speed."""
    world.reset(sample_scene("open", 7))
    c = world.controller
    _drive(world, [np.array([0.0, -SPEED, 0.0])], 1000)
    p = _drive(world, [np.array([0.1, -0.1, 0.0])], 300)
    v = np.diff(p, axis=0) * world.control_rate
    assert np.all(np.abs(p[:, 1] - c.lo[1]) < 1e-3)
    assert v[-50:, 0] == pytest.approx(0.1, rel=1e-6)


def test_position_mode_after_a_brake_is_time_synchronised(world: ArmWorld) -> None:
    """The primitives' point-to-point moves keep ruckig's synchronisation: after an axis was
    braked at an edge, both axes of a diagonal move arrive together."""
    world.reset(sample_scene("open", 8))
    c = world.controller
    _drive(world, [np.array([SPEED, SPEED * 0.3, 0.0])], 600)
    goal = c.target + np.array([-0.12, -0.03, 0.0])
    c.set_position(goal)
    p = [c.target[:2].copy()]
    for _ in range(800):
        world.tick()
        p.append(c.target[:2].copy())
    p = np.array(p)
    arrived = [int(np.argmax(np.abs(p[:, i] - goal[i]) < 1e-9)) for i in (0, 1)]
    assert min(arrived) > 0
    assert abs(arrived[0] - arrived[1]) <= 1


def test_the_clamp_counts_a_moving_target_stopped_at_the_edge_not_a_restart(
    world: ArmWorld,
) -> None:
    """The clamp is the safety net: a target moving at 0.3 m/s 0.1 mm from the edge cannot be
    braked and is stopped there, reported; a target restarted at rest 4 mm outside (where an
    IK failure leaves the arm's frame) is brought onto the edge without a report."""
    world.reset(sample_scene("open", 9))
    c = world.controller
    _drive(world, [np.array([SPEED, 0.0, 0.0])], 1000)  # the arm at rest on the +x edge
    start = c.target.copy()
    start[0] = c.hi[0] - 1e-4
    c._hold_target(start)
    c._inp.current_velocity = [0.3, 0.0, 0.0]
    r = world.tick()
    assert r.edge_stop and c.target[0] == c.hi[0] and c.target_velocity[0] == 0.0
    c.set_velocity(np.zeros(3))
    start[0] = c.hi[0] + 0.004
    c._hold_target(start)
    r = world.tick()
    assert not r.edge_stop and c.target[0] == c.hi[0]


@pytest.mark.parametrize("v", [0.0, 0.1, EE_MAX_SPEED])
@pytest.mark.parametrize("a", [-A, 0.0, A])
def test_the_worst_tick_holds_the_acceleration_at_its_limit(v: float, a: float) -> None:
    """With a stiff jerk limit the worst tick is the acceleration jumping to ``A`` and held,
    then the stop from ``v1 = v + A dt`` at ``A``: in the limit of infinite jerk
    ``v dt + A dt^2 / 2 + v1^2 / (2A)`` (closed form). The finite jerk's ramps (at most
    ``2A / J`` = 4 us each, three of them) move it by less than ``v1`` times their time. The tick
    used to apply the jerk for all of it: 2 m/s more velocity, a 1 m "stop", and a target
    that never moved."""
    dt = 0.002
    v1 = v + A * dt
    limit = v * dt + 0.5 * A * dt**2 + v1**2 / (2 * A)
    got = brake_distance(v, a, dt, A, STIFF_JERK)
    assert abs(got - limit) <= 3 * (2 * A / STIFF_JERK) * (v1 + 1e-3)


def test_a_stiff_jerk_limit_drives_into_the_edge_and_stops_on_it() -> None:
    world = ArmWorld(ee_max_jerk=STIFF_JERK)
    world.reset(sample_scene("open", 4))
    c = world.controller
    p = _drive(world, [np.array([0.0, SPEED, 0.0])], 1500)  # 3 s towards base +y (planar -x)
    assert p[-1, 1] == pytest.approx(c.hi[1], abs=1e-4)  # on the edge, not short of it
    assert p[-1, 1] <= c.hi[1] + 1e-12
    assert abs(c.target_velocity[1]) < 1e-6
