"""Clearance shield: a command straight at an obstacle never ends in a contact stop."""

from __future__ import annotations

import numpy as np
import torch

from sa_arm.policy.motion_shield import (
    D_ACTIVE,
    _sdf_grad_np,
    near_planes,
    shield_np,
    shield_planes_,
    shield_torch,
)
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


def _crowded(n: int, seed: int = 0):
    """States among discs and boxes (some absent), many within reach of the shield."""
    g = torch.Generator().manual_seed(seed)
    p = torch.rand(n, 2, generator=g) * 0.4
    v = torch.randn(n, 2, generator=g) * 0.3
    u = torch.randn(n, 2, generator=g) * 0.3
    o = torch.zeros(n, 3, 6)
    o[..., 0] = (torch.rand(n, 3, generator=g) > 0.3).float()
    o[..., 1] = (torch.rand(n, 3, generator=g) > 0.5).float()
    o[..., 2:4] = torch.rand(n, 3, 2, generator=g) * 0.4
    o[..., 4:6] = torch.rand(n, 3, 2, generator=g) * 0.06 + 0.01
    return p, v, u, o


def test_shield_on_near_pairs_only_is_the_full_shield():
    p, v, u, o = _crowded(20_000)
    ref = shield_torch(p, v, u, o)
    changed = (ref != u).any(-1)
    assert 1000 < changed.sum() < 19_000  # both shielded and untouched rows are exercised
    planes = o.permute(2, 1, 0).contiguous()  # (6, 3, B)
    p_t, v_t = p.t().contiguous(), v.t().contiguous()
    near = near_planes(p_t, planes).t()  # (B, 3)
    assert near.any(-1)[changed].all()  # every changed row is preselected
    d, _ = _sdf_grad_np(p.double().numpy(), o.double().numpy())  # float64 distances
    within = torch.as_tensor(d < D_ACTIVE)
    assert within.sum() > 1000 and near[within].all()  # every pair in reach is preselected
    assert not near[torch.as_tensor(d > D_ACTIVE + 0.1)].any()  # farther than any box bound
    got = shield_planes_(p_t, v_t, u.t().contiguous(), planes).t()
    torch.testing.assert_close(got, ref, atol=1e-6, rtol=1e-6)
    assert torch.equal(got[~near.any(-1)], u[~near.any(-1)])  # untouched rows stay bit-exact
