"""The shared policy, hand-crafted arbiters, arbiter training and aggregation (small nets)."""

from pathlib import Path

import numpy as np
import pytest
import torch

from sa_arm.errors import InvalidCommandError
from sa_arm.policy.arbiters import HANDCRAFTED, ramp
from sa_arm.policy.arbitration import (
    ArbitrationNet,
    arbitration_features,
    arbitration_features_torch,
)
from sa_arm.policy.arbitration_data import LabelledEpisode
from sa_arm.policy.arbitration_train import ArbiterTraining, train_arbiter
from sa_arm.policy.intent import IntentNet, IntentNetConfig
from sa_arm.policy.intent_predictor import IntentPredictor
from sa_arm.policy.motion import MotionNet, MotionNetConfig, MotionPolicy
from sa_arm.policy.shared import SharedAssistance, SharedPolicy, window_confidence
from sa_arm.rollout import make_jobs, run_rollouts
from sa_arm.scene import sample_scenes
from sa_arm.study import episode_specs


def small_nets(seed=0):
    torch.manual_seed(seed)
    intent = IntentNet(IntentNetConfig(hidden=16, channels=(4, 4)))
    motion = MotionNet(MotionNetConfig(hidden=(32, 32)))
    arbiter = ArbitrationNet()
    for m in (intent, motion, arbiter):
        m.eval()
    return intent, motion, arbiter


def test_ramp_and_handcrafted_rules():
    np.testing.assert_allclose(ramp([0.2, 0.6, 0.75, 0.9, 1.0], 0.6, 0.9), [0, 0, 0.5, 1, 1])
    gate = HANDCRAFTED["margin-gate"]
    np.testing.assert_array_equal(gate.alpha(np.ones(3), np.array([0.39, 0.41, 0.8])), [0, 1, 1])
    assert HANDCRAFTED["geometric-handcrafted"].blend == "geometric"
    assert HANDCRAFTED["linear-timid"].blend == "linear"
    # Timid assists later than aggressive at every confidence.
    c = np.linspace(0.25, 1, 50)
    timid = HANDCRAFTED["linear-timid"].alpha(c, c)
    aggressive = HANDCRAFTED["linear-aggressive"].alpha(c, c)
    assert np.all(timid <= aggressive)


def test_handcrafted_arbiters_follow_their_documented_formulas():
    """The ramps and the gate of the arbiters' docstrings, worked by hand: ramp(c; lo, hi) is 0
    up to lo, 1 from hi, linear between; the margin gate (Javdani et al.'s ADA code) assists
    fully only when p1 - p2 > 0.4, strictly."""
    c = np.array([0.25, 0.3, 0.4, 0.5, 0.6, 0.7, 0.75, 0.8, 0.9, 1.0])
    expected = {
        "linear-timid": [0, 0, 0, 0, 0, 1 / 3, 0.5, 2 / 3, 1, 1],  # ramp(0.6, 0.9)
        "linear-aggressive": [0, 0, 0.5, 1, 1, 1, 1, 1, 1, 1],  # ramp(0.3, 0.5)
        "geometric-handcrafted": [0, 0, 0, 0.25, 0.5, 0.75, 0.875, 1, 1, 1],  # ramp(0.4, 0.8)
    }
    for name, alpha in expected.items():
        np.testing.assert_allclose(HANDCRAFTED[name].alpha(c, np.zeros_like(c)), alpha, atol=1e-12)
    m = np.array([0.0, 0.39, 0.4, 0.400001, 0.41, 1.0])
    gate = HANDCRAFTED["margin-gate"].alpha(np.ones(6), m)
    np.testing.assert_array_equal(gate, [0, 0, 0, 1, 1, 1])


def test_handcrafted_assistance_is_full_while_carrying_and_the_ramp_of_confidence_in_reach():
    """While carrying, the goal is the single place location: confidence and margin are 1, so
    every hand-crafted arbiter gives alpha 1; in the reach alpha is the ramp of the normalised
    window score of g* (max_i S_i / sum_i S_i)."""
    from sa_arm.policy.arbitration_data import object_tracks
    from sa_arm.scene import Scene
    from sa_arm.worlds.base import Phase, PlanarView

    intent, motion, _ = small_nets()
    specs = episode_specs(sample_scenes("open", 1, 5), 1, 0, "train")
    (ep,) = run_rollouts(make_jobs("planar", "direct", specs), backend="serial", progress=False)
    scene = Scene.from_json(specs[0].scene_json)
    s = ep.steps
    objects = object_tracks(scene.to_dict(), s["position"], s["held"].astype(np.int64))
    phases = set()
    for name in ("linear-timid", "margin-gate", "geometric-handcrafted"):
        live = SharedAssistance(IntentPredictor(intent), MotionPolicy(motion), HANDCRAFTED[name])
        live.reset(PlanarView.stack([_view(scene, s, objects, 0)]))
        for t in range(len(s["time"])):
            out = live.step(PlanarView.stack([_view(scene, s, objects, t)]), s["a_u"][t : t + 1])
            phase = Phase(int(s["phase"][t]))
            phases.add(phase)
            if phase == Phase.CARRY:
                assert out.alpha[0] == 1.0
            elif phase == Phase.REACH and name != "margin-gate":
                w = live.intent.window_sums[0]
                lo, hi = (0.6, 0.9) if name == "linear-timid" else (0.4, 0.8)
                conf = w.max() / w.sum()
                assert out.alpha[0] == pytest.approx(min(1.0, max(0.0, (conf - lo) / (hi - lo))))
    assert {Phase.REACH, Phase.CARRY} <= phases


def test_window_confidence():
    conf, margin = window_confidence(np.array([[3.0, 1.0, 0.0, 0.0], [1.0, 1.0, 1.0, 1.0]]))
    np.testing.assert_allclose(conf, [0.75, 0.25])
    np.testing.assert_allclose(margin, [0.5, 0.0])


def test_feature_twins_agree():
    rng = np.random.default_rng(1)
    args = [
        rng.uniform(0, 0.4, (5, 2)),
        rng.normal(0, 0.1, (5, 2)),
        rng.normal(0, 0.1, (5, 2)),
        rng.normal(0, 0.1, (5, 2)),
        rng.random((5, 4)),
        rng.random(5) > 0.5,
        rng.uniform(0, 0.4, (5, 2)),
    ]
    a = arbitration_features(*args)
    b = arbitration_features_torch(*[torch.as_tensor(x) for x in args]).numpy()
    np.testing.assert_allclose(a, b, atol=1e-6)


def test_one_row_features_are_the_batch_rows_bit_for_bit():
    """Batch 1 runs in Python floats; it must give the same bits as the array path."""
    rng = np.random.default_rng(2)
    n = 64
    a_u = rng.normal(0, 0.1, (n, 2))
    a_u[:8] = 0.0  # zero command: cos, sin = 0
    a_r = rng.normal(0, 0.1, (n, 2))
    a_r[8:12] = 0.0
    scores = rng.random((n, 4))
    scores[12:16] = 0.0  # no mass: uniform
    scores[16:20, 0] = -0.1  # negative clipped to 0
    args = [
        rng.uniform(0, 0.4, (n, 2)),
        rng.normal(0, 0.1, (n, 2)),
        a_u,
        a_r,
        scores,
        rng.random(n) > 0.5,
        rng.uniform(0, 0.4, (n, 2)),
    ]
    batch = arbitration_features(*args)
    for i in range(n):
        one = arbitration_features(*[x[i : i + 1] for x in args])
        np.testing.assert_array_equal(one, batch[i : i + 1])
    bad = [x[:1].copy() for x in args]
    bad[2][0, 0] = np.nan
    with pytest.raises(InvalidCommandError, match="NaN"):
        arbitration_features(*bad)


def test_live_shared_policy_equals_the_differentiable_graph():
    """The stateful numpy loop and the batched torch module are two implementations of one graph."""
    intent, motion, arbiter = small_nets()
    intent.window = 3  # as stored at training (IntentNet.load); both implementations read it
    live = SharedAssistance(IntentPredictor(intent), MotionPolicy(motion), arbiter)
    specs = episode_specs(sample_scenes("obstacles", 2, 5), 2, 0, "train")
    (ep, _) = run_rollouts(make_jobs("planar", "direct", specs), backend="serial", progress=False)
    from sa_arm.policy.arbitration_data import object_tracks
    from sa_arm.scene import Scene

    scene = Scene.from_json(specs[0].scene_json)
    s = ep.steps
    T = len(s["time"])
    objects = object_tracks(scene.to_dict(), s["position"], s["held"].astype(np.int64))
    from sa_arm.worlds.base import PlanarView

    # Live loop over the recorded states.
    live.reset(PlanarView.stack([_view(scene, s, objects, 0)]))
    alphas, a_s = [], []
    for t in range(T):
        out = live.step(PlanarView.stack([_view(scene, s, objects, t)]), s["a_u"][t : t + 1])
        alphas.append(out.alpha[0])
        a_s.append(out.a_s[0])
    graph = SharedPolicy(intent, motion, arbiter)  # the window stored with the intent network
    assert graph.window == live.intent.window == 3
    tt = lambda x: torch.as_tensor(np.asarray(x)[None], dtype=torch.float64)  # noqa: E731
    with torch.no_grad():
        res = graph(
            tt(s["position"]),
            tt(s["velocity"]),
            tt(s["a_u"]),
            tt(objects),
            tt(np.repeat(scene.object_sides[None], T, 0)),
            tt(np.repeat(scene.place[None], T, 0)),
            torch.as_tensor(s["held"][None].astype(np.int64)),
            torch.as_tensor(s["phase"][None]),
            tt(np.repeat(scene.obstacle_array()[None], T, 0)),
        )
    np.testing.assert_allclose(res["alpha"][0].numpy(), alphas, atol=2e-4)
    np.testing.assert_allclose(res["a_s"][0].numpy(), np.array(a_s), atol=2e-4)


def _view(scene, s, objects, t):
    from sa_arm.worlds.base import PlanarView

    return PlanarView(
        time=np.array(s["time"][t]),
        position=s["position"][t],
        velocity=s["velocity"][t],
        phase=np.array(s["phase"][t]),
        held=np.array(s["held"][t]),
        objects=objects[t],
        object_sides=scene.object_sides,
        place=scene.place,
        place_radius=np.array(scene.place_radius),
        obstacles=scene.obstacle_array(),
        start=scene.start,
    )


def test_a_mode_asked_for_the_heatmap_returns_the_one_its_scores_were_read_from():
    """``return_heatmap`` (the live viewer's): each step's heatmap is a probability map whose
    read-out under the objects (``read_scores``) is that step's scores, and asking for it
    changes nothing else of the step."""
    from sa_arm.policy.ceiling import CeilingAssistance
    from sa_arm.policy.intent import read_scores
    from sa_arm.worlds.planar import PlanarWorldBatch

    intent, motion, arbiter = small_nets()
    for make in (
        lambda: SharedAssistance(IntentPredictor(intent), MotionPolicy(motion), arbiter),
        lambda: CeilingAssistance(IntentPredictor(intent), MotionPolicy(motion), "linear", False),
    ):
        asked, plain = make(), make()
        asked.return_heatmap = True
        world = PlanarWorldBatch(sample_scenes("open", 2, 3))
        view = world.view()
        targets = np.array([0, 1])
        asked.reset(view, targets)
        plain.reset(view, targets)
        a_u = np.array([[0.1, 0.05], [-0.05, 0.1]])
        for _ in range(3):
            out, ref = asked.step(view, a_u), plain.step(view, a_u)
            assert ref.heatmap is None and out.heatmap is not None
            assert out.heatmap.shape == (2, 28, 28)
            np.testing.assert_allclose(out.heatmap.sum(axis=(1, 2)), 1.0, atol=1e-5)
            read = read_scores(out.heatmap, view.objects, view.object_sides)
            np.testing.assert_allclose(read, out.scores, atol=1e-5)
            np.testing.assert_array_equal(out.a_s, ref.a_s)
            world.step(out.a_s, np.zeros(2, dtype=bool))
            view = world.view()


class NaNMotion:
    window = 5

    def act(self, position, velocity, goal, obstacles, check=True):
        out = np.full(np.shape(position), 0.1)
        out[0] = np.nan
        return out


def test_network_nan_falls_back_to_direct_control():
    intent, _, _ = small_nets()
    live = SharedAssistance(IntentPredictor(intent), NaNMotion(), HANDCRAFTED["linear-aggressive"])
    from sa_arm.worlds.planar import PlanarWorldBatch

    world = PlanarWorldBatch(sample_scenes("open", 3, 1))
    view = world.view()
    live.reset(view)
    a_u = np.full((3, 2), 0.05)
    out = live.step(view, a_u)
    assert out.fallback.tolist() == [True, False, False]
    np.testing.assert_array_equal(out.a_s[0], a_u[0])
    assert out.alpha[0] == 0.0
    assert np.isfinite(out.a_s).all()


def test_arbiter_learns_a_known_target():
    """Target alpha = 1 in the carry phase and 0 in the reach: the net must learn the rule."""
    rng = np.random.default_rng(0)
    eps = []
    for _ in range(24):
        T = 40
        feats = rng.normal(size=(T, 19)).astype(np.float32)
        carry = (np.arange(T) >= rng.integers(10, 30)).astype(np.float32)
        feats[:, 17] = carry
        a = rng.normal(size=(T, 2))
        eps.append(LabelledEpisode(feats, a, a, a, carry.astype(float), np.ones(T, bool)))
    net, report = train_arbiter(eps, ArbiterTraining(epochs=80, batch=8, lr=1e-2, seed=3))
    with torch.no_grad():
        alpha, _ = net(torch.from_numpy(np.stack([e.features for e in eps[:4]])))
    target = np.stack([e.alpha for e in eps[:4]])
    assert np.abs(alpha.numpy() - target).mean() < 0.1
    assert report["best_valid_loss"] < 0.05


def test_action_loss_trains_through_the_blend():
    """a_h = a_r everywhere: the action loss must drive alpha to 1 (turn a_u onto a_r)."""
    rng = np.random.default_rng(2)
    eps = []
    for _ in range(16):
        T = 30
        a_u = rng.normal(size=(T, 2)) * 0.1
        a_r = rng.normal(size=(T, 2)) * 0.1
        feats = arbitration_features(
            rng.uniform(0, 0.4, (T, 2)),
            np.zeros((T, 2)),
            a_u,
            a_r,
            rng.random((T, 4)),
            np.zeros(T, bool),
            np.full((T, 2), 0.2),
        )
        eps.append(LabelledEpisode(feats, a_u, a_r, a_r, np.ones(T), np.ones(T, bool)))
    net, _ = train_arbiter(eps, ArbiterTraining(epochs=60, batch=8, lr=1e-2, loss="action"))
    with torch.no_grad():
        alpha, _ = net(torch.from_numpy(np.stack([e.features for e in eps])))
    assert alpha.mean() > 0.9


def test_checkpoint_round_trip_and_mismatch(tmp_path):
    from sa_arm.errors import CheckpointError
    from sa_arm.policy.shared_modes import check_trained_with

    _, _, arbiter = small_nets()
    path = tmp_path / "a.pt"
    arbiter.save(path, "hash", {"intent_grid": 20, "motion_encoding": [3, 6], "blend": "geometric"})
    net, trained_with = ArbitrationNet.load(path)
    for a, b in zip(net.state_dict().values(), arbiter.state_dict().values()):
        assert torch.equal(a, b)
    intent, _, _ = small_nets()
    with pytest.raises(CheckpointError, match="20 x 20"):
        check_trained_with(path, trained_with, IntentPredictor(intent))


def test_an_arbiter_run_with_other_intent_weights_warns_once(tmp_path, caplog):
    import hashlib
    import logging

    from sa_arm.policy.shared_modes import warn_if_trained_with_other_weights

    ip, mp = _tiny_checkpoints(tmp_path)
    sha = hashlib.sha256(mp.read_bytes()).hexdigest()  # the motion file is the one trained with
    trained_with = {"intent_hash": "0" * 64, "motion_hash": sha}
    with caplog.at_level(logging.WARNING, logger="sa_arm.policy.shared_modes"):
        for _ in range(3):
            differ = warn_if_trained_with_other_weights(
                tmp_path / "a.pt", trained_with, {"intent": ip, "motion": mp}
            )
            assert differ == ["intent"]
    assert len(caplog.records) == 1
    assert "another intent checkpoint (sha256 000000000000...)" in caplog.text
    assert f"sa-arm aggregate --intent {ip}" in caplog.text
    # an arbiter saved before the hashes were recorded passes silently
    assert warn_if_trained_with_other_weights(tmp_path / "b.pt", {}, {"intent": ip}) == []


def test_a_round_of_the_shipped_arbiter_is_refused_with_an_arbitration_override(tmp_path):
    from sa_arm.errors import CheckpointError
    from sa_arm.modes import ModeConfig
    from sa_arm.policy.shared_modes import arbitration_path

    cfg = ModeConfig(scenes="open", checkpoints={"arbitration": str(tmp_path / "mine.pt")})
    with pytest.raises(CheckpointError, match="use mode 'learned-linear' with --arbitration"):
        arbitration_path(cfg, "learned-linear@2")


def _tiny_checkpoints(tmp_path):
    intent, motion, _ = small_nets()
    ip, mp = tmp_path / "intent.pt", tmp_path / "motion.pt"
    intent.save(ip, {}, "test")
    motion.save(mp, {}, "test")
    return ip, mp


def test_aggregation_resumes_a_killed_round_without_loss_or_duplicates(tmp_path, monkeypatch):
    import sa_arm.aggregation as agg
    from sa_arm.data import EpisodeFile

    ip, mp = _tiny_checkpoints(tmp_path)
    kw = dict(
        scenes="open",
        rounds=1,
        episodes_per_round=3,
        pretrain_episodes=3,
        pretrain_epochs=1,
        round_epochs=1,
        intent=str(ip),
        motion=str(mp),
    )
    # Uninterrupted reference run.
    ref = agg.aggregate(agg.AggregateConfig(out=str(tmp_path / "ref"), **kw), progress=False)
    assert [r["round"] for r in ref["rounds"]] == [0, 1]
    # Data aggregation: round r trains on the episodes of rounds 0 ... r, not on round r alone.
    done = agg.Aggregation(agg.AggregateConfig(out=str(tmp_path / "ref"), **kw), progress=False)
    assert len(done.labelled(0)) == 3 and len(done.labelled(1)) == 6
    # A run "killed" after two episodes of round 1 (the collection stops early) ...
    real_jobs = agg.make_jobs

    def killed(*args, **kwargs):  # the collection dies after two episodes of round 1
        jobs = real_jobs(*args, **kwargs)
        if args[1] == "learned":
            j = jobs[0]
            jobs = [type(j)(**{**j.__dict__, "episodes": j.episodes[:2]})]
        return jobs

    monkeypatch.setattr(agg, "make_jobs", killed)
    run = agg.Aggregation(agg.AggregateConfig(out=str(tmp_path / "run"), **kw), progress=False)
    run.collect(0, 3)
    run.train(0, None, 1)
    run.collect(1, 3)
    monkeypatch.setattr(agg, "make_jobs", real_jobs)
    # ... then resumed.
    agg.aggregate(agg.AggregateConfig(out=str(tmp_path / "run"), **kw), progress=False)
    with (
        EpisodeFile(tmp_path / "run" / "episodes.h5") as f,
        EpisodeFile(tmp_path / "ref" / "episodes.h5") as g,
    ):
        keys = sorted(f.episode_attrs(n)["key"] for n in f.names)
        assert keys == sorted(g.episode_attrs(n)["key"] for n in g.names)
        assert len(keys) == len(set(keys)) == 6
        by_key = {g.episode_attrs(n)["key"]: g.load(n) for n in g.names}
        for n in f.names:
            ep = f.load(n)
            np.testing.assert_array_equal(
                ep.steps["position"], by_key[ep.attrs["key"]].steps["position"]
            )
    assert (tmp_path / "run" / "round_1.pt").exists()
    # Resuming a finished run keeps every round's episode figures (recomputed from the file).
    again = agg.aggregate(agg.AggregateConfig(out=str(tmp_path / "ref"), **kw), progress=False)
    for before, after in zip(ref["rounds"], again["rounds"], strict=True):
        assert after["resumed"] and after["collected"] == before["collected"]
        assert after["training"] == before["training"]  # from the earlier summary


def test_install_replaces_the_whole_installed_set_and_keeps_the_old_one(tmp_path, monkeypatch):
    import sa_arm.aggregation as agg

    dest = tmp_path / "checkpoints"
    dest.mkdir()
    old = {f"arbitration_open_r{r}.pt": f"old {r}".encode() for r in range(5)}
    old["arbitration_open.pt"] = b"old final"
    other = {"arbitration_open_linear_r3.pt": b"linear", "arbitration_obstacles.pt": b"obst"}
    for name, data in {**old, **other}.items():
        (dest / name).write_bytes(data)
    monkeypatch.setattr(agg, "checkpoint_dir", lambda: dest)
    run = agg.Aggregation.__new__(agg.Aggregation)  # install() needs the config, out, summary
    run.cfg = agg.AggregateConfig(out=str(tmp_path / "run"), scenes="open", rounds=1)
    run.out = tmp_path / "run"
    run.out.mkdir()
    run.summary = {}
    for r in (0, 1):
        (run.out / f"round_{r}.pt").write_bytes(f"new {r}".encode())
    run.install()
    names = sorted(p.name for p in dest.glob("*.pt"))
    assert names == sorted(
        ["arbitration_open.pt", "arbitration_open_r0.pt", "arbitration_open_r1.pt", *other]
    )  # rounds 2-4 of the longer earlier run are gone: learned@4 cannot mix two runs
    assert (dest / "arbitration_open.pt").read_bytes() == b"new 1"
    assert (dest / "arbitration_open_r0.pt").read_bytes() == b"new 0"
    for name, data in other.items():
        assert (dest / name).read_bytes() == data
    backup = Path(run.summary["replaced_backup"])
    assert {p.name: p.read_bytes() for p in backup.iterdir()} == old  # nothing lost
    assert sorted(Path(p).name for p in run.summary["removed"]) == [
        f"arbitration_open_r{r}.pt" for r in (2, 3, 4)
    ]


def test_live_loop_falls_back_to_direct_control_without_a_checkpoint(tmp_path, caplog):
    from sa_arm.modes import ModeConfig, build_live_mode
    from sa_arm.worlds.planar import PlanarWorldBatch

    missing = ModeConfig("open", {"arbitration": str(tmp_path / "nope.pt")})
    assist = build_live_mode("learned", missing)
    world = PlanarWorldBatch(sample_scenes("open", 2, 3))
    view = world.view()
    assist.reset(view)
    a_u = np.array([[0.1, 0.0], [0.0, 0.2]])
    out = assist.step(view, a_u)
    np.testing.assert_array_equal(out.a_s, a_u)
    assert out.fallback.all() and not out.alpha.any()
    assert "falling back to direct control" in caplog.text


def test_install_copy_killed_midway_leaves_the_shipped_checkpoint_whole(tmp_path, monkeypatch):
    import shutil

    import sa_arm.aggregation as agg

    shipped = tmp_path / "arbitration_open.pt"
    shipped.write_bytes(b"old checkpoint")
    new = tmp_path / "round_4.pt"
    new.write_bytes(b"new checkpoint, longer than the old one")

    def dies_halfway(src, dst):  # writes half of the file, then the process "dies"
        Path(dst).write_bytes(Path(src).read_bytes()[:10])
        raise KeyboardInterrupt

    monkeypatch.setattr(shutil, "copyfile", dies_halfway)
    with pytest.raises(KeyboardInterrupt):
        agg._copy_atomic(new, shipped)
    assert shipped.read_bytes() == b"old checkpoint"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["arbitration_open.pt", "round_4.pt"]
    monkeypatch.undo()
    agg._copy_atomic(new, shipped)
    assert shipped.read_bytes() == new.read_bytes()


def test_arbiter_of_the_other_blend_is_refused_naming_both(tmp_path):
    from sa_arm.errors import CheckpointError
    from sa_arm.modes import ModeConfig, build_mode

    _, _, arbiter = small_nets()
    trained = {"intent_grid": 28, "motion_encoding": [3, 6]}
    for blend, wrong_mode, right_mode in (
        ("geometric", "learned-linear", "learned"),
        ("linear", "learned", "learned-linear"),
    ):
        path = tmp_path / f"{blend}.pt"
        arbiter.save(path, "hash", {**trained, "blend": blend})
        config = ModeConfig("open", {"arbitration": str(path)})
        with pytest.raises(CheckpointError, match=f"trained for the {blend} blend"):
            build_mode(wrong_mode, config)
        assert build_mode(right_mode, config).blend_name == blend


def test_evaluating_the_people_an_arbiter_was_aggregated_on_is_warned(caplog):
    """The shipped arbiters were aggregated on the 19 training participants
    (``participants: train`` in the checkpoint): evaluating them, or one of them, is flagged as
    not held-out; the held-out people, or one of them, are not."""
    import logging

    from sa_arm.modes import ModeConfig, preflight_modes
    from sa_arm.policy.shared_modes import _WARNED, warn_if_trained_on

    cfg = ModeConfig(scenes="open")
    assert warn_if_trained_on(cfg, ["learned", "learned-linear"], "heldout") == []
    assert warn_if_trained_on(cfg, ["learned"], "H03") == []
    _WARNED.clear()
    with caplog.at_level(logging.WARNING, logger="sa_arm.policy.shared_modes"):
        assert warn_if_trained_on(cfg, ["learned", "learned@2"], "T05") == ["learned", "learned@2"]
        preflight_modes(["direct", "learned"], cfg, "train")
    assert "aggregated on episodes of T05 (participants 'train')" in caplog.text
    assert "T01, T02, T03, T04, T05 ..." in caplog.text  # the run on the whole split
    assert "not held-out" in caplog.text
