"""MotionNet / MotionPolicy: shapes, bad input, checkpoint refusal, numpy-torch agreement."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from sa_arm.errors import CheckpointError, InvalidCommandError
from sa_arm.policy.motion import (
    N_FEATURES,
    MotionNet,
    MotionNetConfig,
    MotionPolicy,
    motion_features,
    motion_features_planes,
)


def _inputs(*lead):
    g = torch.Generator().manual_seed(0)
    p = torch.rand(*lead, 2, generator=g) * 0.4
    v = torch.randn(*lead, 2, generator=g) * 0.1
    goal = torch.rand(*lead, 2, generator=g) * 0.4
    obs = torch.zeros(*lead, 3, 6)
    obs[..., 0, :] = torch.tensor([1.0, 0.0, 0.2, 0.2, 0.04, 0.04])
    obs[..., 1, :] = torch.tensor([1.0, 1.0, 0.1, 0.15, 0.05, 0.02])
    return p, v, goal, obs


def test_torch_module_broadcasts_over_time_and_batch():
    net = MotionNet(MotionNetConfig(hidden=(16, 16)))
    p, v, goal, obs = _inputs(5, 3)
    p.requires_grad_(True)
    out = net(p, v, goal, obs)
    assert out.shape == (5, 3, 2)
    out.sum().backward()  # differentiable inside a bigger graph
    assert p.grad is not None and torch.isfinite(p.grad).all()


def test_numpy_policy_matches_torch_module_batched_and_single():
    net = MotionNet(MotionNetConfig(hidden=(16, 16)))
    with torch.no_grad():
        for prm in net.parameters():
            prm.normal_(0, 0.3)
        net.in_mean.normal_()
        net.in_std.uniform_(0.5, 2.0)
        net.out_std.fill_(0.2)
    policy = MotionPolicy(net)
    p, v, goal, obs = _inputs(7)
    with torch.no_grad():
        ref = net(p, v, goal, obs).numpy()
    got = policy.act(p.numpy(), v.numpy(), goal.numpy(), obs.numpy())
    np.testing.assert_allclose(got, ref, atol=1e-5)
    one = policy.act(p[2].numpy(), v[2].numpy(), goal[2].numpy(), obs[2].numpy())
    assert one.shape == (2,)
    np.testing.assert_allclose(one, ref[2], atol=1e-5)
    # A batch of one (the live loops' shape) takes the one-state path: the batch's row, to
    # float32 rounding (a vector-matrix product sums in another order than a matrix product).
    for i in range(7):
        row = policy.act(*(t[i : i + 1].numpy() for t in (p, v, goal, obs)))
        assert row.shape == (1, 2)
        np.testing.assert_allclose(row[0], got[i], rtol=0, atol=1e-6)
        np.testing.assert_allclose(row[0], ref[i], atol=1e-5)


def test_batched_infer_is_the_forward_function_in_chunks_with_the_shield_on_near_rows():
    net = MotionNet(MotionNetConfig(hidden=(32, 32)))
    with torch.no_grad():
        for prm in net.parameters():
            prm.normal_(0, 0.3)
        net.in_mean.normal_()
        net.in_std.uniform_(0.5, 2.0)
        net.out_std.fill_(0.3)
    p, v, goal, obs = _inputs(1000)
    with torch.inference_mode():
        ref = net(p, v, goal, obs)
        raw = net.forward_features(motion_features(p, v, goal, obs))
    shielded = (ref != raw).any(-1)
    assert shielded.sum() > 10  # the case below exercises the shield, not just the MLP
    got = net.infer(p, v, goal, obs, chunk=128)  # 1000 rows: 7 full chunks and a partial one
    torch.testing.assert_close(got, ref, atol=1e-5, rtol=1e-5)
    two = net.infer(p, v, goal, obs, chunk=128, workers=2)  # two halves, two threads
    assert torch.equal(two[:500], net.infer(p[:500], v[:500], goal[:500], obs[:500], chunk=128))
    torch.testing.assert_close(two, ref, atol=1e-5, rtol=1e-5)
    with pytest.raises(InvalidCommandError, match="position"):
        net.infer(p[None], v[None], goal[None], obs[None])
    with torch.no_grad():  # new weights after a first call: the folded copy is refreshed
        net.mlp[0].bias.add_(0.5)
        net.out_std.mul_(2.0)
    with torch.inference_mode():
        ref = net(p, v, goal, obs)
    torch.testing.assert_close(net.infer(p, v, goal, obs, chunk=128), ref, atol=1e-5, rtol=1e-5)


def test_infer_calls_are_independent_of_earlier_calls():
    """Work buffers are reused between calls: no value of one call may reach the next."""
    net = MotionNet(MotionNetConfig(hidden=(32, 32)))
    with torch.no_grad():
        for prm in net.parameters():
            prm.normal_(0, 0.3)
    a = _inputs(600)
    b = tuple(t.flip(0).clone() for t in _inputs(600))
    b[3][:, :, 0] = 0.0  # no obstacles at all in the second batch
    first = net.infer(*a, chunk=128)
    other = net.infer(*b, chunk=128)
    assert torch.equal(net.infer(*a, chunk=128), first)
    assert torch.equal(net.infer(*b, chunk=128), other)
    small = net.infer(*(t[:100] for t in a), chunk=128)  # another size, then the first again
    assert torch.equal(small, net.infer(*(t[:100] for t in a), chunk=128))
    assert torch.equal(net.infer(*a, chunk=128), first)


def test_features_in_planes_are_the_features_transposed():
    p, v, goal, obs = _inputs(300)
    obs[::3, 2, :] = torch.tensor([0.7, 1.0, 0.3, 0.1, 0.02, 0.05])  # a fractional "present"
    ref = motion_features(p, v, goal, obs)
    out = torch.full((N_FEATURES, 300), float("nan"))
    planes = obs.permute(1, 2, 0)  # (3, 6, B)
    got = motion_features_planes(out, p.t(), v.t(), goal.t(), planes)
    assert torch.equal(got.t(), ref)


def test_more_than_three_obstacles_is_an_error_not_a_truncation():
    net = MotionNet(MotionNetConfig(hidden=(8,)))
    p, v, goal, _ = _inputs(2)
    four = torch.zeros(2, 4, 6)
    with pytest.raises(InvalidCommandError, match="at most 3"):
        net(p, v, goal, four)
    with pytest.raises(InvalidCommandError, match="at most 3"):
        MotionPolicy(net).act(p.numpy(), v.numpy(), goal.numpy(), four.numpy())


def test_nan_state_is_an_error():
    policy = MotionPolicy(MotionNet(MotionNetConfig(hidden=(8,))))
    with pytest.raises(InvalidCommandError, match="velocity"):
        policy.act([0.1, 0.1], [np.nan, 0.0], [0.2, 0.2], np.zeros((3, 6)))


def test_checkpoint_of_another_architecture_is_refused(tmp_path):
    path = tmp_path / "m.pt"
    MotionNet(MotionNetConfig(hidden=(8, 8))).save(path, {"epochs": 0}, "h")
    assert MotionNet.load(path).cfg.hidden == (8, 8)
    with pytest.raises(CheckpointError, match="net"):
        MotionNet.load(path, MotionNetConfig(hidden=(16, 16)))
