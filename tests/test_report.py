"""The report's robustness section: corrupted operators and another operator family, the same
episodes as E1."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from sa_arm.report import (
    CORRUPTIONS,
    OTHER_OPERATOR,
    ROBUSTNESS_MODES,
    ReportConfig,
    _evaluate,
    _robustness_section,
)


def test_robustness_section_runs_every_corruption_on_the_clean_episodes(tmp_path: Path) -> None:
    cfg = ReportConfig(out=str(tmp_path), episodes=3, backend="serial")
    clean = _evaluate(cfg, "open", ["direct"])
    text = "\n".join(_robustness_section(cfg, tmp_path, clean))
    for c in CORRUPTIONS:
        assert f"### {c}" in text
        res = json.loads(
            (tmp_path / f"robustness_{c.replace(':', '_').replace('.', '')}.json").read_text()
        )
        assert res["config"]["corruption"] == c
        assert [r["mode"] for r in res["results"]] == list(ROBUSTNESS_MODES)
        # the same scenes, people and seeds as the clean run: only the commands differ
        dirty = res["episodes"]["direct"]
        assert dirty["index"] == clean["episodes"]["direct"]["index"]
        assert dirty["participant"] == clean["episodes"]["direct"]["participant"]
        assert dirty["path_length"] != clean["episodes"]["direct"]["path_length"]
    # the other operator family, in both scene families, on the E1 episode indices
    for scenes in ("open", "obstacles"):
        assert f"#### {scenes}" in text
        res = json.loads((tmp_path / f"robustness_pursuit_{scenes}.json").read_text())
        assert res["config"]["operator"] == OTHER_OPERATOR and res["config"]["scenes"] == scenes
        assert [r["mode"] for r in res["results"]] == list(ROBUSTNESS_MODES)
        assert res["episodes"]["direct"]["index"] == clean["episodes"]["direct"]["index"]
    # reuse reads the files instead of recomputing
    again = _robustness_section(
        ReportConfig(out=str(tmp_path), episodes=3, reuse=True), tmp_path, clean
    )
    assert "\n".join(again) == text


def test_rescue_section_runs_the_same_obstacle_episodes_without_the_rescue(tmp_path: Path) -> None:
    from sa_arm.report import RESCUE_MODES, _rescue_section

    cfg = ReportConfig(out=str(tmp_path), episodes=3, backend="serial")
    rescued = _evaluate(cfg, "obstacles", RESCUE_MODES)
    text = "\n".join(_rescue_section(cfg, tmp_path, rescued))
    assert "### obstacles without the motion deadlock rescue" in text
    res = json.loads((tmp_path / "e1_obstacles_no_rescue.json").read_text())
    assert res["config"]["rescue"] is False and rescued["config"]["rescue"] is True
    assert [r["mode"] for r in res["results"]] == list(RESCUE_MODES)
    assert all(r["rescued_episodes"] == 0 for r in res["results"])
    assert res["episodes"]["direct"]["index"] == rescued["episodes"]["direct"]["index"]
    for m in RESCUE_MODES:
        assert f"| {m}: rescue - no rescue | " in text


def test_a_zero_confidence_interval_prints_as_zero_not_as_missing() -> None:
    from sa_arm.report import _paired

    table = _paired(
        {
            "same": {
                "pairs": 3,
                "difference_mean": 0.0,
                "difference_ci95": 0.0,
                "wilcoxon_p": None,
            },
            "one": {
                "pairs": 1,
                "difference_mean": 0.5,
                "difference_ci95": None,
                "wilcoxon_p": None,
            },
        }
    )
    assert "| same | 3 | +0.00 | ± 0.00 | - |" in table
    assert "| one | 1 | +0.50 | ± - | - |" in table
    # no common pairs, as read back from the report's JSON (NaN written as null)
    none = {"pairs": 0, "difference_mean": None, "difference_ci95": None, "wilcoxon_p": None}
    assert "| none | 0 | - | ± - | - |" in _paired({"none": none})


def test_reuse_recomputes_a_payload_made_with_other_settings(tmp_path, capsys) -> None:
    from sa_arm.report import _cached

    path = tmp_path / "e1_open.json"
    path.write_text(json.dumps({"config": {"episodes": 4, "seed": 0}, "results": ["old"]}))
    made = []

    def make():
        made.append(1)
        return {"config": {"episodes": 6, "seed": 0}, "results": ["new"]}

    same = _cached(path, True, make, {"episodes": 4, "seed": 0})
    assert same["results"] == ["old"] and not made
    fresh = _cached(path, True, make, {"episodes": 6, "seed": 0})
    assert fresh["results"] == ["new"] and made == [1]
    assert "made with other settings (episodes 4 -> 6); recomputing" in capsys.readouterr().err
    assert json.loads(path.read_text())["results"] == ["new"]


def test_each_part_of_the_report_shows_its_progress(tmp_path, capsys) -> None:
    """A report runs for an hour or more: each part says when it starts and how long it took,
    or that it was reused (before, nothing was printed until the end)."""
    from sa_arm.report import _cached

    path = tmp_path / "e1_open.json"
    _cached(path, True, lambda: {"config": {"episodes": 6}, "results": ["new"]})
    _cached(path, True, lambda: {"config": {"episodes": 6}, "results": ["newer"]})
    err = capsys.readouterr().err.splitlines()
    assert err[0] == "sa-arm report: e1_open.json ..."
    assert err[1].startswith("sa-arm report: e1_open.json: done in ") and err[1].endswith(" s")
    assert err[2:] == ["sa-arm report: e1_open.json: reused"]


def test_report_settings_that_would_fail_late_are_refused_first(tmp_path) -> None:
    from sa_arm.errors import CheckpointError, UnknownNameError
    from sa_arm.report import ReportConfig, report, transfer_families

    with pytest.raises(UnknownNameError, match="unknown scene family 'mars'"):
        report(ReportConfig(out=str(tmp_path / "r"), transfer_scenes=("open,mars",)))
    with pytest.raises(CheckpointError, match="learned@5: no checkpoint"):
        report(ReportConfig(out=str(tmp_path / "r"), rounds=7))
    assert not (tmp_path / "r").exists()
    both = ReportConfig(transfer_scenes=("open,obstacles",))
    assert transfer_families(both) == ["open", "obstacles"]


def test_e3_runs_every_round_on_the_same_episodes_and_shows_the_longest_wrong_one() -> None:
    from sa_arm.report import e3_note, wrong_prediction_study

    study = wrong_prediction_study("open", ["learned@1", "learned@4"], 3, 0)
    (m1, ep1), (m4, ep4) = study["figure_episodes"]
    assert (m1, m4) == ("learned@1", "learned@4")
    for key in ("scene", "participant", "seed", "index"):
        assert ep1.attrs[key] == ep4.attrs[key]  # the same episode spec
    assert ep1.attrs["index"] == study["index"]
    first = study["wrong_by_episode"]["learned@1"]
    assert study["wrong_steps"]["learned@1"] == max(first.values())  # every one succeeds here
    for st in study["modes"].values():
        assert 0 <= st["wrong_steps"] <= st["reach_steps"] and st["success_rate"] == 1.0
        assert 0.0 <= st["alpha_right_mean"] <= 1.0
    note = e3_note(study)
    assert "| learned@1 |" in note and "| learned@4 |" in note


@pytest.mark.parametrize(
    ("text", "why"),
    [
        ("", "is not JSON"),
        ("[1, 2]", "is a JSON list"),
        ("{}", "is without 'results'"),
    ],
)
def test_reuse_recomputes_a_file_that_is_not_a_result(tmp_path, capsys, text, why) -> None:
    """An emptied or hand-edited cached file is named and recomputed, not a crash later."""
    from sa_arm.report import _cached

    path = tmp_path / "e1_open.json"
    path.write_text(text)
    fresh = _cached(path, True, lambda: {"config": {"episodes": 6}, "results": ["new"]})
    assert fresh["results"] == ["new"]
    assert f"e1_open.json {why}" in capsys.readouterr().err
    assert json.loads(path.read_text())["results"] == ["new"]


def test_reuse_keeps_a_result_without_config_like_the_loss_comparison(tmp_path) -> None:
    """``compare_losses`` returns results, paired and checkpoints but no config: reused."""
    from sa_arm.report import _cached

    path = tmp_path / "loss_comparison.json"
    path.write_text(json.dumps({"results": ["old"], "paired": {}, "checkpoints": {}}))
    kept = _cached(path, True, lambda: {"results": ["new"]}, {"episodes": 4})
    assert kept["results"] == ["old"]


def _rounds_result(times: dict[str, list[float]]) -> dict:
    """An E2-like result: per mode, episodes 0..n-1 all successful with these times [s]."""
    return {
        "episodes": {
            mode: {
                "index": list(range(len(t))),
                "success": [True] * len(t),
                "completion_time": t,
                "disagreement_deg_mean": [1.0] * len(t),
            }
            for mode, t in times.items()
        }
    }


def test_round_trend_flags_only_a_round_slower_than_the_one_before_beyond_its_ci() -> None:
    from sa_arm.report import round_trend

    base = [4.0, 4.5, 5.0, 5.5, 6.0, 4.2, 4.8, 5.1]
    jitter = [0.05, -0.05, 0.0, 0.05, -0.05, 0.0, 0.05, -0.05]  # mean 0: within its CI
    times = {
        "learned@1": base,
        "learned@2": [t + j for t, j in zip(base, jitter)],
        "learned@3": [t + 0.5 for t in base],  # every episode 0.5 s slower than round 2
        "learned@4": [t + 0.5 for t in base],
        "learned-linear@1": base,
        "learned-linear@2": [t - 0.2 for t in base],
        "learned-linear@3": [t - 0.2 + j for t, j in zip(base, jitter)],
        "learned-linear@4": [t - 0.3 for t in base],
    }
    trend = round_trend(_rounds_result(times), 4)
    assert trend["learned"]["increases"] == ["learned@3-vs-learned@2"]
    assert not trend["learned"]["non_increasing"]
    assert trend["learned-linear"]["non_increasing"]
    last = trend["learned-linear"]["last_vs_first"]["learned-linear@4-vs-learned-linear@1"]
    assert last["difference_mean"] == pytest.approx(-0.3) and last["pairs"] == 8
    # a mode missing a round is left out
    del times["learned@2"]
    assert set(round_trend(_rounds_result(times), 4)) == {"learned-linear"}


def test_a_fig2_panel_that_fails_is_said_in_the_report_not_dropped(
    tmp_path, capsys, monkeypatch
) -> None:
    """The heatmap panel's intent checkpoint is unreadable: the quiver panel is still drawn,
    and the report's markdown and stderr both say why the heatmaps are missing."""
    import sa_arm.policy.defaults as defaults
    from sa_arm.report import fig2_figures, fig2_sections

    real = defaults.default_checkpoint
    bad = tmp_path / "intent.pt"
    bad.write_bytes(b"not a checkpoint")

    def broken_intent(kind: str, scenes: str) -> Path:
        return bad if kind == "intent" else real(kind, scenes)

    monkeypatch.setattr(defaults, "default_checkpoint", broken_intent)
    figs = fig2_figures(tmp_path)
    assert "fig2_heatmaps" not in figs and Path(figs["fig2_quiver"]).is_file()
    assert str(bad) in figs["fig2_heatmaps_error"]
    text = "\n".join(fig2_sections(figs, tmp_path))
    assert "Fig. 2 (top): intent heatmaps\n\nNot drawn: " in text
    assert "![Fig. 2 (bottom): the motion policy](figures/fig2_quiver.png)" in text
    assert "intent heatmaps not drawn" in capsys.readouterr().err
