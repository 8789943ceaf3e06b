"""The ceiling (oracle) modes against hand-worked geometry of Eq. 1-3."""

from types import SimpleNamespace

import numpy as np
import pytest

from sa_arm.modes import build_mode, mode_names
from sa_arm.policy.ceiling import CEILING_MODES, CeilingAssistance

SPEED = 0.1


class TowardGoal:
    """A motion policy whose command is ``SPEED`` along the unit vector to the goal."""

    def act(self, position, velocity, goal, obstacles, check=True):
        d = np.asarray(goal) - np.asarray(position)
        return SPEED * d / np.linalg.norm(d, axis=-1, keepdims=True)


class FixedIntent:
    """An intent predictor that always predicts object ``g``."""

    def __init__(self, g):
        self.g = g

    def reset(self, n):
        self.n = n

    def step_view(self, obs, a_u):
        n = len(a_u)
        return SimpleNamespace(g_star=np.full(n, self.g), scores=np.full((n, 4), 0.25))


def _obs(angles_deg):
    """One row at the origin, reaching, with object i at distance 1 m and angle angles_deg[i]."""
    a = np.radians(angles_deg)
    objects = np.stack([np.cos(a), np.sin(a)], -1)[None]
    return SimpleNamespace(
        position=np.zeros((1, 2)),
        velocity=np.zeros((1, 2)),
        phase=np.zeros(1, dtype=int),
        held=np.full(1, -1),
        objects=objects,
        object_sides=np.full((1, 4), 0.04),
        place=np.array([[0.0, -1.0]]),
        place_radius=np.array([0.05]),
        obstacles=np.zeros((1, 3, 6)),
    )


def _mode(blend, perfect, predicted=1):
    return CeilingAssistance(FixedIntent(predicted), TowardGoal(), blend, perfect)


def test_hindsight_turns_a_u_onto_a_h_inside_the_cone():
    # a_u along 0 deg, predicted goal (a_r) at 90 deg, true goal (a_h) at 30 deg: alpha = 1/3.
    obs = _obs([30.0, 90.0, 180.0, 270.0])
    mode = _mode("geometric", False)
    mode.reset(obs, targets=np.array([0]))
    a_u = np.array([[0.05, 0.0]])
    out = mode.step(obs, a_u)
    assert out.alpha[0] == pytest.approx(1.0 / 3.0)
    # Eq. 2 keeps the person's speed, 0.05 m/s, along the true goal's direction.
    np.testing.assert_allclose(out.a_s[0], 0.05 * np.array([np.cos(np.pi / 6), np.sin(np.pi / 6)]))
    np.testing.assert_allclose(out.a_r[0], [0.0, SPEED], atol=1e-15)


def test_hindsight_clips_outside_the_cone():
    # a_h at -30 deg lies outside the cone [0, 90] deg, nearer a_u: alpha = 0, a_s = a_u.
    obs = _obs([-30.0, 90.0, 180.0, 270.0])
    mode = _mode("geometric", False)
    mode.reset(obs, targets=np.array([0]))
    a_u = np.array([[0.05, 0.0]])
    out = mode.step(obs, a_u)
    assert out.alpha[0] == 0.0
    np.testing.assert_allclose(out.a_s, a_u)


def test_hindsight_linear_is_the_projection_onto_the_segment():
    # a_u = (0.1, 0), a_r = (0, 0.1), a_h at 45 deg with |a_h| = 0.1: the nearest point of the
    # segment a_u -> a_r to a_h is its midpoint, alpha = 1/2.
    obs = _obs([45.0, 90.0, 180.0, 270.0])
    mode = _mode("linear", False)
    mode.reset(obs, targets=np.array([0]))
    out = mode.step(obs, np.array([[SPEED, 0.0]]))
    assert out.alpha[0] == pytest.approx(0.5)
    np.testing.assert_allclose(out.a_s[0], [0.05, 0.05])


def test_oracles_assist_fully_toward_the_true_goal():
    obs = _obs([60.0, 90.0, 180.0, 270.0])
    a_u = np.array([[0.03, 0.04]])  # 0.05 m/s
    geo = _mode("geometric", True)
    geo.reset(obs, targets=np.array([0]))
    out = geo.step(obs, a_u)
    np.testing.assert_allclose(out.a_s[0], 0.05 * np.array([0.5, np.sqrt(3) / 2]))
    assert out.alpha[0] == 1.0
    lin = _mode("linear", True)
    lin.reset(obs, targets=np.array([0]))
    np.testing.assert_allclose(lin.step(obs, a_u).a_s[0], SPEED * np.array([0.5, np.sqrt(3) / 2]))


def test_undefined_alpha_leaves_the_person_in_charge():
    # a_u = 0 has no direction (Eq. 3 is undefined): alpha = 0 and the command stays zero.
    obs = _obs([30.0, 90.0, 180.0, 270.0])
    mode = _mode("geometric", False)
    mode.reset(obs, targets=np.array([0]))
    out = mode.step(obs, np.zeros((1, 2)))
    assert out.alpha[0] == 0.0
    np.testing.assert_array_equal(out.a_s, np.zeros((1, 2)))


def test_ceiling_modes_need_the_true_targets():
    obs = _obs([30.0, 90.0, 180.0, 270.0])
    with pytest.raises(ValueError, match="true targets"):
        _mode("geometric", False).reset(obs)
    with pytest.raises(ValueError, match="2 rows for 1 episodes"):
        _mode("geometric", False).reset(obs, targets=np.array([0, 1]))
    with pytest.raises(ValueError, match="blend"):
        CeilingAssistance(FixedIntent(0), TowardGoal(), "cubic", False)


def test_ceiling_modes_run_in_the_planar_world():
    from sa_arm.rollout import make_jobs, run_rollouts
    from sa_arm.scene import sample_scenes
    from sa_arm.study import episode_specs

    assert set(CEILING_MODES) <= set(mode_names())
    build_mode("hindsight")  # the shipped checkpoints load
    specs = episode_specs(sample_scenes("open", 2, 7), 2, 3, "train")
    for name in ("hindsight", "oracle-geometric"):
        (res,) = [run_rollouts(make_jobs("planar", name, specs, max_steps=60), backend="serial")]
        for r in res:
            alpha = r.steps["alpha"]
            assert np.all((alpha >= 0.0) & (alpha <= 1.0))
            # the geometric blend keeps the person's speed
            live = np.linalg.norm(r.steps["a_u"], axis=1) > 0
            np.testing.assert_allclose(
                np.linalg.norm(r.steps["a_s"][live], axis=1),
                np.linalg.norm(r.steps["a_u"][live], axis=1),
                rtol=1e-9,
            )
