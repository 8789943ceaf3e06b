import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sa_arm.constants import DT, MAX_ACCEL, MAX_SPEED
from sa_arm.errors import InvalidCommandError
from sa_arm.geometry import scene_sdf
from sa_arm.scene import Box, Disc, Scene, sample_scene
from sa_arm.worlds.base import Outcome, Phase, World
from sa_arm.worlds.planar import GRASP_STEPS, PlanarWorld, PlanarWorldBatch


def simple_scene(obstacles=(), target=0):
    return Scene(
        objects=np.array([[0.1, 0.3], [0.2, 0.3], [0.3, 0.3], [0.35, 0.2]]),
        object_sides=np.full(4, 0.04),
        target=target,
        place=np.array([0.3, 0.08]),
        start=np.array([0.1, 0.05]),
        obstacles=obstacles,
    )


def test_planar_world_is_a_world():
    assert isinstance(PlanarWorld(), World)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(-5, 5), st.floats(-5, 5)), min_size=5, max_size=40))
def test_speed_and_acceleration_limits(commands):
    world = PlanarWorldBatch([simple_scene()])
    v_prev = world.velocity.copy()
    for cx, cy in commands:
        world.step(np.array([[cx, cy]]), np.array([False]))
        v = world.velocity
        assert np.linalg.norm(v) <= MAX_SPEED + 1e-12
        if not world.contact[0] and np.all(world.position > 0) and np.all(world.position < 0.4):
            assert np.linalg.norm(v - v_prev) <= MAX_ACCEL * DT + 1e-12
        v_prev = v.copy()


@settings(max_examples=60, deadline=None)
@given(
    st.floats(0.01, 0.39),
    st.floats(0.01, 0.39),
    st.floats(-np.pi, np.pi),
    st.floats(1, 1e6),
    st.booleans(),
    st.floats(0.002, 0.05),
)
def test_no_tunnelling_at_any_speed(x, y, heading, speed, box, thickness):
    # A thin wall across the middle; the command may be absurdly fast.
    obstacle = Box((0.2, 0.2), (0.15, thickness / 2)) if box else Disc((0.2, 0.2), thickness)
    scene = simple_scene(obstacles=(obstacle,))
    world = PlanarWorldBatch([scene])
    if scene_sdf(np.array([x, y]), scene.obstacle_array()) <= 0:
        return
    world.position[:] = [x, y]
    cmd = speed * np.array([[np.cos(heading), np.sin(heading)]])
    for _ in range(30):
        before = world.position.copy()
        world.step(cmd, np.array([False]))
        after = world.position
        s = np.linspace(0, 1, 401)[:, None]
        path = before + s * (after - before)
        assert scene_sdf(path, scene.obstacle_array()).min() > 0


def test_contact_stops_motion():
    scene = simple_scene(obstacles=(Box((0.1, 0.15), (0.05, 0.01)),))
    world = PlanarWorldBatch([scene])
    for _ in range(40):
        world.step(np.array([[0.0, MAX_SPEED]]), np.array([False]))
    assert world.position[0, 1] < 0.14
    assert np.allclose(world.velocity, 0.0)


def drive_to(world, goal, steps=200):
    for _ in range(steps):
        cmd = np.clip((goal - world.position) * 4.0, -0.2, 0.2)
        world.step(cmd, np.array([False]))
    return world


def test_pick_and_place_phases():
    scene = simple_scene(target=1)
    world = drive_to(PlanarWorldBatch([scene]), scene.objects[1])
    world.step(np.zeros((1, 2)), np.array([True]))
    assert world.phase[0] == Phase.GRASP and world.held[0] == 1
    for _ in range(GRASP_STEPS):
        world.step(np.zeros((1, 2)), np.array([False]))
    assert world.phase[0] == Phase.CARRY
    drive_to(world, scene.place)
    np.testing.assert_allclose(world.objects[0, 1], world.position[0])
    world.step(np.zeros((1, 2)), np.array([True]))
    assert world.phase[0] == Phase.PLACE
    for _ in range(GRASP_STEPS):
        world.step(np.zeros((1, 2)), np.array([False]))
    assert world.done[0] and world.outcome[0] == Outcome.SUCCESS


@pytest.mark.parametrize(
    ("start", "command", "normal"),
    [
        ((0.2, 0.03), (0.1, -0.2), 1),  # y = 0 edge
        ((0.2, 0.37), (-0.1, 0.2), 1),  # y = 0.4 edge
        ((0.03, 0.2), (-0.2, 0.1), 0),  # x = 0 edge
        ((0.37, 0.2), (0.2, -0.1), 0),  # x = 0.4 edge
    ],
)
def test_workspace_edge_stops_the_normal_velocity_component(start, command, normal):
    """Module docstring: "The workspace edge stops the normal velocity component". Pushing
    into an edge of the 0.4 m x 0.4 m workspace for 20 steps leaves the gripper on the edge
    with a zero normal velocity, while the tangential component follows the command (the
    first-order response has closed all but a negligible part of the error)."""
    world = PlanarWorldBatch([simple_scene()])
    world.position[:] = start
    for _ in range(20):
        world.step(np.array([command]), np.array([False]))
    edge = 0.0 if command[normal] < 0 else 0.4
    assert world.position[0, normal] == edge
    assert world.velocity[0, normal] == 0.0
    assert world.velocity[0, 1 - normal] == pytest.approx(command[1 - normal], abs=1e-3)


def test_grasp_and_place_last_grasp_duration():
    """GRASP_DURATION = 0.2 s = 4 steps of DT = 0.05 s, counting the step of the press: the
    phase is GRASP (then PLACE) after the press and the next 2 steps, and CARRY (then SUCCESS)
    after the 4th."""
    assert GRASP_STEPS == 4  # 0.2 / 0.05
    scene = simple_scene(target=1)
    world = PlanarWorldBatch([scene])
    world.position[:] = scene.objects[1]  # at rest over the target
    still, press = np.zeros((1, 2)), np.array([True])
    held = []  # held_by_primitive after each step: the press step and the next 3 are holds
    world.step(still, press)
    held.append(bool(world.held_by_primitive[0]))
    for _ in range(2):
        assert world.phase[0] == Phase.GRASP
        world.step(still, ~press)
        held.append(bool(world.held_by_primitive[0]))
    assert world.phase[0] == Phase.GRASP
    world.step(still, ~press)
    held.append(bool(world.held_by_primitive[0]))
    assert world.phase[0] == Phase.CARRY
    assert held == [True] * 4
    world.step(np.array([[0.01, 0.0]]), ~press)
    assert not world.held_by_primitive[0]
    drive_to(world, scene.place)
    world.step(still, press)
    assert world.held_by_primitive[0]
    for _ in range(2):
        assert world.phase[0] == Phase.PLACE and not world.done[0]
        world.step(still, ~press)
        assert world.held_by_primitive[0]
    assert world.phase[0] == Phase.PLACE and not world.done[0]
    world.step(still, ~press)
    assert world.held_by_primitive[0]
    assert world.done[0] and world.outcome[0] == Outcome.SUCCESS


def test_grasp_out_of_reach_does_nothing_and_wrong_object_fails():
    scene = simple_scene(target=1)
    world = PlanarWorldBatch([scene])
    world.step(np.zeros((1, 2)), np.array([True]))
    assert world.phase[0] == Phase.REACH
    drive_to(world, scene.objects[0])
    world.step(np.zeros((1, 2)), np.array([True]))
    assert world.done[0] and world.outcome[0] == Outcome.WRONG_OBJECT


def test_release_outside_place_drops():
    scene = simple_scene(target=0)
    world = drive_to(PlanarWorldBatch([scene]), scene.objects[0])
    world.step(np.zeros((1, 2)), np.array([True]))
    for _ in range(GRASP_STEPS + 1):
        world.step(np.zeros((1, 2)), np.array([False]))
    world.step(np.zeros((1, 2)), np.array([True]))
    assert world.outcome[0] == Outcome.DROPPED


def test_timeout():
    world = PlanarWorldBatch([simple_scene()], max_steps=10)
    for _ in range(10):
        world.step(np.zeros((1, 2)), np.array([False]))
    assert world.outcome[0] == Outcome.TIMEOUT


def test_batched_equals_single():
    scenes = [sample_scene("obstacles", s) for s in range(8)]
    rng = np.random.default_rng(0)
    cmds = rng.uniform(-0.4, 0.4, (50, 8, 2))
    batch = PlanarWorldBatch(scenes)
    singles = [PlanarWorld() for _ in scenes]
    for w, s in zip(singles, scenes):
        w.reset(s)
    for t in range(50):
        batch.step(cmds[t], np.zeros(8, dtype=bool))
        for i, w in enumerate(singles):
            r = w.step(cmds[t, i], False)
            np.testing.assert_array_equal(r.view.position, batch.position[i])


def test_bad_commands_are_rejected_without_corrupting_the_batch():
    world = PlanarWorldBatch([simple_scene(), simple_scene()])
    world.step(np.full((2, 2), 0.1), np.zeros(2, dtype=bool))
    before = world.position.copy()
    with pytest.raises(InvalidCommandError, match="a_s"):
        world.step(np.array([[np.nan, 0.0], [0.1, 0.1]]), np.zeros(2, dtype=bool))
    with pytest.raises(InvalidCommandError, match="shape"):
        world.step(np.zeros((3, 2)), np.zeros(2, dtype=bool))
    np.testing.assert_array_equal(world.position, before)
    single = PlanarWorld()
    single.reset(simple_scene())
    with pytest.raises(InvalidCommandError, match="a_s"):
        single.step(np.array([np.inf, 0.0]), False)


def test_gym_env_registered():
    import gymnasium as gym

    import sa_arm  # noqa: F401  (registers the environments)

    env = gym.make("sa_arm/PlanarPickPlace-v0")
    obs, _ = env.reset(seed=1)
    obs2, _ = env.reset(seed=1)
    np.testing.assert_array_equal(obs, obs2)
    obs, reward, _terminated, _truncated, _info = env.step(
        np.array([0.1, 0.0, 0.0], dtype=np.float32)
    )
    assert obs.shape == env.observation_space.shape and reward == 0.0


@pytest.mark.parametrize("env_id", ["sa_arm/PlanarPickPlace-v0", "sa_arm/BaxterPickPlace-v0"])
def test_gym_make_takes_render_mode_none_and_names_the_others(env_id):
    """gymnasium passes ``render_mode`` to every environment it makes: ``None`` is accepted
    (``env.render_mode``), another one is refused by name (before, a TypeError on the keyword)."""
    import warnings

    import gymnasium as gym

    import sa_arm  # noqa: F401

    env = gym.make(env_id, render_mode=None)
    assert env.unwrapped.render_mode is None
    env.close()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # gymnasium's own warning of an unlisted mode
        with pytest.raises(ValueError, match="render_mode 'rgb_array': these environments do not"):
            gym.make(env_id, render_mode="rgb_array")


def test_gym_observation_layout_is_the_documented_one():
    """``flatten_view``: position (2), velocity (2), time (1), phase (1), held (1), objects
    (x, y, side) x 4, place (x, y, r), obstacles (3 x 6), start (2), float32. The values of a
    known scene at reset, and after one step of vx = 0.1 m/s from rest: the first-order response
    closes 1 - exp(-DT / 0.08) of the error (below the acceleration limit), the gripper moves by
    v DT."""
    import gymnasium as gym

    import sa_arm  # noqa: F401  (registers the environments)

    scene = simple_scene(obstacles=(Box((0.1, 0.15), (0.05, 0.01)),), target=1)
    env = gym.make("sa_arm/PlanarPickPlace-v0").unwrapped
    obs, _ = env.reset(options={"scene": scene})
    assert obs.dtype == np.float32 and obs.shape == (42,)
    f32 = np.float32
    want = [0.1, 0.05, 0, 0, 0, 0, -1]  # position, velocity, time, phase REACH, nothing held
    want += [0.1, 0.3, 0.04, 0.2, 0.3, 0.04, 0.3, 0.3, 0.04, 0.35, 0.2, 0.04]  # objects
    want += [0.3, 0.08, 0.03]  # place and its radius
    want += [1, 1, 0.1, 0.15, 0.05, 0.01] + [0] * 12  # one box, two empty slots
    want += [0.1, 0.05]  # start
    np.testing.assert_array_equal(obs, np.array(want, dtype=f32))
    obs, *_ = env.step(np.array([0.1, 0.0, 0.0], dtype=np.float32))
    vx = 0.1 * (1 - np.exp(-DT / 0.08))
    np.testing.assert_allclose(obs[:5], [0.1 + vx * DT, 0.05, vx, 0, DT], rtol=1e-6, atol=1e-7)


@pytest.mark.parametrize(
    ("action", "message"),
    [
        (np.zeros(5), r"expected shape \(3,\), got \(5,\)"),
        (np.zeros(2), r"expected shape \(3,\), got \(2,\)"),
        (np.zeros((1, 3)), r"expected shape \(3,\), got \(1, 3\)"),
        (np.array([np.nan, 0.0, 0.0]), "NaN or inf"),
        ("fast", "not numeric"),
    ],
)
def test_gym_env_refuses_malformed_actions_without_stepping(action, message):
    import gymnasium as gym

    import sa_arm  # noqa: F401  (registers the environments)

    env = gym.make("sa_arm/PlanarPickPlace-v0").unwrapped
    obs, _ = env.reset(seed=1)
    with pytest.raises(InvalidCommandError, match=r"action \[vx, vy, grasp\].*" + message):
        env.step(action)
    after, *_ = env.step(np.zeros(3))  # the world did not move on the refused action
    np.testing.assert_array_equal(after[:2], obs[:2])


def test_gym_env_pays_the_success_reward_once_and_warns_on_steps_after_the_end():
    import gymnasium as gym

    import sa_arm  # noqa: F401  (registers the environments)

    scene = simple_scene(target=1)
    env = gym.make("sa_arm/PlanarPickPlace-v0").unwrapped
    obs, _ = env.reset(options={"scene": scene})
    rewards = []
    for _ in range(600):  # press on arrival at the object, then at the place location
        phase = Phase(int(obs[5]))
        goal = scene.objects[1] if phase == Phase.REACH else scene.place
        cmd = np.clip((goal - obs[:2]) * 4.0, -0.2, 0.2)
        arrived = np.linalg.norm(goal - obs[:2]) < 1e-3 and phase in (Phase.REACH, Phase.CARRY)
        obs, reward, terminated, truncated, info = env.step(np.array([*cmd, float(arrived)]))
        rewards.append(reward)
        if terminated or truncated:
            break
    assert info["outcome"] == "success" and terminated and not truncated
    assert rewards[-1] == 1.0 and sum(rewards) == 1.0
    with pytest.warns(UserWarning, match=r"step\(\) called after the episode ended"):
        again = env.step(np.array([0.2, 0.2, 1.0]))
    np.testing.assert_array_equal(again[0], obs)  # the world did not move
    assert again[1:4] == (0.0, True, False) and again[4]["outcome"] == "success"
    obs, _ = env.reset(options={"scene": scene})  # a new episode pays again
    assert env.step(np.zeros(3))[1] == 0.0


def _carry_then_place():
    """Two rows: B grasps at once, carries toward a nearby place location and presses there
    while still moving; A presses grasp on its own object on that same step (``delay_a``)."""
    objects = np.array([[0.1, 0.1], [0.3, 0.3], [0.1, 0.3], [0.3, 0.1]])
    a = Scene(objects, np.full(4, 0.04), 0, np.array([0.3, 0.3]), objects[0].copy())
    b = Scene(objects, np.full(4, 0.04), 0, np.array([0.16, 0.1]), objects[0].copy())
    return a, b


def test_an_episode_does_not_depend_on_the_others_in_its_batch():
    a, b = _carry_then_place()
    moves = np.array([0.3, 0.0])

    def run(scenes, press_a_at):
        world = PlanarWorldBatch(scenes)
        track, t = [], 0
        while not world.done[-1] and t < 200:
            carry = world.phase[-1] == Phase.CARRY
            in_zone = np.linalg.norm(world.position[-1] - b.place) <= b.place_radius
            press_b = bool(t == 0 or (carry and in_zone))
            cmd = np.zeros((len(scenes), 2))
            cmd[-1] = moves if carry else 0.0
            press = np.zeros(len(scenes), dtype=bool)
            press[-1] = press_b
            if len(scenes) == 2:
                press[0] = t == press_a_at
            world.step(cmd, press)
            track.append(world.position[-1].copy())
            t += 1
        return np.array(track)

    alone = run([b], -1)
    # the step on which B presses in the place zone, found alone
    place_step = next(i for i, p in enumerate(alone) if np.linalg.norm(p - b.place) <= 0.03) + 1
    together = run([a, b], place_step)  # A's reach press coincides with B's place press
    np.testing.assert_array_equal(together, alone)


def test_a_time_limit_below_one_step_is_refused() -> None:
    import pytest

    from sa_arm.scene import sample_scene
    from sa_arm.worlds.planar import PlanarWorld, PlanarWorldBatch

    for bad in (0, -5):
        with pytest.raises(ValueError, match=f"max_steps: expected at least 1, got {bad}"):
            PlanarWorldBatch([sample_scene("open", 0)], max_steps=bad)
        with pytest.raises(ValueError, match="max_steps: expected at least 1"):
            PlanarWorld(max_steps=bad)


@pytest.mark.parametrize("make", [PlanarWorld, "arm"])
def test_a_world_refuses_a_scene_that_is_not_one_and_a_grasp_of_many_values(make):
    """``reset("open")`` was an AttributeError; an array grasp numpy's ambiguous truth value."""
    if make == "arm":
        from sa_arm.worlds.arm.world import ArmWorld

        make = ArmWorld
    world = make()
    for bad in ("open", sample_scene("open", 0).to_dict(), None):
        with pytest.raises(TypeError, match=r"scene: expected a sa_arm.scene.Scene, got "):
            world.reset(bad)
    world.reset(sample_scene("open", 0))
    with pytest.raises(InvalidCommandError, match=r"grasp: expected one bool, got ndarray of sh"):
        world.step(np.zeros(2), np.array([True, False]))
    with pytest.raises(InvalidCommandError, match=r"grasp: expected one bool, got str"):
        world.step(np.zeros(2), "False")
    assert world.step(np.zeros(2), np.bool_(False)).done is False  # numpy bools are bools
    with pytest.raises(TypeError, match=r"scene: expected a sa_arm.scene.Scene, got dict"):
        PlanarWorldBatch([sample_scene("open", 0).to_dict()])


def test_a_reader_of_the_view_cannot_change_the_scene_the_world_and_networks_see():
    """The scene's fixed arrays are shared by every view (no copy per step): writing into them,
    batched or through ``row``, is an error, and the world's obstacles stay as they were."""
    scene = sample_scene("obstacles", 3)
    world = PlanarWorldBatch([scene])
    before = scene.obstacle_array().copy()
    view = world.view()
    fixed = ("obstacles", "place", "object_sides", "start")
    for arrays, names in ((view, (*fixed, "place_radius")), (view.row(0), fixed)):
        for name in names:  # (a row's place_radius is a scalar, a copy)
            with pytest.raises(ValueError, match="read-only"):
                getattr(arrays, name)[...] = 0.0
    np.testing.assert_array_equal(world.view().obstacles[0], before)
    view.objects[0, 0] = 9.0  # the state's arrays are the view's own copies
    assert world.objects[0, 0, 0] != 9.0


@pytest.mark.parametrize("env_id", ["sa_arm/PlanarPickPlace-v0", "sa_arm/BaxterPickPlace-v0"])
def test_gym_render_without_a_render_mode_returns_none_as_gymnasiums_own_envs_do(env_id):
    """gymnasium's CartPole made without a render mode returns None from ``render()`` (with a
    warning); these environments did the same nothing as a bare ``NotImplementedError()``."""
    import gymnasium as gym

    import sa_arm  # noqa: F401

    reference = gym.make("CartPole-v1")
    reference.reset(seed=0)
    with pytest.warns(UserWarning, match="without specifying any render mode"):
        assert reference.render() is None
    env = gym.make(env_id)
    env.reset(seed=0)
    with pytest.warns(UserWarning, match=r"render\(\): these environments do not render"):
        assert env.render() is None
    with pytest.warns(UserWarning, match="do not render"):
        assert env.unwrapped.render() is None
    env.close()
