"""``sa-arm bench``: the JSON contract, and BLAS limited to one thread while providers run."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

import sa_arm.bench as bench


def _blas_probe() -> dict[str, Any]:
    from threadpoolctl import threadpool_info

    blas = [d["num_threads"] for d in threadpool_info() if d["user_api"] == "blas"]
    return {"probe.blas_threads": {"median": float(max(blas)), "p99": 0.0, "unit": "threads"}}


def test_bench_contract_and_one_blas_thread(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(
        bench,
        "PROVIDERS",
        ("sa_arm.bench:baseline_figures", "test_bench:_blas_probe", "no_such_module:f"),
    )
    monkeypatch.syspath_prepend(__file__.rsplit("/", 1)[0])
    out = bench.run_bench()
    base = out["figures"]["baseline.numpy_us"]
    assert set(base) >= {"median", "p99", "unit"} and base["median"] > 0
    assert out["figures"]["probe.blas_threads"]["median"] == 1.0
    assert out["machine"]["blas_threads"] == 1
    assert "no_such_module:f" in out["skipped"]


def test_only_selects_by_module_path_and_always_keeps_the_baseline() -> None:
    # "arm" must not match the package name "sa_arm" itself (it used to select everything)
    assert bench.selected_providers("arm") == [
        "sa_arm.bench:baseline_figures",
        "sa_arm.worlds.arm.bench:bench_figures",
        "sa_arm.arm_bench:bench_shared_arm",
    ]
    assert bench.selected_providers("intent") == [
        "sa_arm.bench:baseline_figures",
        "sa_arm.policy.intent_bench:bench_intent",
    ]
    assert bench.selected_providers("baseline") == ["sa_arm.bench:baseline_figures"]
    assert bench.selected_providers(None) == list(bench.PROVIDERS)


def test_only_that_selects_nothing_names_the_providers() -> None:
    from sa_arm.errors import UnknownNameError

    with pytest.raises(UnknownNameError, match=r"bench --only 'armm'.*worlds\.arm\.bench"):
        bench.selected_providers("armm")


def test_probe_is_timed_among_the_calls_and_its_spread_is_reported() -> None:
    calls: list[int] = []
    samples, probe = bench.timed_with_probe(lambda: calls.append(1), 120, warmup=3, every=50)
    assert len(calls) == 123 and samples.shape == (120,)
    assert probe.shape == (3,) and (probe > 0).all()  # before calls 0, 50 and 100
    fig = bench.figure(samples, "us", np.array([1.0, 5.0, 2.0]), batch=1)
    assert fig["probe_us"] == 2.0 and fig["batch"] == 1
    assert "probe_us" not in bench.figure(samples, "us")
    spread = bench.probe_spread({"a": fig, "b": {**fig, "probe_us": 3.0}, "c": {"median": 1.0}})
    assert spread == {"min_us": 2.0, "max_us": 3.0, "ratio": 1.5}
    assert bench.probe_spread({"c": {"median": 1.0}}) is None


def test_every_rate_figure_s_p99_is_its_slow_tail() -> None:
    """The p99 of a rate is the rate at the 99th-percentile time (``rate_figure``): never above
    the median rate. The motion figures took the 99th percentile of the rates, the fast tail."""
    from sa_arm.expert.bench import bench_motion

    figs = bench_motion(calls=120, batch=64, repeats=30)
    rates = {k: v for k, v in figs.items() if v["unit"] == "1/s"}
    assert len(rates) == 3
    for name, fig in rates.items():
        assert fig["p99"] <= fig["median"], name


def test_bench_shows_each_provider_as_it_runs(capsys: pytest.CaptureFixture[str]) -> None:
    """A full bench runs for minutes: each provider prints a line as it starts and one with its
    time (before, nothing until the end)."""
    payload = bench.run_bench("bench:baseline_figures", progress=True)
    assert "baseline.numpy_us" in payload["figures"]
    err = capsys.readouterr().err.splitlines()
    assert err[0] == "bench [1/1] sa_arm.bench:baseline_figures ..."
    assert err[1].startswith("bench [1/1] sa_arm.bench:baseline_figures: ") and len(err) == 2
