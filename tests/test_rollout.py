import json
import sys

import numpy as np
import pytest

from sa_arm.errors import InvalidCommandError, UnknownNameError
from sa_arm.modes import check_mode
from sa_arm.rollout import EpisodeSpec, OperatorSpec, episode_seed, make_jobs, run_rollouts
from sa_arm.scene import sample_scenes
from sa_arm.study import episode_specs

sys.path.insert(0, __file__.rsplit("/", 1)[0])


def specs(n=12, family="open"):
    return episode_specs(sample_scenes(family, n, 2), n, 0, "train")


def same(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert x.attrs == y.attrs
        for k in x.steps:
            np.testing.assert_array_equal(x.steps[k], y.steps[k])


def test_direct_rollout_records_every_field():
    res = run_rollouts(make_jobs("planar", "direct", specs(4)), backend="serial", progress=False)
    ep = res[0]
    n = ep.attrs["num_samples"]
    for k in ("time", "position", "a_u", "a_s", "alpha", "grasp", "phase", "goal_position"):
        assert len(ep.steps[k]) == n
    np.testing.assert_array_equal(ep.steps["a_u"], ep.steps["a_s"])
    assert ep.attrs["success"]


def test_process_pool_equals_serial():
    jobs = make_jobs("planar", "direct", specs(24), chunk_size=8)
    same(
        run_rollouts(jobs, backend="serial", progress=False),
        run_rollouts(jobs, backend="process", workers=2, progress=False),
    )


_RAY_CHECK = """
import sys
sys.path.insert(0, {tests!r})
from test_rollout import make_jobs, run_rollouts, same, specs
jobs = make_jobs("planar", "direct", specs(16), chunk_size=8)
same(
    run_rollouts(jobs, backend="process", workers=2, progress=False),
    run_rollouts(jobs, backend="ray", workers=2, progress=False),
)
print("same")
"""


@pytest.mark.slow
def test_ray_equals_process_pool():
    """In its own interpreter, so the test process never hosts a Ray driver: running this
    test in-process before the browser replay test reproduced headless chromium's hang there
    (the hang also occurs without it; see ``tests/test_viz_replay.py``)."""
    import subprocess

    pytest.importorskip("ray")
    tests = __file__.rsplit("/", 1)[0]
    done = subprocess.run(
        [sys.executable, "-c", _RAY_CHECK.format(tests=tests)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0 and done.stdout.strip().endswith("same"), done.stderr[-2000:]


def test_custom_operator_plugin_runs():
    op = OperatorSpec(factory="test_operators:StraightLine")
    res = run_rollouts(
        make_jobs("planar", "direct", specs(4), op), backend="serial", progress=False
    )
    assert all(r.attrs["success"] for r in res)


def test_a_command_above_max_speed_is_one_at_max_speed_for_the_assistance_too():
    """The world moves the gripper at most MAX_SPEED whatever the command; the networks and
    the blend must see the same: an operator commanding up to ~1.6 m/s gives the same episodes
    as its own twin that caps at MAX_SPEED, in a linear mode where (1 - alpha) a_u would
    otherwise outweigh a_r, and its recorded a_u never exceeds MAX_SPEED."""
    from sa_arm.constants import MAX_SPEED

    runs = []
    for name in ("Proportional", "Capped"):
        op = OperatorSpec(factory=f"test_operators:{name}")
        jobs = make_jobs("planar", "linear-aggressive", specs(3), op)
        runs.append(run_rollouts(jobs, backend="serial", progress=False))
    fast, capped = runs
    assert max(np.linalg.norm(r.steps["a_u"], axis=1).max() for r in fast) <= MAX_SPEED + 1e-12
    for a, b in zip(fast, capped):
        np.testing.assert_allclose(a.steps["a_s"], b.steps["a_s"], atol=1e-12)
        np.testing.assert_allclose(a.steps["alpha"], b.steps["alpha"], atol=1e-9)
        assert a.attrs["completion_time"] == b.attrs["completion_time"]


def test_bad_operator_output_is_named():
    op = OperatorSpec(factory="_bad_operator:factory")
    with pytest.raises(InvalidCommandError, match="a_u"):
        run_rollouts(make_jobs("planar", "direct", specs(2), op), backend="serial", progress=False)


@pytest.mark.parametrize(
    ("factory", "message"),
    [
        ("returns_none", r"returned NoneType, which lacks reset\(\) and act\(\)"),
        ("no_reset", r"returned NoReset, which lacks reset\(\);"),
    ],
)
def test_a_factory_that_returns_no_operator_is_named(factory, message):
    from sa_arm.errors import OperatorError

    op = OperatorSpec(factory=f"_bad_operator:{factory}")
    with pytest.raises(OperatorError, match=f"_bad_operator:{factory}: the factory {message}"):
        run_rollouts(make_jobs("planar", "direct", specs(2), op), backend="serial", progress=False)


@pytest.mark.parametrize(
    ("factory", "message"),
    [
        ("act_none", r"a_u: Returns.act must return \(velocity, grasp\), got NoneType"),
        ("act_scalar", r"a_u: Returns.act must return \(velocity, grasp\), got float 0.3"),
        ("act_one_element", r"Returns.act must return \(velocity, grasp\), got tuple"),
        ("act_dict", r"Returns.act must return \(velocity, grasp\), got dict"),
        ("grasp_two", r"^grasp: expected one bool, got ndarray of shape \(2,\)"),
        ("grasp_text", r"^grasp: expected one bool, got str"),  # bool("False") is True
        ("bare_velocity", r"must return \(velocity, grasp\), got ndarray of shape \(2,\)"),
    ],
)
def test_a_malformed_operator_command_is_named(factory, message):
    """Not a (velocity, grasp) pair, or a grasp that is not one bool: named, not a crash."""
    op = OperatorSpec(factory=f"_bad_operator:{factory}")
    with pytest.raises(InvalidCommandError, match=message):
        run_rollouts(make_jobs("planar", "direct", specs(1), op), backend="serial", progress=False)


def test_a_factory_returning_a_class_or_a_describe_returning_a_list_is_named():
    from sa_arm.errors import OperatorError

    op = OperatorSpec(factory="_bad_operator:the_class")
    with pytest.raises(OperatorError, match=r"returned the class Returns, not an instance"):
        run_rollouts(make_jobs("planar", "direct", specs(1), op), backend="serial", progress=False)
    op = OperatorSpec(factory="_bad_operator:describe_list")
    with pytest.raises(OperatorError, match=r"Returns.describe\(\) returned a list; expected a"):
        run_rollouts(
            make_jobs("planar", "direct", specs(1), op, max_steps=3),
            backend="serial",
            progress=False,
        )


def test_a_factory_that_fails_is_named_with_its_seed():
    from sa_arm.errors import OperatorError

    op = OperatorSpec(factory="_bad_operator:no_seed")
    jobs = make_jobs("planar", "direct", specs(2), op)
    seed = jobs[0].episodes[0].seed
    with pytest.raises(OperatorError, match=rf"_bad_operator:no_seed: factory\({seed}\) failed: "):
        run_rollouts(jobs, backend="serial", progress=False)


def test_unknown_names():
    with pytest.raises(UnknownNameError, match="direct"):
        check_mode("telepathy")
    with pytest.raises(UnknownNameError, match="planar"):
        make_jobs("moon", "direct", specs(1))


def test_episode_seed_is_stable():
    assert episode_seed(0, 5) == episode_seed(0, 5) != episode_seed(0, 6)
    assert isinstance(EpisodeSpec(0, "{}", "T01", 1).seed, int)
    # the documented derivation: numpy's SeedSequence of (seed, i), first word, 31 bits
    word = np.random.SeedSequence([7, 123]).generate_state(1, dtype=np.uint32)[0]
    assert episode_seed(7, 123) == int(word) // 2 < 2**31


def test_episode_i_is_scene_i_mod_200_and_participant_i_mod_12():
    """As the README states: the same scenes, people and seeds for every mode."""
    from sa_arm.scene import evaluation_scenes
    from sa_arm.study import episode_specs

    scenes = evaluation_scenes("open")
    assert len(scenes) == 200
    run = episode_specs(scenes, 430, 3, "heldout")
    for i in (0, 11, 12, 199, 200, 213, 429):
        assert run[i].index == i
        assert run[i].scene_json == scenes[i % 200].to_json()
        assert run[i].participant == f"H{i % 12 + 1:02d}"
        assert run[i].seed == episode_seed(3, i)


def test_same_operator_plugin_runs_on_the_arm():
    pytest.importorskip("mujoco")
    op = OperatorSpec(factory="test_operators:StraightLine")
    jobs = make_jobs("arm", "direct", specs(1), op, max_steps=12)
    (res,) = run_rollouts(jobs, backend="serial", progress=False)
    assert res.attrs["world"] == "arm" and res.attrs["num_samples"] == 12
    assert res.steps["joint_q"].shape == (12, 7)
    # The arm moved the gripper the way the operator pushed it.
    moved = res.steps["position"][-1] - res.steps["position"][0]
    push = res.steps["a_u"][:-1].sum(axis=0)
    assert moved @ push > 0


def test_arm_world_options_reach_the_arm_world_only():
    """A jerk limit of 1 m/s^3 from rest bounds the distance covered along each axis in time T
    by j T^3 / 6 (ruckig limits each degree of freedom; the default limit covers ~10 times that)."""
    pytest.importorskip("mujoco")
    from sa_arm.constants import DT

    op = OperatorSpec(factory="test_operators:StraightLine")
    jobs = make_jobs(
        "arm", "direct", specs(1), op, max_steps=12, world_options={"ee_max_jerk": 1.0}
    )
    (res,) = run_rollouts(jobs, backend="serial", progress=False)
    p = res.steps["position"]
    elapsed = len(p) * DT  # the last record is at the start of the last step: a bound
    moved = float(np.abs(p[-1] - p[0]).max())
    assert 0.0 < moved <= 1.0 * elapsed**3 / 6 + 1e-3  # + tracking error
    with pytest.raises(ValueError, match="only the arm"):
        make_jobs("planar", "direct", specs(1), world_options={"ee_max_jerk": 1.0})


class _AlternatingGoal:
    """Direct control that reports g* = the target on even steps, another object on odd ones."""

    def __init__(self) -> None:
        from sa_arm.policy.base import Direct

        self.direct = Direct()

    def reset(self, obs, targets=None):
        self.targets = np.asarray(targets)
        self.t = 0

    def step(self, obs, a_u):
        out = self.direct.step(obs, a_u)
        out.g_star = self.targets if self.t % 2 == 0 else (self.targets + 1) % 4
        self.t += 1
        return out


def test_goal_error_counts_wrong_predictions_in_reach_steps_only(monkeypatch):
    from sa_arm import modes
    from sa_arm.modes import register_mode

    modes.mode_names()  # the built-in modes are loaded, then the registry is restored after
    monkeypatch.setattr(modes, "_MODES", dict(modes._MODES))
    register_mode("test-alternating-goal", lambda config, name: _AlternatingGoal())
    res = run_rollouts(
        make_jobs("planar", "test-alternating-goal", specs(3)), backend="serial", progress=False
    )
    for r in res:
        reach = np.flatnonzero(r.steps["phase"] == 0)  # Phase.REACH, step indices
        assert len(reach) > 0
        assert r.attrs["goal_error_reach"] == pytest.approx(np.mean(reach % 2 == 1))
        # every step's g* is recorded as the mode gave it
        target = json.loads(r.attrs["scene"])["target"]
        t = np.arange(r.attrs["num_samples"])
        np.testing.assert_array_equal(r.steps["g_star"], np.where(t % 2, (target + 1) % 4, target))
    direct = run_rollouts(make_jobs("planar", "direct", specs(2)), backend="serial", progress=False)
    assert all("goal_error_reach" not in r.attrs for r in direct)  # no intent model ran
    assert all("g_star" not in r.steps for r in direct)


class StopsAfterTen:
    """Heads for the target at 0.1 m/s for 10 steps, then commands nothing and never grasps."""

    def __init__(self, seed: int) -> None:
        self.seed = seed

    def reset(self, scene):
        self.scene, self.t = scene, 0

    def act(self, view):
        from sa_arm.operators.base import OperatorCommand

        self.t += 1
        d = self.scene.target_position - view.position
        v = 0.1 * d / np.linalg.norm(d) if self.t <= 10 else np.zeros(2)
        return OperatorCommand(v, False)


def test_a_stalled_timeout_reports_its_phase_and_still_time():
    from sa_arm.constants import DT

    op = OperatorSpec(factory="test_rollout:StopsAfterTen")
    res = run_rollouts(
        make_jobs("planar", "direct", specs(3), op, max_steps=60), backend="serial", progress=False
    )
    ok = run_rollouts(make_jobs("planar", "direct", specs(3)), backend="serial", progress=False)
    for r, good in zip(res, ok):
        assert r.attrs["outcome"] == "timeout" and r.attrs["final_phase"] == "reach"
        moved = np.linalg.norm(np.diff(r.steps["position"], axis=0), axis=1)
        assert moved[:10].min() > 0.002  # moving while commanded (the world's velocity lags)
        # Then still for the remaining 50 steps, less the few it coasts: it halves its speed
        # each step from 5 mm a step, so after 6 steps it moves under 0.1 mm a step.
        assert moved[16:].max() < 1e-4
        assert 44 * DT - 1e-9 <= r.attrs["still_time_at_end"] <= 50 * DT + 1e-9
        assert good.attrs["final_phase"] == "place" and good.attrs["success"]
        assert good.attrs["still_time_at_end"] < good.attrs["completion_time"]


def test_direct_control_has_exactly_zero_disagreement():
    """In direct control a_s is a_u: the angle between them is 0, not a rounding residue."""
    res = run_rollouts(make_jobs("planar", "direct", specs(3)), backend="serial", progress=False)
    assert [r.attrs["disagreement_deg_mean"] for r in res] == [0.0, 0.0, 0.0]


def test_a_planar_success_holds_the_gripper_for_two_grasp_durations():
    """Its grasp and its place hold the gripper GRASP_DURATION each, the press step included
    (as the arm counts its primitives from the press): ``primitive_time`` is 0.4 s whatever
    the episode, and ``completion_time_planar`` the rest."""
    from sa_arm.constants import GRASP_DURATION

    res = run_rollouts(make_jobs("planar", "direct", specs(4)), backend="serial", progress=False)
    for r in res:
        a = r.attrs
        assert a["success"]
        assert a["primitive_time"] == pytest.approx(2 * GRASP_DURATION, abs=1e-12)
        assert a["completion_time_planar"] == pytest.approx(
            a["completion_time"] - 2 * GRASP_DURATION, abs=1e-12
        )


def test_episode_metrics_are_those_of_the_recorded_steps():
    """``alpha_mean``, ``completion_time``, ``disagreement_deg_mean`` and ``path_length`` of an
    assisted episode, recomputed from its own recorded steps by independent formulas: the mean
    recorded alpha; one DT per recorded step; the mean of ``degrees(arccos(u^ . s^))`` over the
    steps where both commands move (the code uses atan2; the angles are far from 0, so left
    and right deviations must not cancel); and the summed distance between recorded positions,
    which misses only the last step's move (at most MAX_SPEED DT)."""
    from sa_arm.constants import DT, MAX_SPEED

    res = run_rollouts(
        make_jobs("planar", "linear-aggressive", specs(2)), backend="serial", progress=False
    )
    for r in res:
        s, a = r.steps, r.attrs
        n = len(s["time"])
        assert a["num_samples"] == n > 0
        assert a["alpha_mean"] == pytest.approx(float(np.mean(s["alpha"])), abs=1e-12)
        assert a["alpha_mean"] > 0.5  # assistance acted: the mean is not trivially 0
        assert a["completion_time"] == pytest.approx(n * DT, abs=1e-12)
        nu = np.linalg.norm(s["a_u"], axis=1)
        ns = np.linalg.norm(s["a_s"], axis=1)
        both = (nu > 1e-6) & (ns > 1e-6)
        cos = np.sum(s["a_u"][both] * s["a_s"][both], axis=1) / (nu[both] * ns[both])
        angle = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
        assert angle.mean() > 20.0  # far from the trivial 0 of direct control
        assert a["disagreement_deg_mean"] == pytest.approx(angle.mean(), abs=1e-6)
        recorded = float(np.linalg.norm(np.diff(s["position"], axis=0), axis=1).sum())
        assert 0.0 <= a["path_length"] - recorded <= MAX_SPEED * DT + 1e-12
