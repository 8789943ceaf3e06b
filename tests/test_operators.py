import numpy as np
import pytest
from scipy import stats

from sa_arm.constants import MAX_SPEED
from sa_arm.errors import UnknownNameError
from sa_arm.operators.base import Operator, OperatorCommand
from sa_arm.operators.corruptions import Laggy, Noisy
from sa_arm.operators.params import PARAMETER_RANGES
from sa_arm.operators.participant import SimulatedParticipants
from sa_arm.operators.population import participant, participants, population
from sa_arm.scene import sample_scene, sample_scenes
from sa_arm.worlds.base import Outcome
from sa_arm.worlds.planar import PlanarWorldBatch


def run(ops, scenes, seeds):
    world = PlanarWorldBatch(scenes)
    ops.reset(scenes, seeds)
    view = world.view()
    trace = [view.position]
    commands = []
    while not world.done.all():
        a, g = ops.act(view)
        commands.append(a)
        view, _, _ = world.step(a, g)
        trace.append(view.position)
    return world, np.array(trace), np.array(commands)


def test_population_is_reproducible_distinct_and_in_range():
    a, b = population(10, 3), population(10, 3)
    assert a == b
    assert len({p.reaction_time for p in a}) == 10
    for p in a:
        p.validate()
    train, held = participants("train"), participants("heldout")
    assert len(train) == 19
    assert not {p.name for p in train} & {p.name for p in held}
    assert participant("H03") == held[2]
    with pytest.raises(UnknownNameError, match="heldout"):
        participants("test")
    assert set(PARAMETER_RANGES) <= set(a[0].to_dict())


def test_participants_complete_direct_control_and_are_deterministic():
    scenes = sample_scenes("open", 12, 4)
    people = participants("train")[:12]
    w1, tr1, _ = run(SimulatedParticipants(people), scenes, list(range(12)))
    assert (w1.outcome == Outcome.SUCCESS).mean() >= 11 / 12
    # Bit-identical in another batch composition.
    _w2, tr2, _ = run(SimulatedParticipants(people[3:5]), scenes[3:5], [3, 4])
    np.testing.assert_array_equal(tr1[: tr2.shape[0], 3:5], tr2)


def test_submovements_have_bell_shaped_speed():
    # One participant without heading noise, free space: the first reach's speed profile rises
    # and falls once around a single peak (a minimum-jerk-like bell).
    scene = sample_scene("open", 2)
    p = participants("train")[0]
    ops = SimulatedParticipants([p])
    _world, _trace, cmds = run(ops, [scene], [0])
    speed = np.linalg.norm(cmds[:, 0], axis=-1)
    moving = np.flatnonzero(speed > 0.02)
    first = moving[: np.argmax(np.diff(moving) > 1) + 1] if np.any(np.diff(moving) > 1) else moving
    profile = speed[first]
    peak = np.argmax(profile)
    assert 0 < peak < len(profile) - 1
    assert profile.max() <= MAX_SPEED + 1e-12
    # Unimodal: rises to the peak and falls after it (up to heading-noise wobble).
    assert np.all(np.diff(profile[: peak + 1]) > -0.01)
    assert np.all(np.diff(profile[peak:]) < 0.01)


def test_person_steers_back_against_a_drifting_gripper():
    # The assistance rotates every command by 30 degrees: the person's feedback steering must
    # still bring the gripper to the target (fighting the controller), unlike open loop.
    scenes = sample_scenes("open", 8, 9)
    people = participants("train")[:8]
    ops = SimulatedParticipants(people)
    world = PlanarWorldBatch(scenes)
    ops.reset(scenes, list(range(8)))
    view = world.view()
    c, s = np.cos(0.5), np.sin(0.5)
    while not world.done.all():
        a, g = ops.act(view)
        a = np.stack([c * a[:, 0] - s * a[:, 1], s * a[:, 0] + c * a[:, 1]], axis=-1)
        view, _, _ = world.step(a, g)
    assert (world.outcome == Outcome.SUCCESS).mean() >= 7 / 8


class StraightLine:
    """A user's own operator: a straight proportional reach, the documented protocol."""

    def __init__(self, seed: int) -> None:
        self.seed = seed

    def reset(self, scene):
        self.scene = scene

    def act(self, view):
        goal = self.scene.place if view.phase >= 2 else self.scene.target_position
        d = goal - view.position
        near = np.linalg.norm(d) < 0.008
        return OperatorCommand(np.clip(3 * d, -0.2, 0.2), bool(near))


class Proportional(StraightLine):
    """A proportional reach with gain ``4 / s``, commanding up to ~1.6 m/s far from the goal;
    ``Capped`` scales the same command down to MAX_SPEED itself."""

    capped = False

    def act(self, view):
        goal = self.scene.place if view.phase >= 2 else self.scene.target_position
        d = goal - view.position
        v = 4.0 * d
        speed = float(np.linalg.norm(v))
        if self.capped and speed > MAX_SPEED:
            v = v * (MAX_SPEED / speed)
        return OperatorCommand(v, bool(np.linalg.norm(d) < 0.008))


class Capped(Proportional):
    capped = True


def test_custom_operator_satisfies_protocol():
    assert isinstance(StraightLine(0), Operator)


@pytest.mark.parametrize("cls", [Laggy, Noisy])
def test_corruptions(cls):
    scenes = sample_scenes("open", 8, 1)
    people = participants("train")[:8]
    base = SimulatedParticipants(people)
    ops = cls(base, 1.0 if cls is Laggy else 0.5)
    world = PlanarWorldBatch(scenes)
    ops.reset(scenes, list(range(8)))
    view = world.view()
    cmds = []
    for _ in range(40):
        a, g = ops.act(view)
        cmds.append(a.copy())
        view, _, _ = world.step(a, g)
    cmds = np.array(cmds)
    if cls is Laggy:  # probability 1: the very first command is repeated forever
        assert np.all(cmds == cmds[0])
    else:
        assert np.all(np.linalg.norm(cmds, axis=-1) <= MAX_SPEED + 1e-12)
    with pytest.raises(ValueError, match=r"probability must be in \[0, 1\], got 1.5"):
        cls(base, 1.5)


class _Ramp:
    """An inner operator whose command differs on every step and row: ``(0.001 (t + 1) + 0.1 i,
    0)`` [m/s] on step ``t`` of row ``i`` (it ignores the view)."""

    def reset(self, scenes, seeds):
        self.n, self.t = len(seeds), 0

    def act(self, view):
        self.t += 1
        vel = np.zeros((self.n, 2))
        vel[:, 0] = 0.001 * self.t + 0.1 * np.arange(self.n)
        return vel, np.zeros(self.n, dtype=bool)


def test_noisy_random_command_is_uniform_in_direction_and_speed():
    """The documented random command: a uniformly random direction at a speed uniform in
    [0, MAX_SPEED], the two independent. At probability 1 every output is one; 16 x 300 of
    them pass Kolmogorov-Smirnov tests against U(0, 1) of angle / 2 pi and speed / MAX_SPEED,
    and the angle and speed are uncorrelated (fixed seeds: deterministic, no flakes)."""
    n, steps = 16, 300
    ops = Noisy(_Ramp(), 1.0)
    ops.reset([None] * n, list(range(100, 100 + n)))
    cmds = np.concatenate([ops.act(None)[0] for _ in range(steps)])
    angle = np.mod(np.arctan2(cmds[:, 1], cmds[:, 0]), 2 * np.pi) / (2 * np.pi)
    speed = np.linalg.norm(cmds, axis=-1) / MAX_SPEED
    assert speed.max() <= 1.0 + 1e-12
    assert stats.kstest(angle, "uniform").pvalue > 1e-3
    assert stats.kstest(speed, "uniform").pvalue > 1e-3
    assert abs(np.corrcoef(angle, speed)[0, 1]) < 0.05
    # moments (standard errors ~0.01 and ~0.0015): a direction uniform over the whole circle
    assert abs(np.mean(np.sin(2 * np.pi * angle))) < 0.05
    assert abs(np.mean(np.cos(2 * np.pi * angle))) < 0.05
    assert abs(np.mean(speed * MAX_SPEED) - MAX_SPEED / 2) < 0.01


def test_laggy_and_noisy_corrupt_the_same_steps_of_the_same_seeds():
    """Common random numbers (module docstring: one stream ``default_rng([seed, STREAM])`` for
    both kinds): at the same probability and seeds, the steps where laggy's output differs from
    the person's own command are exactly those where noisy's does. The inner command changes on
    every step, so each corrupted step shows."""
    n, steps, p = 6, 200, 0.3
    seeds = list(range(40, 40 + n))
    laggy, noisy, own = Laggy(_Ramp(), p), Noisy(_Ramp(), p), _Ramp()
    for op in (laggy, noisy, own):
        op.reset([None] * n, seeds)
    hit_l, hit_n = [], []
    for _ in range(steps):
        o = own.act(None)[0]
        hit_l.append(np.any(laggy.act(None)[0] != o, axis=-1))
        hit_n.append(np.any(noisy.act(None)[0] != o, axis=-1))
    hit_l, hit_n = np.array(hit_l), np.array(hit_n)
    assert abs(hit_l.mean() - p) < 0.05  # 1,200 steps: binomial error ~0.013
    np.testing.assert_array_equal(hit_l, hit_n)


@pytest.mark.parametrize(("cls", "p"), [(Laggy, 0.3), (Noisy, 0.3)])
def test_corruptions_corrupt_the_documented_fraction_of_commands(cls, p):
    """With probability p per step: laggy repeats its previous output, noisy replaces the
    command by a random one. An uncorrupted twin of the same people and seeds, shown the same
    views, gives the person's own command, so the corrupted steps can be counted."""
    n, steps = 16, 150
    scenes = sample_scenes("open", n, 2)
    people = participants("train")[:n]
    ops, twin = cls(SimulatedParticipants(people), p), SimulatedParticipants(people)
    ops.reset(scenes, list(range(n)))
    twin.reset(scenes, list(range(n)))
    world = PlanarWorldBatch(scenes)
    view = world.view()
    corrupted, prev = [], None
    for _ in range(steps):
        a, g = ops.act(view)
        own, _ = twin.act(view)
        moving = np.linalg.norm(own, axis=-1) > 1e-6
        if cls is Laggy and prev is not None:
            # a repeat of the previous output where the person's command changed
            changed = moving & np.any(own != prev, axis=-1)
            corrupted += list(np.all(a == prev, axis=-1)[changed])
        elif cls is Noisy:
            corrupted += list(np.any(a != own, axis=-1)[moving])
        prev = a.copy()
        view, _, _ = world.step(a, g)
    frac = float(np.mean(corrupted))
    # binomial sampling error of ~2,000 steps is ~0.01
    assert len(corrupted) > 1000 and abs(frac - p) < 0.05, (len(corrupted), frac)


def test_stacked_corruptions_draw_from_separate_streams():
    """laggy and noisy share one key (common random numbers across runs), so a stack of the
    two must not: on the same seeds the two layers' uniforms differ."""
    from sa_arm.operators.corruptions import STREAM, corrupt

    scenes = sample_scenes("open", 3, 1)
    base = SimulatedParticipants(participants("train")[:3])
    laggy = corrupt(base, "laggy:0.3")
    stack = corrupt(laggy, "noisy:0.3")
    stack.reset(scenes, [5, 6, 7])
    assert (laggy.depth, stack.depth) == (0, 1)
    # the inner layer keeps the single-corruption stream
    assert np.array_equal(laggy.u[0], np.random.default_rng([5, STREAM]).random(laggy.u[0].shape))
    assert np.abs(stack.u - laggy.u).max() > 0.1


def test_single_episode_participant_matches_the_batch():
    from sa_arm.operators.participant import SimulatedParticipant
    from sa_arm.worlds.planar import PlanarWorld

    scene = sample_scene("obstacles", 21)
    p = participants("heldout")[4]
    single = SimulatedParticipant(p, seed=77)
    assert isinstance(single, Operator)
    world = PlanarWorld()
    view = world.reset(scene)
    single.reset(scene)
    positions = []
    for _ in range(60):
        cmd = single.act(view)
        result = world.step(cmd.velocity, cmd.grasp)
        view = result.view
        positions.append(view.position)
    _, trace, _ = run(SimulatedParticipants([p]), [scene], [77])
    np.testing.assert_array_equal(np.array(positions), trace[1:61, 0])


@pytest.mark.parametrize(
    ("operator", "message"),
    [
        ({"corruption": "laggy:2"}, r"laggy: probability must be in \[0, 1\], got 2.0"),
        ({"corruption": "noisy:nan"}, r"noisy: probability must be in \[0, 1\], got nan"),
        ({"corruption": "laggy"}, "expected 'laggy:PROBABILITY'"),
        ({"corruption": "sticky:0.1"}, "unknown corruption 'sticky'"),
        ({"factory": "no_such_module_here:make"}, "cannot load"),
        ({"factory": "sa_arm.constants"}, "expected 'module:factory'"),
    ],
)
def test_a_bad_operator_spec_fails_when_the_jobs_are_made(operator, message):
    # before any episode runs (and before a worker process is started)
    from sa_arm.rollout import OperatorSpec, make_jobs
    from sa_arm.study import episode_specs

    specs = episode_specs(sample_scenes("open", 2, 0), 2, 0)
    with pytest.raises(ValueError, match=message):
        make_jobs("planar", "direct", specs, OperatorSpec(**operator))


def test_a_collection_by_a_plugged_in_operator_names_no_participant_split(tmp_path):
    """``collect --operator`` records the operator, not the default ``train`` split it did not
    use; a participants' collection records its split."""
    from sa_arm.data.reader import EpisodeFile
    from sa_arm.study import CollectConfig, collect

    runs = {"pursuit": "sa_arm.operators.pursuit:factory", "people": None}
    for name, spec in runs.items():
        out = str(tmp_path / f"{name}.h5")
        collect(CollectConfig(out=out, episodes=1, backend="serial", operator=spec), progress=False)
        with EpisodeFile(out) as f:
            env = f.env_args
        assert env["operator"] == spec
        assert env["participants"] == (None if spec else "train")
