"""Cell metrics of ``sa-arm evaluate`` from episode attributes, against values worked by hand."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from sa_arm.evaluation import STALL_TIME, mean_ci95, summarize


def _episode(outcome: str, time: float, still: float, **extra: Any) -> dict[str, Any]:
    return {
        "outcome": outcome,
        "success": outcome == "success",
        "completion_time": time,
        "path_length": 0.5,
        "disagreement_deg_mean": 10.0,
        "alpha_mean": 0.5,
        "still_time_at_end": still,
        **extra,
    }


def test_mean_ci95_is_the_student_t_interval() -> None:
    mean, half = mean_ci95([1.0, 2.0, 3.0])
    # sd 1, n 3: t_{0.975, 2} = 4.302652729911275 (tables), half-width t sd / sqrt(3)
    assert mean == 2.0 and half == pytest.approx(4.302652729911275 / math.sqrt(3.0))
    assert math.isnan(mean_ci95([4.0])[1]) and math.isnan(mean_ci95([])[0])


def test_times_are_over_successes_and_stalls_are_long_still_failures() -> None:
    attrs = [
        _episode("success", 4.0, 2.0),
        _episode("success", 6.0, 9.0),  # still at the end of a success (the place) is no stall
        _episode("timeout", 30.0, 25.0),  # stuck
        _episode("timeout", 30.0, STALL_TIME - 0.05),  # slow, not stuck
        _episode("wrong_object", 3.0, STALL_TIME),  # failed and still for the threshold
    ]
    row = summarize(attrs, "planar", "open", "direct")
    assert row["success_rate"] == pytest.approx(2 / 5)
    assert row["completion_time_mean"] == 5.0 and row["completion_time_median"] == 5.0
    assert row["outcomes"] == {"success": 2, "timeout": 2, "wrong_object": 1}
    assert row["stalled_episodes"] == 2
    # episodes written before the field existed count as not stalled
    old = [{k: v for k, v in a.items() if k != "still_time_at_end"} for a in attrs]
    assert summarize(old, "planar", "open", "direct")["stalled_episodes"] == 0


def test_the_markdown_table_has_stalls_and_rescued_columns() -> None:
    from sa_arm.evaluation import markdown_table

    episodes = [
        _episode("timeout", 30.0, 25.0, rescue_time=0.0),
        _episode("success", 6.0, 0.5, rescue_time=1.25),
        _episode("success", 5.0, 0.5, rescue_time=0.05),
    ]
    row = summarize(episodes, "arm", "obstacles", "learned")
    assert row["rescued_episodes"] == 2 and row["stalled_episodes"] == 1
    head, rule, line = markdown_table([row]).splitlines()
    assert head.endswith("| stalls | rescued |") and rule.count("---") == head.count("|") - 1
    assert line.endswith("| 1 | 2 |")
    # a mode without pi_r has no rescue_time: 0 rescued
    assert (
        summarize([_episode("success", 5.0, 0.5)], "arm", "open", "direct")["rescued_episodes"] == 0
    )


def test_a_mode_without_a_success_tabulates_after_a_json_round_trip(tmp_path) -> None:
    """No success: the time and path means are NaN, written as null, read back as None."""
    import json

    from sa_arm.evaluation import markdown_table, write_json

    row = summarize([_episode("timeout", 30.0, 25.0)] * 3, "planar", "obstacles", "learned")
    write_json(tmp_path / "r.json", {"results": [row]})
    back = json.loads((tmp_path / "r.json").read_text())["results"][0]
    assert back["completion_time_mean"] is None and back["path_length_mean"] is None
    line = markdown_table([back]).splitlines()[2]
    assert line.startswith("| planar | obstacles | learned | 3 | 0.0 % | - | - | ")
    assert markdown_table([back]) == markdown_table([row])
    assert [p.name for p in tmp_path.iterdir()] == ["r.json"]  # no temporary file left


def test_a_run_of_no_episodes_is_refused_by_the_library_too():
    from sa_arm.parallel import map_jobs
    from sa_arm.study import EvaluateConfig, evaluate

    with pytest.raises(ValueError, match="episodes: expected at least 1, got 0"):
        evaluate(EvaluateConfig(episodes=0), progress=False)
    with pytest.raises(ValueError, match="workers: expected at least 1, got 0"):
        map_jobs(abs, [1, -2], backend="serial", workers=0, progress=False)


def test_an_evaluation_runs_on_a_users_scene_set_of_its_family(tmp_path):
    from sa_arm.errors import SceneError
    from sa_arm.scene import evaluation_scenes, sample_scenes, save_scene_set
    from sa_arm.study import EvaluateConfig, evaluate

    mine = tmp_path / "fresh.json"
    scenes = sample_scenes("obstacles", 2, 20261217)
    save_scene_set(mine, scenes)
    assert [s.to_dict() for s in evaluation_scenes("obstacles", mine)] == [
        s.to_dict() for s in scenes
    ]
    cfg = EvaluateConfig(
        scenes="obstacles", episodes=2, backend="serial", scene_set=str(mine), modes="direct"
    )
    r = evaluate(cfg, progress=False)
    assert r["config"]["scene_set"] == str(mine) and r["results"][0]["episodes"] == 2
    with pytest.raises(SceneError, match="holds obstacles scenes, the run is --scenes open"):
        evaluate(EvaluateConfig(scenes="open", episodes=1, scene_set=str(mine)), progress=False)


def test_the_recorded_config_runs_the_same_evaluation_again():
    """``config`` in evaluate's JSON holds the flags as given: fed back, they give the same
    results (before, a run without --scene-set recorded ``scene_set: "open"``, a value the
    flag refuses as no such file)."""
    import dataclasses
    import json

    from sa_arm.study import EvaluateConfig, evaluate

    cfg = EvaluateConfig(scenes="open", episodes=1, backend="serial", modes="direct")
    first = json.loads(json.dumps(evaluate(cfg, progress=False)))
    fields = {f.name for f in dataclasses.fields(EvaluateConfig)}
    given = {k: v for k, v in first["config"].items() if k in fields}
    given["modes"] = ",".join(given["modes"])  # recorded expanded, as a list
    again = EvaluateConfig(**given)
    assert again.scene_set is None
    assert json.dumps(evaluate(again, progress=False)["results"]) == json.dumps(first["results"])


def _pair(index: int, success: bool, time: float, angle: float) -> dict[str, Any]:
    return {
        "index": index,
        "success": success,
        "completion_time": time,
        "disagreement_deg_mean": angle,
    }


def test_paired_comparison_pairs_times_on_successes_and_angles_on_every_defined_episode() -> None:
    from sa_arm.evaluation import paired_comparison

    a = [
        _pair(0, True, 5.0, 20.0),
        _pair(1, True, 4.0, 12.0),
        _pair(2, False, 30.0, 40.0),  # failed: no time, but its angle is paired
        _pair(3, True, 6.0, math.nan),  # no step where both commands move: no angle
        _pair(9, True, 1.0, 1.0),  # not run by b: never paired
    ]
    b = [
        _pair(3, True, 5.0, 10.0),
        _pair(2, True, 6.0, 30.0),
        _pair(1, True, 4.5, 10.0),
        _pair(0, True, 4.0, 15.0),
    ]
    p = paired_comparison(a, b)
    # times on indices 0, 1, 3: +1.0, -0.5, +1.0; angles on 0, 1, 2: +5, +2, +10 degrees
    assert p["pairs"] == 3 and p["difference_mean"] == pytest.approx(0.5)
    assert p["disagreement_pairs"] == 3
    assert p["disagreement_difference_mean"] == pytest.approx(17.0 / 3.0)
    # (5, 2, 10) about their mean 17/3: squared deviations (4 + 121 + 169) / 9 = 98/3
    sd = math.sqrt((98.0 / 3.0) / 2.0)
    assert p["disagreement_difference_ci95"] == pytest.approx(4.302652729911275 * sd / math.sqrt(3))
    # Wilcoxon exact, two-sided, all 3 differences positive: p = 2 / 2^3
    assert p["disagreement_wilcoxon_p"] == pytest.approx(0.25)


def test_paired_comparisons_set_each_learned_mode_against_the_others_and_overrides() -> None:
    from sa_arm.evaluation import paired_comparisons

    ep = [_pair(0, True, 5.0, 10.0), _pair(1, True, 4.0, 12.0)]
    modes = ["direct", "learned", "learned+override", "linear-timid", "learned-linear"]
    names = list(paired_comparisons({m: ep for m in modes}))
    assert names == [
        "learned-vs-direct",
        "learned-vs-linear-timid",
        "learned+override-vs-direct",
        "learned+override-vs-linear-timid",
        "learned-linear-vs-direct",
        "learned-linear-vs-linear-timid",
        "learned+override-vs-learned",
    ]


def test_each_mean_is_over_the_episodes_its_definition_names() -> None:
    """The module docstring: path length and the completion-time figures are over the
    successful episodes; disagreement, alpha, ``g*`` error and override time are over every
    episode, a NaN disagreement (no step where both commands move) being left out. Two
    successes and one timeout with different values tell the two sets apart."""
    fields = ("path_length", "disagreement_deg_mean", "alpha_mean", "goal_error_reach")
    attrs = [
        _episode(outcome, time, 0.5, override_time=override, **dict(zip(fields, values)))
        for outcome, time, override, values in [
            ("success", 4.0, 1.0, (0.4, 10.0, 0.2, 0.1)),
            ("success", 6.0, 2.0, (0.6, 20.0, 0.4, 0.3)),
            ("timeout", 30.0, 6.0, (2.0, 60.0, 0.9, 0.8)),
        ]
    ]
    row = summarize(attrs, "planar", "open", "linear-timid+override")
    assert row["path_length_mean"] == pytest.approx(0.5)  # (0.4 + 0.6) / 2, successes
    assert row["completion_time_mean"] == pytest.approx(5.0)
    # numpy's linear interpolation of [4, 6] at 0.9: 4 + 0.9 (6 - 4)
    assert row["completion_time_p90"] == pytest.approx(5.8)
    assert row["disagreement_deg_mean"] == pytest.approx(30.0)  # (10 + 20 + 60) / 3, all
    assert row["alpha_mean"] == pytest.approx(0.5)  # (0.2 + 0.4 + 0.9) / 3
    assert row["goal_error_reach"] == pytest.approx(0.4)  # (0.1 + 0.3 + 0.8) / 3
    assert row["override_time_mean"] == pytest.approx(3.0)  # (1 + 2 + 6) / 3
    # An episode with no step where both commands move has a NaN angle: it is left out.
    nan_angle = _episode("timeout", 30.0, 0.5, disagreement_deg_mean=math.nan, alpha_mean=0.5)
    row = summarize([*attrs, nan_angle], "planar", "open", "linear-timid")
    assert row["disagreement_deg_mean"] == pytest.approx(30.0)
    assert row["alpha_mean"] == pytest.approx(0.5)  # (0.2 + 0.4 + 0.9 + 0.5) / 4
    assert row["goal_error_reach"] == pytest.approx(0.4)  # the new episode has none
    # Modes without an intent model or an override record neither: NaN, not 0.
    row = summarize([_episode("success", 5.0, 0.5)] * 2, "planar", "open", "direct")
    assert math.isnan(row["goal_error_reach"]) and math.isnan(row["override_time_mean"])
    # Ten successes of 1 ... 10 s: the 90th percentile is 1 + 0.9 * 9 = 9.1 s.
    ten = [_episode("success", float(t), 0.5) for t in range(1, 11)]
    assert summarize(ten, "planar", "open", "direct")["completion_time_p90"] == pytest.approx(9.1)


def test_the_signed_rank_test_sees_time_differences_equal_in_steps_as_ties() -> None:
    """``length * DT`` gives 0.05 s differences that differ in their last bits (101 * 0.05 -
    100 * 0.05 != 21 * 0.05 - 20 * 0.05); ranked as floats they are distinct and their tie is
    broken. The p-value must be that of the same test on whole steps."""
    from scipy import stats

    from sa_arm.constants import DT
    from sa_arm.evaluation import paired_comparison
    from sa_arm.signed_rank import signed_rank_p

    rng = np.random.default_rng(0)
    steps_b = rng.integers(20, 200, 80).tolist()
    steps_a = [n + int(k) for n, k in zip(steps_b, rng.integers(-2, 5, 80))]
    assert len({(x * DT) - (y * DT) for x, y in zip(steps_a, steps_b) if x - y == 1}) > 1
    a = [_pair(i, True, n * DT, 1.0) for i, n in enumerate(steps_a)]
    b = [_pair(i, True, n * DT, 1.0) for i, n in enumerate(steps_b)]
    whole = signed_rank_p([x - y for x, y in zip(steps_a, steps_b)])
    assert paired_comparison(a, b)["wilcoxon_p"] == pytest.approx(whole, rel=1e-12)
    # the same test as scipy's exact permutation test on whole steps (all 2^12 sign flips)
    few_a, few_b = steps_a[:12], steps_b[:12]
    d = [x - y for x, y in zip(few_a, few_b)]
    perm = stats.wilcoxon(d, method=stats.PermutationMethod(n_resamples=10**6)).pvalue
    got = paired_comparison(
        [_pair(i, True, n * DT, 1.0) for i, n in enumerate(few_a)],
        [_pair(i, True, n * DT, 1.0) for i, n in enumerate(few_b)],
    )["wilcoxon_p"]
    assert got == pytest.approx(perm, rel=1e-12)
