"""Crash-safe output (sa_arm.atomic): a target is always the old or the new complete file."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap

import pytest

from sa_arm.atomic import replacing, save_figure, write_text


def test_write_text_replaces_the_file_and_leaves_no_temporary(tmp_path) -> None:
    out = tmp_path / "sub" / "table.md"
    write_text(out, "old\n")
    write_text(out, "new\n")
    assert out.read_text() == "new\n"
    assert sorted(p.name for p in out.parent.iterdir()) == ["table.md"]


def test_an_error_inside_the_block_keeps_the_old_file(tmp_path) -> None:
    out = tmp_path / "results.json"
    out.write_text("complete")
    with pytest.raises(RuntimeError), replacing(out, copy=False) as tmp:
        tmp.write_text("half")
        raise RuntimeError("killed by the caller")
    assert out.read_text() == "complete"
    assert [p.name for p in tmp_path.iterdir()] == ["results.json"]


def test_two_writers_of_one_file_never_share_a_temporary(tmp_path) -> None:
    out = tmp_path / "report.md"
    with replacing(out, copy=False) as a, replacing(out, copy=False) as b:
        assert a != b and a.parent == b.parent == tmp_path
        a.write_text("A")
        b.write_text("B")
    assert out.read_text() == "A"  # the outer block renames last


def test_a_writer_killed_mid_write_leaves_the_old_file(tmp_path) -> None:
    out = tmp_path / "transfer.md"
    out.write_text("the complete old table\n")
    script = textwrap.dedent(
        f"""
        import os, signal
        from sa_arm.atomic import replacing
        with replacing(__import__("pathlib").Path({str(out)!r}), copy=False) as tmp:
            with open(tmp, "w") as f:
                f.write("half a tab")
                f.flush()
                os.kill(os.getpid(), signal.SIGKILL)
        """
    )
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, timeout=60)
    assert proc.returncode == -signal.SIGKILL
    assert out.read_text() == "the complete old table\n"
    leftovers = [p for p in tmp_path.iterdir() if p != out]
    assert [p.name.startswith(".transfer.md.") for p in leftovers] == [True]
    # The next write of the same file removes the dead writer's temporary file ...
    live = tmp_path / f".transfer.md.{os.getppid()}.abcdef12.tmp"  # a running process's
    live.write_text("another writer, still at work")
    box = tmp_path / ".transfer.md.999999999.abcdef12.tmp"  # a dead one's checkpoint box
    box.mkdir()
    (box / "transfer.md.tmp").write_text("half")
    other = tmp_path / ".other.md.999999999.abcdef12.tmp"  # another file's: not this write's
    other.write_text("x")
    write_text(out, "the new table\n")
    assert out.read_text() == "the new table\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([out.name, live.name, other.name])


@pytest.mark.parametrize(("suffix", "magic"), [(".png", b"\x89PNG"), (".pdf", b"%PDF")])
def test_save_figure_writes_the_format_of_the_target_suffix(tmp_path, suffix, magic) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(1, 1))
    ax.plot([0, 1], [0, 1])
    out = save_figure(fig, tmp_path / "figures" / f"f{suffix}", dpi=20)
    plt.close(fig)
    assert out.read_bytes()[: len(magic)] == magic
    assert os.listdir(out.parent) == [out.name]
