"""Intent inference: read-out, goal window, confidence, stateful == batched, bad input."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
import torch

from sa_arm.errors import CheckpointError, InvalidCommandError
from sa_arm.policy.checkpoint import save_checkpoint
from sa_arm.policy.intent import (
    N_FEATURES,
    IntentNet,
    IntentNetConfig,
    cell_centres,
    intent_features,
    predict_goal,
    read_scores,
)
from sa_arm.policy.intent_kernels import TapDeconv
from sa_arm.policy.intent_predictor import IntentPredictor, _goal_one
from sa_arm.policy.intent_readout import goal_and_confidence, window_sums

G = 28


def test_cell_centres_tile_the_workspace() -> None:
    c = cell_centres()
    assert c.shape == (2, G)
    assert c[0, 0] == pytest.approx(0.2 / G)  # half a cell of 0.4 / 28 m
    assert c[0, -1] == pytest.approx(0.4 - 0.2 / G)


def test_read_out_sums_cells_under_each_object() -> None:
    # An object of side 0.03 m centred at (0.2, 0.2) covers cells 13, 14 along both axes
    # (centres 0.1929 and 0.2071 m are within 0.015 m; 0.1786 and 0.2214 m are not).
    heat = np.zeros((G, G))
    heat[13, 13], heat[14, 14], heat[12, 13], heat[3, 3] = 0.1, 0.2, 0.3, 0.4
    objects = np.array([[0.2, 0.2], [0.05, 0.05], [0.35, 0.35], [0.05, 0.35]])
    sides = np.array([0.03, 0.03, 0.03, 0.03])
    scores = read_scores(heat, objects, sides)
    # cell (3, 3) has centre (0.05, 0.05): under object 1
    np.testing.assert_allclose(scores, [0.3, 0.4, 0.0, 0.0])
    uniform = np.full((G, G), 1.0 / G**2)
    # objects centred on a cell centre (0.05 m = cell 3) cover 3 x 3 cells (0.0357 .. 0.0643 m)
    np.testing.assert_allclose(read_scores(uniform, objects, sides), np.array([4, 9, 9, 9]) / G**2)
    t = read_scores(torch.as_tensor(heat), torch.as_tensor(objects), torch.as_tensor(sides))
    np.testing.assert_allclose(t.numpy(), [0.3, 0.4, 0.0, 0.0])


def test_goal_is_argmax_of_window_sums_with_confidence() -> None:
    scores = np.array(
        [[0.5, 0.1, 0.0, 0.0], [0.5, 0.1, 0.0, 0.0], [0.1, 0.6, 0.0, 0.0], [0.1, 0.6, 0.0, 0.2]]
    )
    g, conf = predict_goal(scores, k=2)
    # window sums: t0 (0.5, 0.1), t1 (1.0, 0.2), t2 (0.6, 0.7), t3 (0.2, 1.2, 0, 0.2)
    np.testing.assert_array_equal(g, [0, 0, 1, 1])
    np.testing.assert_allclose(conf, [0.5 / 0.6, 1.0 / 1.2, 0.7 / 1.3, 1.2 / 1.6])
    g1, _ = predict_goal(scores, k=1)
    np.testing.assert_array_equal(g1, [0, 0, 1, 1])
    g4, _ = predict_goal(scores, k=4)  # t3: (1.2, 1.4, 0, 0.2)
    np.testing.assert_array_equal(g4, [0, 0, 0, 1])


def test_torch_window_sums_are_the_last_k_scores() -> None:
    """The torch branch of ``window_sums`` (the g* of the differentiable graph) is
    ``S_t = sum_{n=max(0, t-k+1)}^{t} c_n``: the window sums of the worked case above, by
    hand, for k = 1, 2, 4, and batched over a leading (B,) axis."""
    scores = torch.tensor(
        [[0.5, 0.1, 0.0, 0.0], [0.5, 0.1, 0.0, 0.0], [0.1, 0.6, 0.0, 0.0], [0.1, 0.6, 0.0, 0.2]],
        dtype=torch.float64,
    )
    want = {
        1: scores.numpy(),
        2: [[0.5, 0.1, 0, 0], [1.0, 0.2, 0, 0], [0.6, 0.7, 0, 0], [0.2, 1.2, 0, 0.2]],
        4: [[0.5, 0.1, 0, 0], [1.0, 0.2, 0, 0], [1.1, 0.8, 0, 0], [1.2, 1.4, 0, 0.2]],
    }
    for k, w in want.items():
        got = window_sums(scores, k)
        assert isinstance(got, torch.Tensor)
        np.testing.assert_allclose(got.numpy(), w, atol=1e-12)
    batch = torch.stack([scores, 2.0 * scores.flip(0)])  # (2, 4, 4)
    got = window_sums(batch, 2).numpy()
    np.testing.assert_allclose(got[0], want[2], atol=1e-12)
    flipped = [[0.2, 1.2, 0, 0.4], [0.4, 2.4, 0, 0.4], [1.2, 1.4, 0, 0], [2.0, 0.4, 0, 0]]
    np.testing.assert_allclose(got[1], flipped, atol=1e-12)


def test_batch_one_goal_is_the_batched_goal_bit_for_bit() -> None:
    # Worked by hand: sums over the 2 steps (1, 3, 3, 0): the first of equal maxima, 3 / 7.
    g, conf = _goal_one(np.array([[1.0, 1.0, 2.0, 0.0], [0.0, 2.0, 1.0, 0.0]]))
    assert g.tolist() == [1] and conf.tolist() == [3.0 / 7.0]
    g, conf = _goal_one(np.zeros((3, 4)))  # nothing seen yet: uniform
    assert g.tolist() == [0] and conf.tolist() == [0.25]
    rng = np.random.default_rng(3)
    windows = [rng.random((k, 4)) ** 3 for k in (1, 2, 5, 9) for _ in range(200)]
    windows += [np.array([[0.2, np.nan, 0.1, 0.0]]), np.array([[np.inf, 0.0, 1.0, 0.0]])]
    for w in windows:
        with np.errstate(invalid="ignore"):  # inf / inf in the confidence of the inf window
            g1, c1 = _goal_one(w)
            gb, cb = goal_and_confidence(w[None].sum(1))
        assert g1.tolist() == gb.tolist() and c1.tobytes() == cb.tobytes()


def _random_net(hidden: int = 16, seed: int = 0, **kw: object) -> IntentNet:
    """A random double net; the paper's plain architecture unless ``kw`` asks for more."""
    kw = {"object_hidden": 0, "mixture": False, "global_scene": True, **kw}
    torch.manual_seed(seed)
    net = IntentNet(IntentNetConfig(hidden=hidden, channels=(4, 3), **kw)).double()
    with torch.no_grad():
        for p in net.parameters():
            p.normal_(0.0, 0.3)
        net.in_std.fill_(0.1)
    return net.eval()


def _sequence(b: int, t: int, seed: int = 1) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    obstacles = np.zeros((b, t, 3, 6))
    obstacles[:, :, 0] = [1.0, 1.0, 0.2, 0.18, 0.05, 0.02]
    position = rng.uniform(0, 0.4, (b, t, 2))
    objects = np.repeat(rng.uniform(0, 0.4, (b, 1, 4, 2)), t, 1)
    objects[:, t // 2 :, 2] = position[:, t // 2 :]  # the held object moves with the gripper
    return {
        "position": position,
        "velocity": rng.normal(0, 0.1, (b, t, 2)),
        "a_u": rng.normal(0, 0.1, (b, t, 2)),
        "objects": objects,
        "place": np.repeat(rng.uniform(0, 0.4, (b, 1, 2)), t, 1),
        "held": np.where(np.arange(t) < t // 2, -1, 2)[None].repeat(b, 0),
        "obstacles": obstacles,
    }


def _step(pred: IntentPredictor, q: dict[str, np.ndarray], k: int, objects: np.ndarray, **kw):
    """One :meth:`IntentPredictor.step` at step ``k`` of a :func:`_sequence`."""
    b = len(q["position"])
    return pred.step(
        q["position"][:, k],
        q["velocity"][:, k],
        q["a_u"][:, k],
        objects[:, k],
        q["place"][:, k],
        q["obstacles"][:, k],
        q["held"][:, k],
        np.full((b, 4), 0.04),
        **kw,
    )


@pytest.mark.parametrize(
    ("scene_skip", "object_hidden", "mixture"),
    [(True, 0, False), (False, 0, False), (True, 5, False), (True, 5, True)],
)
def test_stateful_numpy_step_equals_batched_torch_forward(
    scene_skip: bool, object_hidden: int, mixture: bool
) -> None:
    net = _random_net(scene_skip=scene_skip, object_hidden=object_hidden, mixture=mixture)
    b, t = 3, 7
    q = _sequence(b, t)
    start = np.broadcast_to(q["position"][:, :1], q["position"].shape)
    x = intent_features(
        q["position"],
        q["velocity"],
        q["a_u"],
        q["objects"],
        q["place"],
        q["held"],
        q["obstacles"],
        start,
    )
    goals = np.concatenate([q["objects"], q["place"][:, :, None]], 2)
    with torch.no_grad():
        batched = net.heatmap(torch.as_tensor(x), torch.as_tensor(goals)).numpy()
        # the torch module itself, stepped with its state, gives the same maps
        state, stepped = None, []
        for k in range(t):
            xk, gk = torch.as_tensor(x[:, k : k + 1]), torch.as_tensor(goals[:, k : k + 1])
            logits, state = net(xk, gk, state)
            stepped.append(torch.softmax(logits.flatten(-2), -1).view(b, G, G).numpy())
    np.testing.assert_allclose(np.stack(stepped, 1), batched, atol=1e-12)
    pred = IntentPredictor(net, window=3)
    pred.reset(b)
    for k in range(t):
        out = _step(pred, q, k, q["objects"], return_heatmap=True)
        np.testing.assert_allclose(out.heatmap, batched[:, k], atol=1e-12)
        assert out.heatmap.sum(axis=(1, 2)) == pytest.approx(np.ones(b))
    assert out.scores.shape == (b, 4) and out.g_star.shape == (b,)
    # the differentiable (B, T) entry point gives the same maps and scores
    t_ = {k: torch.as_tensor(v) for k, v in q.items()}
    sides = torch.full((b, t, 4), 0.04, dtype=torch.float64, requires_grad=False)
    scores, heat, _ = net.infer(
        t_["position"],
        t_["velocity"],
        t_["a_u"],
        t_["objects"],
        t_["place"],
        t_["held"],
        t_["obstacles"],
        sides,
    )
    np.testing.assert_allclose(heat.detach().numpy(), batched, atol=1e-12)
    np.testing.assert_allclose(scores[:, -1].detach().numpy(), out.scores, atol=1e-12)


def _torch_maps(net: IntentNet, q: dict[str, np.ndarray]) -> np.ndarray:
    """The torch module's heatmaps (B, T, G, G) of a :func:`_sequence` (its own LSTM and
    ConvTranspose2d, over the whole sequence)."""
    start = np.broadcast_to(q["position"][:, :1], q["position"].shape)
    keys = ("position", "velocity", "a_u", "objects", "place", "held", "obstacles")
    x = intent_features(*[q[k] for k in keys], start)
    goals = np.concatenate([q["objects"], q["place"][:, :, None]], 2)
    dtype = net.fc.weight.dtype
    with torch.no_grad():
        maps = net.heatmap(torch.as_tensor(x, dtype=dtype), torch.as_tensor(goals, dtype=dtype))
    return maps.double().numpy()


@pytest.mark.parametrize(
    ("scene_skip", "object_hidden", "mixture"),
    [(True, 0, False), (False, 0, False), (True, 5, False), (True, 5, True), (True, 0, True)],
)
def test_one_episode_kernel_equals_the_torch_forward(
    scene_skip: bool, object_hidden: int, mixture: bool
) -> None:
    """Batch 1 runs its own kernel (fused products, read-out on unnormalised maps, rows of the
    read-out rebuilt only for the object that moves in the carry half of the sequence; the
    mixture's scores from the raster masses under each object, without forming the map)."""
    net = _random_net(scene_skip=scene_skip, object_hidden=object_hidden, mixture=mixture)
    b, t = 3, 8
    q = _sequence(b, t)
    want = _torch_maps(net, q)
    sides = np.full((b, t, 4), 0.04)
    pred = IntentPredictor(net, window=3)
    assert pred.dtype == np.float64
    for i in range(b):
        one = {k: v[i : i + 1] for k, v in q.items()}
        for heatmap in (True, False):  # the scores do not depend on forming the map
            pred.reset(1)
            for k in range(t):
                out = _step(pred, one, k, one["objects"], return_heatmap=heatmap)
                if heatmap:
                    np.testing.assert_allclose(out.heatmap[0], want[i, k], atol=1e-12)
                under = read_scores(want[i, k], q["objects"][i, k], sides[i, k])
                np.testing.assert_allclose(out.scores[0], under, atol=1e-12)


def test_a_float32_network_runs_in_float32() -> None:
    """A trained (float32) network is stepped in float32: within float32 rounding of torch's
    own float32 forward, and a NaN step is refused without touching the LSTM state."""
    net = _random_net().float()
    q = _sequence(1, 6)
    want = _torch_maps(net, q)
    pred = IntentPredictor(net)
    assert pred.dtype == np.float32
    pred.reset(1)
    for k in range(3):
        out = _step(pred, q, k, q["objects"], return_heatmap=True)
        np.testing.assert_allclose(out.heatmap[0], want[0, k], atol=2e-6)
    h, c = pred.h.copy(), pred.c.copy()
    bad = {**q, "velocity": q["velocity"].copy()}
    bad["velocity"][0, 3, 1] = math.nan
    with pytest.raises(InvalidCommandError, match="NaN"):
        _step(pred, bad, 3, q["objects"])
    np.testing.assert_array_equal(pred.h, h)
    np.testing.assert_array_equal(pred.c, c)
    for k in range(3, 6):
        out = _step(pred, q, k, q["objects"], return_heatmap=True)
        np.testing.assert_allclose(out.heatmap[0], want[0, k], atol=2e-6)
    assert out.scores.dtype == np.float64


def test_one_episode_features_are_the_batch_rows_bit_for_bit() -> None:
    """Batch 1 computes the step's features in Python floats (the rest of the step is shared):
    the same elementwise IEEE operations as the array path, so the same bits, row by row."""
    pred = IntentPredictor(_random_net())
    b, t = 6, 7
    q = _sequence(b, t)
    q["obstacles"][1:, :, 1] = [1.0, 0.0, 0.3, 0.1, 0.02, 0.04]  # a second obstacle
    q["obstacles"][2, :, 2] = [0.0, 1.0, -0.2, 0.5, 0.1, 0.1]  # an absent slot with values
    q["velocity"][0] = 0.0  # at rest: the softened cosines
    start = q["position"][:, 0]
    for k in range(t):
        args = [q[key][:, k] for key in ("position", "velocity", "a_u", "objects", "place")]
        args += [q["held"][:, k], q["obstacles"][:, k]]
        pred.start = start
        rows = pred._features(*args)
        for i in range(b):
            pred.start = start[i : i + 1]
            one = pred._features(*[x[i : i + 1] for x in args])
            np.testing.assert_array_equal(one, rows[i : i + 1])
    # and both are the features of the training graph
    x = intent_features(
        *[q[key] for key in ("position", "velocity", "a_u", "objects", "place")],
        q["held"],
        q["obstacles"],
        np.broadcast_to(start[:, None], (b, t, 2)),
    )
    pred.start = start[:1]
    one = pred._features(
        *[
            q[key][:1, -1]
            for key in ("position", "velocity", "a_u", "objects", "place", "held", "obstacles")
        ]
    )
    np.testing.assert_allclose(one[0], x[0, -1], atol=1e-12)


def test_tap_deconv_equals_torch_conv_transpose() -> None:
    conv = torch.nn.ConvTranspose2d(5, 3, 4, stride=2, padding=1).double()
    x = torch.randn(2, 5, 6, 6, dtype=torch.float64)
    want = conv(x).detach().numpy()
    fast = TapDeconv(conv.weight.detach().numpy(), conv.bias.detach().numpy(), 6)
    np.testing.assert_allclose(fast(x.numpy()), want, atol=1e-12)
    np.testing.assert_allclose(fast(x.numpy()[:1]), want[:1], atol=1e-12)


def test_features_of_a_worked_case() -> None:
    p = np.array([0.1, 0.1])
    obj = np.array([[0.1, 0.3], [0.3, 0.1], [0.1, 0.0], [0.2, 0.2]])
    v = np.array([0.0, 0.2])  # straight toward object 0
    x = intent_features(
        p, v, v, obj, np.array([0.3, 0.05]), np.array(-1), np.zeros((3, 6)), np.array([0.1, 0.05])
    )
    assert x.shape == (N_FEATURES,)
    o0, o1 = x[6:13], x[13:20]  # r, d, cos_v, cos_u, progress, ray distance of objects 0, 1
    np.testing.assert_allclose(o0[:3], [0.0, 0.2, 0.2])
    assert o0[3] == pytest.approx(0.2 / (0.2 + 1e-3) * 0.2 / 0.22)  # toward, speed-softened
    assert o0[5] == pytest.approx(0.25 - 0.2)  # progress since start (0.1, 0.05)
    assert o0[6] == pytest.approx(0.0)  # on the ray
    assert o1[3] == pytest.approx(0.0)  # object 1 is at right angles ...
    assert o1[6] == pytest.approx(0.2 * 0.2 / 0.22)  # ... 0.2 m off the ray (speed-softened)


def test_bad_inputs_are_named() -> None:
    net = _random_net()
    with pytest.raises(InvalidCommandError, match=f"width {N_FEATURES}"):
        net.encode(torch.zeros(1, 2, N_FEATURES - 1, dtype=torch.float64))
    bad = torch.zeros(1, 2, N_FEATURES, dtype=torch.float64)
    bad[0, 1, 3] = math.nan
    with pytest.raises(InvalidCommandError, match="NaN"):
        net.encode(bad)
    pred = IntentPredictor(net)
    pred.reset(1)
    args = [np.zeros((1, 2))] * 3 + [np.zeros((1, 4, 2)), np.zeros((1, 2))]
    args[0] = np.array([[math.nan, 0.1]])
    with pytest.raises(InvalidCommandError, match="NaN"):
        pred.step(*args)
    with pytest.raises(InvalidCommandError, match="rows"):
        pred.step(
            np.zeros((2, 2)),
            np.zeros((2, 2)),
            np.zeros((2, 2)),
            np.zeros((2, 4, 2)),
            np.zeros((2, 2)),
        )
    with pytest.raises(InvalidCommandError, match="obstacles"):
        intent_features(
            np.zeros(2),
            np.zeros(2),
            np.zeros(2),
            np.zeros((4, 2)),
            np.zeros(2),
            np.array(-1),
            np.zeros((4, 6)),
            np.zeros(2),
        )


def test_checkpoint_of_another_grid_or_workspace_is_refused(tmp_path) -> None:
    ok = tmp_path / "ok.pt"
    _random_net().float().save(ok, {"window": 4}, "", name="intent_test")
    pred = IntentPredictor.from_checkpoint(ok)
    assert pred.name == "intent_test" and pred.window == 4
    assert IntentPredictor.from_checkpoint(ok, window=2).window == 2
    with pytest.raises(ValueError, match="window: expected at least 1 step, got 0"):
        IntentPredictor.from_checkpoint(ok, window=0)  # 0 is no step, not "the stored one"
    other_grid = tmp_path / "grid.pt"
    _random_net(grid=20).save(other_grid, {}, "")
    with pytest.raises(CheckpointError, match="20 x 20"):
        IntentNet.load(other_grid)
    other_ws = tmp_path / "ws.pt"
    _random_net(workspace=(0.5, 0.4)).save(other_ws, {}, "")
    with pytest.raises(CheckpointError, match=r"\(0.5, 0.4\)"):
        IntentNet.load(other_ws)

    net = _random_net()  # a checkpoint of an older feature layout
    config = {"net": net.cfg.to_dict(), "train": {}, "name": "old", "features": 51}
    save_checkpoint(tmp_path / "old.pt", "intent", config, net.state_dict())
    with pytest.raises(CheckpointError, match=f"51 input features.*computes {N_FEATURES}"):
        IntentNet.load(tmp_path / "old.pt")

    class WideScene:
        workspace = (0.6, 0.6)

    with pytest.raises(CheckpointError, match=r"\(0.6, 0.6\)"):
        pred.check_scene(WideScene())


def test_features_constant_in_training_are_switched_off() -> None:
    net = _random_net()
    feats = torch.randn(50, N_FEATURES, dtype=torch.float64)
    feats[:, 40:] = 0.0  # e.g. the obstacle slots of open-scene data
    net.set_normalisation(feats)
    x = feats[None, :3].clone()
    y = x.clone()
    y[..., 40:] = torch.rand(1, 3, N_FEATURES - 40, dtype=torch.float64)  # obstacles appear
    goals = torch.rand(1, 3, 5, 2, dtype=torch.float64) * 0.4
    with torch.no_grad():
        torch.testing.assert_close(net(x, goals)[0], net(y, goals)[0])


def test_object_lstm_is_permutation_equivariant() -> None:
    """With the global path silenced, permuting the object slots permutes the object scores."""
    net = _random_net(object_hidden=6)
    with torch.no_grad():
        for layer in (net.fc, net.beta):
            layer.weight.zero_()
            layer.bias.zero_()
    b, t = 2, 6
    q = _sequence(b, t)
    q["held"][:] = -1
    q["objects"] = np.repeat(q["objects"][:, :1], t, 1)  # fixed objects
    perm = np.array([2, 0, 3, 1])
    silenced = copy.deepcopy(net)
    assert silenced.object_out is not None
    with torch.no_grad():
        silenced.object_out.weight.zero_()
        silenced.object_out.bias.zero_()
    outs = []
    for model, objects in (
        (net, q["objects"]),
        (net, q["objects"][:, :, perm]),
        (silenced, q["objects"]),
    ):
        pred = IntentPredictor(model, window=1)
        pred.reset(b)
        for k in range(t):
            out = _step(pred, q, k, objects)
        outs.append(out.scores)
    np.testing.assert_allclose(outs[1], outs[0][:, perm], rtol=1e-9, atol=1e-15)
    # the object path is what sets the scores apart here (not only the cells under each object)
    assert np.abs(np.log(outs[0] / outs[2])).max() > 0.05


@pytest.mark.parametrize("b", [1, 3])  # one row takes the one-episode kernel, more the batch
def test_live_goal_is_the_argmax_of_the_last_k_scores(b: int) -> None:
    """g*_t = argmax_i sum_{n=t-k+1}^{t} c_{i,n}, confidence = max_i S_i / sum_i S_i, with the
    window cut at the episode start; recomputed here from the step's own scores."""
    k, t = 3, 9
    pred = IntentPredictor(_random_net(seed=3), window=k)
    q = _sequence(b, t)
    pred.reset(b)
    scores = []
    for n in range(t):
        out = _step(pred, q, n, q["objects"])
        scores.append(out.scores.copy())
        sums = np.sum(scores[max(0, n - k + 1) :], axis=0)
        np.testing.assert_array_equal(out.g_star, np.argmax(sums, axis=1))
        np.testing.assert_allclose(out.confidence, sums.max(1) / sums.sum(1), rtol=1e-6)
        np.testing.assert_allclose(pred.window_sums, sums, rtol=1e-6)


def test_predictor_step_names_wrong_shapes_held_and_sides() -> None:
    """Wrong shapes were numpy's reshape error; held 7 was accepted and changed the scores;
    NaN or negative sides gave all-zero scores."""
    pred = IntentPredictor(_random_net())
    pred.reset(1)
    p = np.array([[0.1, 0.1]])
    objects = np.array([[[0.1, 0.3], [0.2, 0.3], [0.3, 0.3], [0.3, 0.1]]])
    good = dict(
        position=p, velocity=p * 0, a_u=p * 0, objects=objects, place=np.array([[0.2, 0.05]])
    )
    with pytest.raises(InvalidCommandError, match=r"objects: expected shape \(1, 4, 2\), got \(3,"):
        pred.step(**{**good, "objects": objects[0, :3]})
    with pytest.raises(InvalidCommandError, match=r"held: expected -1 \(none\) or 0..3, got \[7\]"):
        pred.step(**good, held=np.array([7]))
    for sides in ([[np.nan] * 4], [[0.04, -0.04, 0.04, 0.04]]):
        with pytest.raises(InvalidCommandError, match=r"object_sides: expected finite sides > 0"):
            pred.step(**good, object_sides=np.array(sides))
    with pytest.raises(InvalidCommandError, match=r"velocity: expected shape \(1, 2\), got a str"):
        pred.step(**{**good, "velocity": "fast"})
    assert pred.step(**good, held=np.array([-1])).scores.shape == (1, 4)
    with pytest.raises(ValueError, match=r"n: expected at least 1 episode, got 0"):
        pred.reset(0)
