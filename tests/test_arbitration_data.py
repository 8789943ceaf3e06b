"""Hindsight labels of recorded episodes (``label_episode``) on a geometry worked by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sa_arm.policy import arbitration_data
from sa_arm.policy.arbitration_data import label_episode, live_a_r
from sa_arm.scene import sample_scene
from sa_arm.worlds.base import Phase

SPEED = 0.2


class TowardGoal:
    """A motion policy that heads straight for the goal it is given at 0.2 m/s."""

    def act(self, position, velocity, goal, obstacles, check=True):
        d = np.asarray(goal, float) - np.asarray(position, float)
        return SPEED * d / np.linalg.norm(d, axis=-1, keepdims=True)


def _unit(phi: float) -> np.ndarray:
    return np.array([math.cos(phi), math.sin(phi)])


def _headings(scene):
    """Start p, true target, decoy (the object nearest in heading to the target and more than
    5 degrees from it) and the headings phi_h, phi_r of target and decoy from p, with the
    person's heading phi_u = 2 phi_h - phi_r (a_h bisects the angle from a_u to a_r)."""
    objects = np.asarray(scene.objects, float)
    p = np.asarray(scene.start, float)
    heading = [math.atan2(*(o - p)[::-1]) for o in objects]
    true = int(scene.target)
    gaps = [abs(math.remainder(heading[j] - heading[true], math.tau)) for j in range(4)]
    others = [j for j in range(4) if j != true and gaps[j] > math.radians(5)]
    decoy = min(others, key=gaps.__getitem__)
    assert gaps[decoy] < math.pi / 2  # theta_ur = 2 gap stays below pi
    phi_h = heading[true]
    phi_r = phi_h + math.remainder(heading[decoy] - phi_h, math.tau)
    return p, true, decoy, phi_h, phi_r, 2 * phi_h - phi_r


def _reach_steps(scene, phi_u, T=4):
    """T reach steps at the start, the person heading at phi_u at SPEED."""
    p = np.asarray(scene.start, float)
    return {
        "position": np.tile(p, (T, 1)),
        "velocity": np.zeros((T, 2)),
        "a_u": np.tile(SPEED * _unit(phi_u), (T, 1)),
        "phase": np.full(T, int(Phase.REACH)),
        "held": np.full(T, -1),
        "goal_position": np.tile(np.asarray(scene.objects, float)[scene.target], (T, 1)),
    }


def _predict(monkeypatch, g_star):
    """The intent model's output replaced by uniform scores and the given g* per step."""
    g_star = np.asarray(g_star)
    monkeypatch.setattr(
        arbitration_data, "run_intent", lambda *a: (np.full((len(g_star), 4), 0.25), g_star)
    )


@pytest.mark.parametrize("blend", ["geometric", "linear"])
def test_labels_use_the_true_goal_for_a_h_and_the_predicted_one_for_a_r(monkeypatch, blend):
    """At a point p the true target and a decoy (the predicted g*) lie at headings phi_h and
    phi_r; the person heads at phi_u = 2 phi_h - phi_r, so a_h bisects the angle from a_u to a_r.
    Eq. 3 then gives alpha = theta_uh / theta_ur = 1/2, and so does the linear label (a_h's
    projection on the chord from a_u to a_r is its midpoint, all three at the same speed).
    With a_h toward the predicted goal, or a_r and a_h swapped, alpha would be 1."""
    scene = sample_scene("open", 0)
    _, _, decoy, phi_h, phi_r, phi_u = _headings(scene)
    T = 4
    steps = _reach_steps(scene, phi_u, T)
    _predict(monkeypatch, np.full(T, decoy))
    la = label_episode(steps, scene.to_dict(), None, TowardGoal(), window=1, blend=blend)
    np.testing.assert_allclose(la.a_h, np.tile(SPEED * _unit(phi_h), (T, 1)), atol=1e-12)
    np.testing.assert_allclose(la.a_r, np.tile(SPEED * _unit(phi_r), (T, 1)), atol=1e-12)
    assert la.valid.all()
    np.testing.assert_allclose(la.alpha, 0.5, atol=1e-9)


@pytest.mark.parametrize("blend", ["geometric", "linear"])
def test_grasp_and_place_steps_get_no_label_and_a_r_heads_for_the_place_while_carrying(
    monkeypatch, blend
):
    """Phases REACH, GRASP, CARRY, PLACE with g* = the decoy throughout. The module docstring:
    a_r = pi_r(state, goal(g*)) except while carrying, when the goal is the place location; and
    the grasp and place steps (not steerable) are masked. On the carry step the person heads
    40 degrees off the place direction, a_r and a_h both point at the place, so Eq. 3 and its
    linear analogue give alpha = 1. Every step has a defined Eq. 3, so only the phase masks
    the grasp and place steps."""
    scene = sample_scene("open", 0)
    p, true, decoy, phi_h, phi_r, phi_u = _headings(scene)
    place = np.asarray(scene.place, float)
    phi_p = math.atan2(*(place - p)[::-1])
    steps = _reach_steps(scene, phi_u)
    steps["phase"] = np.array([Phase.REACH, Phase.GRASP, Phase.CARRY, Phase.PLACE], int)
    steps["held"] = np.array([-1, -1, true, true])
    steps["goal_position"][2:] = place
    steps["a_u"][2:] = SPEED * _unit(phi_p + math.radians(40))
    _predict(monkeypatch, np.full(4, decoy))
    la = label_episode(steps, scene.to_dict(), None, TowardGoal(), window=1, blend=blend)
    assert la.valid.tolist() == [True, False, True, False]
    toward_place = SPEED * _unit(phi_p)
    np.testing.assert_allclose(la.a_r[:2], np.tile(SPEED * _unit(phi_r), (2, 1)), atol=1e-12)
    np.testing.assert_allclose(la.a_r[2:], np.tile(toward_place, (2, 1)), atol=1e-12)
    np.testing.assert_allclose(la.a_h[:2], np.tile(SPEED * _unit(phi_h), (2, 1)), atol=1e-12)
    np.testing.assert_allclose(la.a_h[2:], np.tile(toward_place, (2, 1)), atol=1e-12)
    np.testing.assert_allclose(la.alpha[[0, 2]], [0.5, 1.0], atol=1e-9)


def test_a_rescued_episode_is_labelled_with_its_recorded_a_r(monkeypatch):
    """``live_a_r`` gives the recorded a_r exactly when the deadlock rescue drove it
    (``rescue_time`` > 0), and ``label_episode`` then uses it instead of recomputing pi_r toward
    g*, while a_h stays pi_r toward the true goal. The recorded a_r here heads 4/3 of the way
    from a_u past a_h (at another speed: Eq. 3 reads angles only), so alpha = 3/4; the
    recomputed one toward the decoy would give 1/2."""
    scene = sample_scene("open", 0)
    _, _, decoy, phi_h, _, phi_u = _headings(scene)
    T = 4
    steps = _reach_steps(scene, phi_u, T)
    recorded = np.tile(0.1 * _unit(phi_u + 4 / 3 * (phi_h - phi_u)), (T, 1))
    steps["a_r"] = recorded
    assert live_a_r(steps, {"rescue_time": 0.5}) is recorded
    assert live_a_r(steps, {"rescue_time": 0.0}) is None
    assert live_a_r(steps, {}) is None  # a mode without pi_r records no rescue time
    _predict(monkeypatch, np.full(T, decoy))
    la = label_episode(steps, scene.to_dict(), None, TowardGoal(), window=1, recorded_a_r=recorded)
    np.testing.assert_array_equal(la.a_r, recorded)
    np.testing.assert_allclose(la.a_h, np.tile(SPEED * _unit(phi_h), (T, 1)), atol=1e-12)
    assert la.valid.all()
    np.testing.assert_allclose(la.alpha, 0.75, atol=1e-9)
    with pytest.raises(ValueError, match=r"recorded a_r: expected finite values of shape \(4, 2\)"):
        label_episode(
            steps, scene.to_dict(), None, TowardGoal(), window=1, recorded_a_r=recorded[:3]
        )
