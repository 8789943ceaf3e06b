"""The README's Python examples run as written (the operator plug-in and the API script)."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def _python_blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)


def _run(args: list[str], cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(args, cwd=cwd, capture_output=True, text=True, timeout=600)


def test_the_operator_example_plugs_into_both_worlds(tmp_path) -> None:
    operator = next(b for b in _python_blocks() if "def factory(seed: int)" in b)
    (tmp_path / "my_operator.py").write_text(operator)
    cli = [sys.executable, "-m", "sa_arm.cli", "evaluate", "--operator", "my_operator:factory"]
    planar = _run(
        [*cli, "--modes", "direct,learned", "--episodes", "6", "--json", "p.json"], tmp_path
    )
    assert planar.returncode == 0, planar.stderr[-2000:]
    rows = json.loads((tmp_path / "p.json").read_text())["results"]
    # straight to the target and on to the place, in open scenes: every episode succeeds
    assert [r["success_rate"] for r in rows] == [1.0, 1.0]
    arm = _run([*cli, "--world", "arm", "--episodes", "1", "--json", "a.json"], tmp_path)
    assert arm.returncode == 0, arm.stderr[-2000:]
    assert json.loads((tmp_path / "a.json").read_text())["results"][0]["success_rate"] == 1.0


def test_the_api_script_runs_and_writes_its_results(tmp_path) -> None:
    script = next(b for b in _python_blocks() if "EvaluateConfig" in b)
    (tmp_path / "mine.py").write_text(script.replace("episodes=20", "episodes=4"))
    out = _run([sys.executable, "mine.py"], tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "| planar | open | learned | 4 |" in out.stdout
    payload = json.loads((tmp_path / "results" / "mine.json").read_text())
    assert [r["mode"] for r in payload["results"]] == ["direct", "learned"]
    # "result is the payload `sa-arm evaluate --json` writes": the command's file on the same run
    cli = [sys.executable, "-m", "sa_arm.cli", "evaluate", "--scenes", "open", "--episodes", "4"]
    done = _run([*cli, "--modes", "direct,learned", "--json", "cli.json"], tmp_path)
    assert done.returncode == 0, done.stderr[-2000:]
    command = json.loads((tmp_path / "cli.json").read_text())
    assert sorted(payload) == sorted(command) == ["config", "episodes", "paired", "results"]
    for key in ("results", "paired", "episodes"):
        assert payload[key] == command[key], key


def test_the_gymnasium_example_prints_what_its_comment_says(tmp_path) -> None:
    """The gymnasium block, as written and with the arm's id, in a fresh interpreter (where
    ``gym.make`` of an ``sa_arm/`` id needs the ``import sa_arm`` the block makes)."""
    block = next(b for b in _python_blocks() if "gym.make(" in b)
    said = re.search(r"# (\(42,\) .*)$", block, flags=re.M)
    assert said is not None
    arm = block.replace(
        'gym.make("sa_arm/PlanarPickPlace-v0"', 'gym.make("sa_arm/BaxterPickPlace-v0"'
    )
    assert arm != block
    for name, script in (("planar.py", block), ("arm.py", arm)):
        (tmp_path / name).write_text(script)
        out = _run([sys.executable, name], tmp_path)
        assert out.returncode == 0, out.stderr[-2000:]
        assert out.stdout.strip() == said.group(1)
    bare = _run(
        [sys.executable, "-c", "import gymnasium as g; g.make('sa_arm/PlanarPickPlace-v0')"],
        tmp_path,
    )
    assert "NamespaceNotFound" in bare.stderr
