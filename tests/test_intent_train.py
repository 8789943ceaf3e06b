"""Intent training: a tiny run is deterministic, writes a loadable checkpoint, figures render."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from sa_arm.policy.intent import IntentNet, IntentNetConfig
from sa_arm.policy.intent_data import load_sequences
from sa_arm.policy.intent_predictor import IntentPredictor
from sa_arm.policy.intent_train import (
    WINDOW_CHOICES,
    IntentTrainConfig,
    target_axes,
    train_intent,
)
from sa_arm.worlds.base import Phase


@pytest.fixture(scope="module")
def episodes(tmp_path_factory: pytest.TempPathFactory) -> str:
    from sa_arm.study import CollectConfig, collect

    path = tmp_path_factory.mktemp("intent") / "direct.h5"
    collect(CollectConfig(out=str(path), episodes=6, backend="serial"), progress=False)
    return str(path)


def test_sequences_follow_the_goal_of_each_phase(episodes: str) -> None:
    s = load_sequences(episodes)
    assert len(s) == 6
    for i in range(len(s)):
        n, r = s.lengths[i], s.reach_lengths[i]
        assert (s.phase[i, :r] == int(Phase.REACH)).all() and s.phase[i, r] != int(Phase.REACH)
        carry = s.phase[i, :n] >= int(Phase.CARRY)
        assert (s.goal_index[i, :n][carry] == 4).all()
        assert (s.goal_index[i, :r] == s.target[i]).all()
        held = s.held[i, :n] >= 0  # a held object moves with the gripper
        np.testing.assert_allclose(s.objects[i, :n][held, s.target[i]], s.position[i, :n][held])


def test_mirror_augmentation_reflects_the_scene_about_the_midline(episodes: str) -> None:
    from sa_arm.constants import WORKSPACE_SIZE
    from sa_arm.policy.intent_train import _Batch

    s = load_sequences(episodes)
    rows = np.arange(len(s))

    class _AlwaysFlip:  # gen stand-in: no slot permutation (identity order), every row flipped
        def random(self, shape):
            if isinstance(shape, int):
                return np.zeros(shape)
            return np.broadcast_to(np.arange(shape[-1], dtype=float), shape)

    plain = _Batch(s, rows, None)
    flipped = _Batch(s, rows, _AlwaysFlip(), mirror=True)  # type: ignore[arg-type]
    w = WORKSPACE_SIZE[0]
    m = plain.mask
    np.testing.assert_allclose(
        flipped.goal_position[..., 0][m], w - plain.goal_position[..., 0][m], atol=1e-6
    )
    np.testing.assert_allclose(flipped.goal_position[..., 1], plain.goal_position[..., 1])
    np.testing.assert_allclose(flipped.objects[..., 0][m], w - plain.objects[..., 0][m], atol=1e-6)
    # Features: p_x -> W - p_x, v_x -> -v_x, a_u,x -> -a_u,x; distances and progress unchanged.
    f, g = plain.features[m], flipped.features[m]
    np.testing.assert_allclose(g[:, 0], w - f[:, 0], atol=1e-6)
    np.testing.assert_allclose(g[:, [2, 4]], -f[:, [2, 4]], atol=1e-6)
    np.testing.assert_allclose(g[:, [1, 3, 5]], f[:, [1, 3, 5]], atol=1e-6)


def test_gaussian_target_is_a_normalised_blob_on_the_goal() -> None:
    net = IntentNet(IntentNetConfig(hidden=4, channels=(2, 2)))
    tx, ty = target_axes(torch.tensor([[0.2071, 0.05]]), 1.0, net)
    assert float(tx.sum()) == pytest.approx(1.0) and float(ty.sum()) == pytest.approx(1.0)
    assert int(tx.argmax()) == 14 and int(ty.argmax()) == 3  # cell centres 0.2071 and 0.05 m


def test_training_is_deterministic_and_checkpoint_loads(episodes: str, tmp_path) -> None:
    cfg = IntentTrainConfig(
        data=episodes,
        out=str(tmp_path / "a.pt"),
        name="intent_tiny",
        net=IntentNetConfig(hidden=8, channels=(2, 2)),
        epochs=2,
        batch_size=4,
        val_participants=1,
        progress=False,
    )
    a = train_intent(cfg)
    b = train_intent(dataclasses.replace(cfg, out=str(tmp_path / "b.pt")))
    assert a["episodes_val"] > 0 and np.isfinite(a["train_loss"])
    na, nb = IntentNet.load(a["checkpoint"]), IntentNet.load(b["checkpoint"])
    for k, v in na.state_dict().items():
        torch.testing.assert_close(v, nb.state_dict()[k], rtol=0, atol=0)
    pred = IntentPredictor.from_checkpoint(a["checkpoint"])
    assert pred.name == "intent_tiny" and pred.window == a["window"]
    assert a["window"] in WINDOW_CHOICES  # chosen on validation (cfg.window = 0)


def test_heatmap_figure_is_written(episodes: str, tmp_path) -> None:
    from sa_arm.viz.heatmaps import plot_heatmap_sequence

    s = load_sequences(episodes)
    net = IntentNet(IntentNetConfig(hidden=8, channels=(2, 2))).eval()
    out = plot_heatmap_sequence(IntentPredictor(net), s, tmp_path / "fig.png", row=0)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_evaluate_intent_writes_the_contract(tmp_path) -> None:
    import json

    from sa_arm.policy.intent_eval import IntentEvalConfig, evaluate_intent

    ckpt = tmp_path / "tiny.pt"
    IntentNet(IntentNetConfig(hidden=8, channels=(2, 2))).save(
        ckpt, {"window": 3}, "", name="intent_tiny"
    )
    out = tmp_path / "intent.json"
    cfg = IntentEvalConfig(
        json=str(out),
        episodes=4,
        fit_episodes=4,
        checkpoints=str(ckpt),
        backend="serial",
        progress=False,
    )
    evaluate_intent(cfg)
    payload = json.loads(out.read_text())
    rows = payload["results"]
    assert [r["model"] for r in rows] == ["intent_tiny", "bayes", "nearest"]
    paired = payload["paired"]
    assert [(p["model"], p["baseline"]) for p in paired] == [
        ("intent_tiny", "bayes"),
        ("intent_tiny", "nearest"),
    ]
    acc = {r["model"]: r["accuracy"] for r in rows}
    for p in paired:
        for f, cell in p["fractions"].items():
            assert cell["difference"] == pytest.approx(acc[p["model"]][f] - acc[p["baseline"]][f])
            assert 0.0 <= cell["p_value"] <= 1.0
    for r in rows:
        assert r["scenes"] == "open"
        assert set(r["accuracy"]) == {"0.1", "0.25", "0.5", "0.75", "0.9"}
        assert all(0.0 <= a <= 1.0 for a in r["accuracy"].values())
        assert 0.0 <= r["ece"] <= 1.0 and 0.0 <= r["last_change_fraction"] <= 1.0
    assert rows[0]["window"] == 3


@pytest.fixture(scope="module")
def assisted(tmp_path_factory: pytest.TempPathFactory) -> str:
    from sa_arm.study import CollectConfig, collect

    path = tmp_path_factory.mktemp("intent") / "assisted.h5"
    cfg = CollectConfig(
        out=str(path), mode="linear-aggressive", episodes=5, seed=1, backend="serial"
    )
    collect(cfg, progress=False)
    return str(path)


def test_concatenated_sequences_keep_each_episode_and_pad_like_one_file(
    episodes: str, assisted: str
) -> None:
    from sa_arm.policy.intent_data import concat_sequences

    a, b = load_sequences(episodes), load_sequences(assisted)
    c = concat_sequences(a, b)
    assert len(c) == len(a) + len(b)
    np.testing.assert_array_equal(c.lengths, np.concatenate([a.lengths, b.lengths]))
    for part, rows in ((a, np.arange(len(a))), (b, len(a) + np.arange(len(b)))):
        t = part.position.shape[1]
        for key in ("position", "a_u", "phase", "held", "goal_index", "objects"):
            np.testing.assert_array_equal(getattr(c, key)[rows, :t], getattr(part, key))
        np.testing.assert_array_equal(c.target[rows], part.target)
    pad = ~c.mask  # past each episode's end: "done", nothing held, as from_episodes pads
    assert (c.phase[pad] == int(Phase.DONE)).all() and (c.held[pad] == -1).all()


def test_assisted_episodes_join_training_and_init_warm_starts(
    episodes: str, assisted: str, tmp_path
) -> None:
    from sa_arm.errors import CheckpointError

    net_cfg = IntentNetConfig(hidden=8, channels=(2, 2))
    base = IntentTrainConfig(
        data=episodes,
        out=str(tmp_path / "base.pt"),
        net=net_cfg,
        epochs=1,
        batch_size=4,
        val_participants=1,
        window=1,
        progress=False,
    )
    from sa_arm.policy.intent_train import split_participants

    first = train_intent(base)
    direct = load_sequences(episodes)
    _, val_rows = split_participants(direct, 1, base.seed)
    extra = load_sequences(assisted)
    expected = int(np.sum(~np.isin(extra.participant, direct.participant[val_rows])))
    assert 0 < expected < len(extra)  # the fixture has episodes of the validation participant
    joined = train_intent(
        dataclasses.replace(base, assisted=assisted, out=str(tmp_path / "joined.pt"))
    )
    # every assisted episode joins training except the validation participant's
    assert joined["episodes_train"] == first["episodes_train"] + expected
    assert joined["episodes_val"] == first["episodes_val"]
    # lr 0: a warm start returns the init checkpoint's weights (and normalisation) bit for bit
    still = train_intent(
        dataclasses.replace(
            base, assisted=assisted, init=first["checkpoint"], lr=0.0, out=str(tmp_path / "w.pt")
        )
    )
    a, b = IntentNet.load(first["checkpoint"]), IntentNet.load(still["checkpoint"])
    for k, v in a.state_dict().items():
        torch.testing.assert_close(b.state_dict()[k], v, rtol=0, atol=0)
    with pytest.raises(CheckpointError, match="architecture"):
        train_intent(
            dataclasses.replace(
                base,
                init=first["checkpoint"],
                net=IntentNetConfig(hidden=6, channels=(2, 2)),
                out=str(tmp_path / "x.pt"),
            )
        )
    from sa_arm.errors import DataFileError

    # shared-control episodes as --data (not --assisted) are refused, naming their mode
    with pytest.raises(DataFileError, match=r"5 linear-aggressive episodes.*--assisted"):
        train_intent(dataclasses.replace(base, data=assisted, out=str(tmp_path / "y.pt")))
    assert not (tmp_path / "y.pt").exists()


def test_collect_writes_one_mask_per_participant(episodes: str) -> None:
    """Each /mask/<participant> names exactly the episodes whose attribute is that person."""
    from sa_arm.data import EpisodeFile

    with EpisodeFile(episodes) as f:
        masks = f.masks
        people = {name: ep.attrs["participant"] for name, ep in f.items()}
    assert set(masks) == set(people.values()) and len(masks) > 1
    for who, names in masks.items():
        assert sorted(names) == sorted(n for n, p in people.items() if p == who)


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda a: a.__delitem__("scene"), r"episode demo_1: missing attrs \['scene'\]"),
        (lambda a: a.__setitem__("scene", "[1, 2]"), r"demo_1: attr 'scene': expected a JSON obj"),
        (lambda a: a.__setitem__("scene", "{}"), r"demo_1: attr 'scene': scene version"),
    ],
)
def test_a_malformed_episode_scene_is_named_with_the_file_and_episode(
    episodes: str, tmp_path, edit, message
) -> None:
    """What ``train intent`` reads of each episode's attributes is checked like ``load``."""
    import shutil

    import h5py

    from sa_arm.data.errors import EpisodeError
    from sa_arm.errors import SceneError

    bad = tmp_path / "bad.h5"
    shutil.copy(episodes, bad)
    with h5py.File(bad, "a") as f:
        edit(f["data/demo_1"].attrs)
    with pytest.raises((EpisodeError, SceneError), match=message) as info:
        load_sequences(bad)
    assert str(bad) in str(info.value)


def test_shared_control_episodes_given_as_data_are_refused(assisted: str, tmp_path) -> None:
    """The mode of every episode is read (only that attribute) before any training."""
    from sa_arm.errors import DataFileError
    from sa_arm.policy.intent_train import IntentTrainConfig, train_intent

    out = tmp_path / "i.pt"
    with pytest.raises(DataFileError, match=r"holds 5 linear-aggressive episodes; the intent"):
        train_intent(IntentTrainConfig(data=assisted, out=str(out), progress=False))
    assert not out.exists()


def test_episodes_of_one_unnamed_operator_still_get_a_validation_split(
    episodes: str, caplog: pytest.LogCaptureFixture
) -> None:
    """A plug-in operator's episodes record no participant (all ""): whole participants cannot
    be held out, so a tenth of the episodes are (at least one), with a warning; named
    participants are still split by person."""
    import dataclasses
    import logging

    from sa_arm.policy.intent_train import split_participants

    s = load_sequences(episodes)
    assert len(np.unique(s.participant)) > 1
    train, val = split_participants(s, 1, 0)
    assert not set(s.participant[train]) & set(s.participant[val])  # by person
    unnamed = dataclasses.replace(s, participant=np.array([""] * len(s)))
    with caplog.at_level(logging.WARNING):
        train, val = split_participants(unnamed, 2, 0)
    assert len(val) == 1 and len(train) == len(s) - 1  # max(1, round(0.1 * 6))
    assert sorted([*train, *val]) == list(range(len(s)))
    assert "holds out 1 of 6 episodes" in caplog.text
    assert split_participants(unnamed, 0, 0)[1].size == 0  # none asked for: none held out
