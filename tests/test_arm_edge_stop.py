"""The edge stop: its stopping distance against ruckig's own stop, and the smoothed target
driven into the table-rectangle edges within ruckig's limits, at rest on the edge."""

from __future__ import annotations

import numpy as np
import pytest
import ruckig

from sa_arm.constants import MAX_SPEED
from sa_arm.scene import sample_scene
from sa_arm.worlds.arm.constants import EDGE_BRAKE_ACCEL, EE_MAX_ACCEL, EE_MAX_JERK
from sa_arm.worlds.arm.edge_stop import must_brake, stop_distance
from sa_arm.worlds.arm.world import ArmWorld


def _ruckig_stop(v: float, a: float, decel: float, jerk: float) -> float:
    """Distance until the speed first reaches 0 on ruckig's time-optimal stop (velocity
    interface, target 0), sampled finely."""
    otg = ruckig.Ruckig(1)
    inp, out = ruckig.InputParameter(1), ruckig.Trajectory(1)
    inp.control_interface = ruckig.ControlInterface.Velocity
    inp.current_position, inp.current_velocity, inp.current_acceleration = [0.0], [v], [a]
    inp.target_velocity, inp.target_acceleration = [0.0], [0.0]
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = [1.0], [decel], [jerk]
    otg.calculate(inp, out)
    times = np.linspace(0.0, out.duration, 20001)
    states = [out.at_time(t) for t in times]
    speed = np.array([s[1][0] for s in states])
    k = int(np.argmax(speed[1:] <= 0.0)) + 1 if np.any(speed[1:] <= 0.0) else len(times) - 1
    return states[k][0][0]


@pytest.mark.parametrize(
    ("v", "a"),
    [
        (0.35, 0.0),
        (0.2, 0.0),
        (0.01, 0.0),
        (0.35, 2.0),
        (0.1, 2.0),
        (0.3, -0.5),
        (0.3, -1.0),
        (0.02, -0.9),
        (0.0, 1.0),
        (0.001, 0.0),
    ],
)
def test_stop_distance_is_ruckigs(v: float, a: float) -> None:
    expected = _ruckig_stop(v, a, EDGE_BRAKE_ACCEL, EE_MAX_JERK)
    assert stop_distance(v, a, EDGE_BRAKE_ACCEL, EE_MAX_JERK) == pytest.approx(expected, abs=2e-7)


def test_must_brake_when_the_stop_one_tick_later_would_not_fit() -> None:
    d = stop_distance(0.3, 0.0, EDGE_BRAKE_ACCEL, EE_MAX_JERK)
    args = (0.002, EE_MAX_ACCEL, EDGE_BRAKE_ACCEL, EE_MAX_JERK)
    assert must_brake(d, 0.3, 0.0, *args)  # one more tick at 0.3 m/s overshoots
    assert not must_brake(d + 0.01, 0.3, 0.0, *args)
    assert not must_brake(0.001, -0.2, 0.0, *args)  # moving away
    assert must_brake(-0.001, 0.0, 0.0, *args)  # already beyond it


@pytest.fixture(scope="module")
def world() -> ArmWorld:
    return ArmWorld()


S = MAX_SPEED
PLANS = {
    "full speed, -x": [((-S, 0.0), 1500)],
    "full speed, -y": [((0.0, -S), 1500)],
    "full speed, +y": [((0.0, S), 1500)],
    "into a corner": [((-0.7 * S, -0.7 * S), 1500)],
    "slow, then fast, then away, then back": [
        ((-S, 0.0), 300),
        ((-0.05, 0.0), 25),
        ((-S, 0.0), 25),
        ((S, 0.0), 25),
        ((-S, 0.0), 600),
    ],
    # the command leaves the edge (to zero, or away) while the target still moves toward it,
    # and the other axis speeds up: time-synchronised tracking would stretch the stop past it
    **{
        f"toward, then {name} at {ticks} ticks": [((-S, 0.0), ticks), ((vx, S), 400)]
        for name, vx in (("along the edge", 0.0), ("away", 0.3 * S))
        for ticks in (150, 170, 190, 210)
    },
}


PLANS["to the edge, then along it with a 1e-17 m/s part toward it"] = [
    ((0.0, -S), 1500),
    ((0.3 * S, -1e-17), 300),
]
ENDS_ON_THE_EDGE = [name for name, steps in PLANS.items() if len(steps) != 2]
"""Plans whose last command ends at rest on every edge it points at (the others end inside)."""


@pytest.mark.parametrize("plan", list(PLANS))
def test_target_driven_into_the_edge_stops_on_it_within_ruckigs_limits(
    world: ArmWorld, plan: str
) -> None:
    world.reset(sample_scene("open", 4))
    c = world.controller
    lo, hi = np.array(c._lo), np.array(c._hi)
    targets = [c.target.copy()]
    for (vx, vy), ticks in PLANS[plan]:
        c.set_velocity(np.array([vx, vy, 0.0]))
        for _ in range(ticks):
            report = world.tick()
            assert not report.ik_failed, "the IK must follow for the target to be the test's"
            assert not report.edge_stop, "no clamp: the stop ends on the edge"
            targets.append(c.target.copy())
    p = np.array(targets)[:, :2]
    dt = world.tick_dt
    v = np.diff(p, axis=0) / dt
    a = np.diff(v, axis=0) / dt
    jerk = np.diff(a, axis=0) / dt
    assert np.all(p >= lo - 1e-12) and np.all(p <= hi + 1e-12)
    assert np.abs(v).max() <= S * (1 + 1e-9)
    assert np.abs(a).max() <= EE_MAX_ACCEL * (1 + 1e-6)  # ruckig's limits are per axis
    assert np.abs(jerk).max() <= EE_MAX_JERK * (1 + 1e-6)
    if plan not in ENDS_ON_THE_EDGE:
        return
    (vx, vy), _ = PLANS[plan][-1]
    for i, c_i in enumerate((vx, vy)):  # at rest on each edge the last command points at
        if c_i:
            edge = lo[i] if c_i < 0 else hi[i]
            assert p[-1, i] == pytest.approx(edge, abs=1e-9) and abs(v[-1, i]) < 1e-9


def test_a_target_restarted_outside_the_rectangle_returns_to_the_edge(world: ArmWorld) -> None:
    """After an IK failure the target restarts on the commanded frame, which the collision
    limit may have pushed a few mm outside the rectangle; a command along that edge (with a
    1e-17 m/s part toward it, which ruckig refuses as a speed limit) must neither raise nor
    hold the target still."""
    world.reset(sample_scene("open", 4))
    c = world.controller
    lo = np.array(c._lo)
    c.set_velocity(np.array([0.0, -S, 0.0]))
    for _ in range(1500):  # to rest on the lower y edge
        world.tick()
    start = c.target.copy()
    start[1] = lo[1] - 0.0048
    c._hold_target(start)
    c.set_velocity(np.array([-0.18, -1e-17, 0.0]))
    xs = []
    for _ in range(50):
        world.tick()
        xs.append(c.target[0])
    assert c.target[1] == pytest.approx(lo[1], abs=1e-9)  # back on the edge
    assert xs[-1] < xs[0] - 0.001  # and moving along it
