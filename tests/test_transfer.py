"""``sa-arm transfer``: both worlds on identical episodes, one row per mode, the ratios."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest

from sa_arm.study import EvaluateConfig, evaluate
from sa_arm.transfer_eval import TransferConfig, transfer

EPISODES = 2


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict[str, Any], Path]:
    out = tmp_path_factory.mktemp("transfer")
    cfg = TransferConfig(
        json=str(out / "transfer.json"),
        markdown=str(out / "transfer.md"),
        modes="direct,learned-linear",
        episodes=EPISODES,
        backend="serial",
    )
    return transfer(cfg, progress=False), out


def test_json_on_disk_is_the_payload_with_a_row_per_mode(run: tuple[dict[str, Any], Path]) -> None:
    payload, out = run
    on_disk = json.loads((out / "transfer.json").read_text())
    assert [r["mode"] for r in on_disk["results"]] == ["direct", "learned-linear"]
    assert on_disk["config"]["modes"] == ["direct", "learned-linear"]
    table = (out / "transfer.md").read_text().splitlines()
    assert [line.split("|")[1].strip() for line in table[2:4]] == ["direct", "learned-linear"]
    for r in payload["results"]:
        assert r["planar"]["world"] == "planar" and r["arm"]["world"] == "arm"
        assert r["planar"]["episodes"] == r["arm"]["episodes"] == EPISODES


def test_rows_are_those_of_sa_arm_evaluate_on_the_same_episodes(
    run: tuple[dict[str, Any], Path], tmp_path: Path
) -> None:
    """Each world's row is what ``sa-arm evaluate`` gives for that mode alone: the same
    episodes (scenes, people, seeds), and running the modes in one pool mixes nothing."""
    payload, _ = run
    row = payload["results"][1]
    for world in ("planar", "arm"):
        alone = evaluate(
            EvaluateConfig(
                json=str(tmp_path / f"{world}.json"),
                world=world,
                modes="learned-linear",
                episodes=EPISODES,
                backend="serial",
            ),
            progress=False,
        )["results"][0]
        for key, value in alone.items():
            assert row[world][key] == pytest.approx(value, nan_ok=True), (world, key)


def test_ratios_and_advantage_follow_from_the_rows(run: tuple[dict[str, Any], Path]) -> None:
    payload, _ = run
    for r in payload["results"]:
        p, a = r["planar"], r["arm"]
        assert r["success_ratio"] == pytest.approx(a["success_rate"] / p["success_rate"])
        if p["success_rate"] == a["success_rate"] == 1.0:  # every episode paired
            assert r["paired_episodes"] == EPISODES
            t_arm = a["completion_time_excl_primitives_mean"]
            t_planar = p["completion_time_excl_primitives_mean"]
            assert r["completion_time_ratio"] == pytest.approx(t_arm / t_planar)
        # the arm's vertical grasp and place take seconds; the planar world's are a few steps
        assert a["primitive_time_mean"] > 2 * p["primitive_time_mean"] > 0.0
        assert math.isfinite(a["tracking_rms_m"]) and a["tracking_rms_m"] < 0.01
    d, ll = payload["results"]
    for world in ("planar", "arm"):
        assert payload["advantage_over_direct_s"]["learned-linear"][world] == pytest.approx(
            d[world]["completion_time_excl_primitives_mean"]
            - ll[world]["completion_time_excl_primitives_mean"]
        )


def test_paired_advantage_is_the_mean_difference_on_common_episodes(
    run: tuple[dict[str, Any], Path],
) -> None:
    payload, out = run
    d, ll = payload["results"]
    paired = payload["advantage_over_direct_paired"]["learned-linear"]
    for world in ("planar", "arm"):
        both = d[world]["success_rate"] == ll[world]["success_rate"] == 1.0
        if both:  # same episodes: the mean of the differences is the difference of the means
            assert paired[world]["n"] == EPISODES
            assert paired[world]["mean"] == pytest.approx(
                payload["advantage_over_direct_s"]["learned-linear"][world]
            )
        assert paired[world]["n"] <= EPISODES
    assert "| learned-linear | " in (out / "transfer.md").read_text().split("same episodes")[1]


@pytest.mark.parametrize("rescue", [True, False])
def test_the_rescue_switch_reaches_every_job(monkeypatch: pytest.MonkeyPatch, rescue: bool) -> None:
    import sa_arm.transfer_eval as tr
    from sa_arm.transfer_eval import TransferConfig

    seen = []

    class _StopError(Exception):
        pass

    def make_jobs(world, mode, specs, operator, mode_config, **kw):
        seen.append((world, mode_config.rescue))
        if len(seen) == 4:
            raise _StopError
        return []

    monkeypatch.setattr(tr, "make_jobs", make_jobs)
    with pytest.raises(_StopError):
        tr.transfer(TransferConfig(json="", modes="direct,learned", episodes=1, rescue=rescue))
    assert seen == [(w, rescue) for _ in range(2) for w in ("planar", "arm")]


def test_transfer_passes_checkpoint_overrides_to_both_worlds(tmp_path):
    import pytest

    from sa_arm.errors import CheckpointError
    from sa_arm.transfer_eval import TransferConfig, transfer

    missing = tmp_path / "mine.pt"
    cfg = TransferConfig(
        json=str(tmp_path / "t.json"),
        markdown=None,
        modes="learned",
        episodes=1,
        backend="serial",
        arbitration=str(missing),
    )
    with pytest.raises(CheckpointError, match=f"--arbitration {missing}: no such checkpoint file"):
        transfer(cfg, progress=False)
    assert not (tmp_path / "t.json").exists()


def test_the_markdown_goes_beside_the_json_unless_given_or_turned_off() -> None:
    from sa_arm.transfer_eval import markdown_path

    assert markdown_path(TransferConfig(json="/x/run.json")) == "/x/run.md"
    assert markdown_path(TransferConfig(json="/x/run.json", markdown="/y/t.md")) == "/y/t.md"
    assert markdown_path(TransferConfig(json="/x/run.json", markdown=None)) is None
