"""Clearance shield: a command straight at an obstacle never ends in a contact stop."""

from __future__ import annotations

import numpy as np
import torch

from sa_arm.policy.motion_shield import shield_np, shield_torch
from sa_arm.scene import Box, Disc, sample_scene


def _scene_with(obstacle):
    base = sample_scene("open", 11)
    from sa_arm.scene import Scene

    return Scene(**{**base.__dict__, "obstacles": (obstacle,), "family": "obstacles"})


def test_ramming_an_obstacle_is_braked_before_contact():
    from sa_arm.worlds.planar import PlanarWorldBatch

    for obstacle, start in (
        (Disc((0.2, 0.2), 0.04), (0.2, 0.10)),
        (Box((0.2, 0.2), (0.08, 0.02)), (0.2, 0.10)),
    ):
        scene = _scene_with(obstacle)
        world = PlanarWorldBatch([scene])
        world.reset()
        world.position = np.array([start])
        world.velocity = np.array([[0.0, 0.35]])  # full speed, straight at it
        obs = scene.obstacle_array()
        for _ in range(60):
            u = shield_np(world.position[0], world.velocity[0], np.array([0.0, 0.35]), obs)
            world.step(u[None], np.zeros(1, dtype=bool))
            assert not world.contact[0]


def test_tangential_component_is_kept_and_far_commands_untouched():
    obs = np.zeros((3, 6))
    obs[0] = Disc((0.2, 0.2), 0.04).encode()
    p, v = np.array([0.2, 0.15]), np.zeros(2)  # 1 cm below the disc, outward normal -y
    u = shield_np(p, v, np.array([0.2, 0.3]), obs)
    assert u[0] == 0.2 and u[1] < 0.3
    far = np.array([0.05, 0.05])
    np.testing.assert_array_equal(shield_np(far, v, np.array([0.1, 0.1]), obs), [0.1, 0.1])


def test_torch_twin_matches_numpy():
    rng = np.random.default_rng(0)
    obs = np.zeros((3, 6))
    obs[0] = Disc((0.2, 0.2), 0.04).encode()
    obs[1] = Box((0.1, 0.3), (0.05, 0.02)).encode()
    p = rng.uniform(0.0, 0.4, (200, 2))
    v = rng.uniform(-0.3, 0.3, (200, 2))
    u = rng.uniform(-0.35, 0.35, (200, 2))
    o = np.broadcast_to(obs, (200, 3, 6)).copy()
    ref = shield_np(p, v, u, o)
    got = shield_torch(*(torch.as_tensor(a) for a in (p, v, u, o)))
    np.testing.assert_allclose(got.numpy(), ref, atol=1e-5)  # torch adds 1e-12 under the sqrt
    one = np.stack([shield_np(p[i], v[i], u[i], obs) for i in range(200)])  # batch-1 path
    np.testing.assert_allclose(one, ref, atol=1e-12)
