"""``sa-arm aggregate`` warm-starts each round from the arbiter of the round before (DAgger)."""

from __future__ import annotations

import torch

import sa_arm.aggregation as agg
from sa_arm.policy.arbitration import ArbitrationNet
from sa_arm.policy.intent import IntentNet, IntentNetConfig
from sa_arm.policy.motion import MotionNet, MotionNetConfig


def _tiny_run(tmp_path, monkeypatch) -> agg.AggregateConfig:
    """A 1-round aggregation of 1 + 1 short episodes on tiny untrained nets, as in
    test_shared's aggregation tests."""
    torch.manual_seed(0)
    ip, mp = tmp_path / "intent.pt", tmp_path / "motion.pt"
    IntentNet(IntentNetConfig(hidden=16, channels=(4, 4))).save(ip, {}, "test")
    MotionNet(MotionNetConfig(hidden=(32, 32))).save(mp, {}, "test")
    real_jobs = agg.make_jobs  # short episodes: the untrained nets would run to the time limit
    monkeypatch.setattr(agg, "make_jobs", lambda *a, **k: real_jobs(*a, **k, max_steps=40))
    return agg.AggregateConfig(
        out=str(tmp_path / "run"),
        rounds=1,
        episodes_per_round=1,
        pretrain_episodes=1,
        pretrain_epochs=1,
        round_epochs=1,
        intent=str(ip),
        motion=str(mp),
    )


def test_round_r_is_trained_from_the_checkpoint_of_round_r_minus_1(tmp_path, monkeypatch):
    """The module docstring: round 0 is pretrained (from scratch), round r is "retrained,
    warm-started from round r - 1". The net each training starts from is copied when
    ``train_arbiter`` is called (training changes it in place): round 0's is None, round 1's
    holds exactly the weights saved in ``round_0.pt``."""
    cfg = _tiny_run(tmp_path, monkeypatch)
    started_from: list[dict[str, torch.Tensor] | None] = []
    real = agg.train_arbiter

    def recording(episodes, settings, net=None, progress=None, validation=None):
        started_from.append(
            None if net is None else {k: v.clone() for k, v in net.state_dict().items()}
        )
        return real(episodes, settings, net, progress, validation=validation)

    monkeypatch.setattr(agg, "train_arbiter", recording)
    agg.aggregate(cfg, progress=False)
    assert len(started_from) == 2
    assert started_from[0] is None
    warm = started_from[1]
    assert warm is not None
    saved, _ = ArbitrationNet.load(tmp_path / "run" / "round_0.pt")
    assert warm.keys() == saved.state_dict().keys()
    for k, v in saved.state_dict().items():
        assert torch.equal(warm[k], v), k


def test_a_run_killed_in_round_1_keeps_round_0_s_report_and_its_config(tmp_path, monkeypatch):
    """Killed after round 0 trained (while round 1 collects): ``aggregate.json`` already holds
    round 0's training report, and a rerun under another seed is refused (before the fix the
    summary was first written after round 1, and such a rerun mixed two runs)."""
    import json

    import pytest

    cfg = _tiny_run(tmp_path, monkeypatch)
    real_collect = agg.Aggregation.collect

    def killed_in_round_1(self, r, n):
        if r == 1:
            raise KeyboardInterrupt  # the kill
        return real_collect(self, r, n)

    monkeypatch.setattr(agg.Aggregation, "collect", killed_in_round_1)
    with pytest.raises(KeyboardInterrupt):
        agg.aggregate(cfg, progress=False)
    summary = json.loads((tmp_path / "run" / "aggregate.json").read_text())
    (round_0,) = summary["rounds"]
    assert round_0["round"] == 0 and round_0["training"]["train_episodes"] >= 1
    with pytest.raises(ValueError, match=r"holds a run with another configuration \(seed 0 -> 1\)"):
        agg.aggregate(agg.AggregateConfig(**{**cfg.__dict__, "seed": 1}), progress=False)
    monkeypatch.setattr(agg.Aggregation, "collect", real_collect)
    resumed = agg.aggregate(cfg, progress=False)  # the same settings resume
    assert resumed["rounds"][0]["training"] == round_0["training"]
    assert [e["round"] for e in resumed["rounds"]] == [0, 1]


def test_a_resume_with_other_weights_at_the_same_path_is_refused(tmp_path, monkeypatch):
    """Round 0 ran with one intent network; the file at the same path now holds other weights.
    The finished rounds' episodes and labels came from the old weights, so resuming is refused
    (before, it went on and relabelled the old episodes with the new network)."""
    import pytest

    from sa_arm.errors import CheckpointError

    cfg = _tiny_run(tmp_path, monkeypatch)
    agg.aggregate(agg.AggregateConfig(**{**cfg.__dict__, "rounds": 0}), progress=False)
    torch.manual_seed(1)
    IntentNet(IntentNetConfig(hidden=16, channels=(4, 4))).save(cfg.intent, {}, "test")
    before = sorted(p.name for p in (tmp_path / "run").iterdir())
    with pytest.raises(
        CheckpointError, match=r"round_0\.pt: its round was run with another intent"
    ):
        agg.aggregate(cfg, progress=False)
    assert sorted(p.name for p in (tmp_path / "run").iterdir()) == before


def test_a_validation_episode_stays_one_in_every_later_round(tmp_path, monkeypatch):
    """Each training of the run sees the same episodes as validation: round 0's validation
    episode is still one in rounds 1 and 2, and each round adds its own (before, the split was
    drawn afresh each round, so a warm-started arbiter was selected on episodes it had trained
    on)."""
    cfg = _tiny_run(tmp_path, monkeypatch)
    cfg = agg.AggregateConfig(
        **{**cfg.__dict__, "rounds": 2, "pretrain_episodes": 6, "episodes_per_round": 5}
    )
    seen: list[tuple[list, list[bool]]] = []
    real = agg.train_arbiter

    def recording(episodes, settings, net=None, progress=None, validation=None):
        seen.append((list(episodes), list(validation)))
        return real(episodes, settings, net, progress, validation=validation)

    monkeypatch.setattr(agg, "train_arbiter", recording)
    agg.aggregate(cfg, progress=False)
    assert [len(e) for e, _ in seen] == [6, 11, 16]
    assert [sum(v) for _, v in seen] == [1, 2, 3]  # round(0.15 n) of each round's n >= 5

    def valid_alphas(episodes, flags):
        return [e.alpha.tobytes() + e.a_u.tobytes() for e, f in zip(episodes, flags) if f]

    first = valid_alphas(*seen[0])
    assert set(first) <= set(valid_alphas(*seen[1])) and set(first) <= set(valid_alphas(*seen[2]))
    assert set(valid_alphas(*seen[1])) <= set(valid_alphas(*seen[2]))


def test_the_people_take_turns_across_rounds():
    """The shipped recipe's 100 + 4 x 30 episodes by the 19 training participants: every person
    has 11 or 12 (before, each round restarted at the first person: 8 episodes for the first
    eleven, 4 for the rest in rounds 1-4)."""
    from collections import Counter

    cfg = agg.AggregateConfig()
    n = [cfg.pretrain_episodes] + [cfg.episodes_per_round] * cfg.rounds
    people = Counter(s.participant for r, k in enumerate(n) for s in agg.round_specs(cfg, r, k))
    assert len(people) == 19 and sum(people.values()) == 220
    assert set(people.values()) == {11, 12}
