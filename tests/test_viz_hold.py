"""``--hold`` of ``sa-arm view`` and ``sa-arm replay``: a non-finite value is refused naming the
flag before any work; a huge finite one holds without overflowing ``time.sleep``.

It used to run the episode or write the HTML first, then fail with an ``OverflowError``
traceback (inf, 1e300) or ``Invalid value NaN`` naming no flag.
"""

from __future__ import annotations

import pytest

from sa_arm.cli import main

MAX_SLEEP = 9.2e9
"""Roughly the longest ``time.sleep`` argument [s] CPython accepts (its C time type)."""


class _NoWork:
    """Stands in for the server, the episode and the file loader: calling it fails the test."""

    def __init__(self, *args: object, **kwargs: object) -> None:
        raise AssertionError("work started before --hold was checked")


@pytest.mark.parametrize("value", ["inf", "-inf", "nan"])
def test_view_refuses_a_non_finite_hold_first(value, capsys, monkeypatch) -> None:
    import sa_arm.viz.live as live
    import sa_arm.viz.server

    monkeypatch.setattr(sa_arm.viz.server, "MeshcatServer", _NoWork)
    monkeypatch.setattr(live, "run_episode", _NoWork)
    assert main(["view", "--max-steps", "5", "--hold", value]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("sa-arm view: error: --hold: expected a finite number")
    assert len(err.splitlines()) == 1


@pytest.mark.parametrize("value", ["inf", "nan"])
def test_replay_refuses_a_non_finite_hold_before_reading_or_writing(
    value, tmp_path, capsys, monkeypatch
) -> None:
    import sa_arm.viz.replay as replay

    monkeypatch.setattr(replay, "load_track", _NoWork)
    out = tmp_path / "sub" / "z.html"
    assert main(["replay", str(tmp_path / "missing.h5"), "--hold", value, "--html", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("sa-arm replay: error: --hold: expected a finite number")
    assert "missing.h5" not in err and not out.exists()


def test_a_huge_finite_hold_sleeps_in_slices(monkeypatch) -> None:
    """1e300 s is a valid, practically endless hold: every sleep stays in time.sleep's range
    (Ctrl-C ends it, quietly); a short hold sleeps exactly its length (on a fake clock)."""
    import sa_arm.viz.replay as replay

    clock = [1000.0]
    slept: list[float] = []

    def sleep(seconds: float) -> None:
        slept.append(seconds)
        clock[0] += seconds
        if len(slept) == 3:
            raise KeyboardInterrupt

    monkeypatch.setattr(replay.time, "sleep", sleep)
    monkeypatch.setattr(replay.time, "monotonic", lambda: clock[0])
    replay._hold(1e300)
    assert len(slept) == 3 and all(0 < s < MAX_SLEEP for s in slept)
    slept.clear()
    replay._hold(0.25)
    assert slept == [pytest.approx(0.25)]
