"""Hindsight labels of recorded episodes (``label_episode``) on a geometry worked by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sa_arm.policy import arbitration_data
from sa_arm.policy.arbitration_data import label_episode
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


@pytest.mark.parametrize("blend", ["geometric", "linear"])
def test_labels_use_the_true_goal_for_a_h_and_the_predicted_one_for_a_r(monkeypatch, blend):
    """At a point p the true target and a decoy (the predicted g*) lie at headings phi_h and
    phi_r; the person heads at phi_u = 2 phi_h - phi_r, so a_h bisects the angle from a_u to a_r.
    Eq. 3 then gives alpha = theta_uh / theta_ur = 1/2, and so does the linear label (a_h's
    projection on the chord from a_u to a_r is its midpoint, all three at the same speed).
    With a_h toward the predicted goal, or a_r and a_h swapped, alpha would be 1."""
    scene = sample_scene("open", 0)
    objects = np.asarray(scene.objects, float)
    p = np.asarray(scene.start, float)
    heading = [math.atan2(*(o - p)[::-1]) for o in objects]
    true = int(scene.target)
    # the decoy nearest in heading to the target (and more than 5 degrees from it)
    gaps = [abs(math.remainder(heading[j] - heading[true], math.tau)) for j in range(4)]
    others = [j for j in range(4) if j != true and gaps[j] > math.radians(5)]
    decoy = min(others, key=gaps.__getitem__)
    assert gaps[decoy] < math.pi / 2  # theta_ur = 2 gap stays below pi
    phi_h = heading[true]
    phi_r = phi_h + math.remainder(heading[decoy] - phi_h, math.tau)
    phi_u = 2 * phi_h - phi_r
    T = 4
    steps = {
        "position": np.tile(p, (T, 1)),
        "velocity": np.zeros((T, 2)),
        "a_u": np.tile(SPEED * _unit(phi_u), (T, 1)),
        "phase": np.full(T, int(Phase.REACH)),
        "held": np.full(T, -1),
        "goal_position": np.tile(objects[true], (T, 1)),
    }
    predicted = np.full(T, decoy)
    monkeypatch.setattr(
        arbitration_data, "run_intent", lambda *a: (np.full((T, 4), 0.25), predicted)
    )
    la = label_episode(steps, scene.to_dict(), None, TowardGoal(), window=1, blend=blend)
    np.testing.assert_allclose(la.a_h, np.tile(SPEED * _unit(phi_h), (T, 1)), atol=1e-12)
    np.testing.assert_allclose(la.a_r, np.tile(SPEED * _unit(phi_r), (T, 1)), atol=1e-12)
    assert la.valid.all()
    np.testing.assert_allclose(la.alpha, 0.5, atol=1e-9)
