"""The README's Python examples run as written (the operator plug-in and the API script), and
every documented ``sa-arm`` / ``python training/`` command line parses against the CLI."""

from __future__ import annotations

import contextlib
import dataclasses
import io
import itertools
import json
import re
import shlex
import subprocess
import sys
import typing
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"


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


# --- every documented command line parses -------------------------------------------------------

NOT_DOCS = {"data", "runs", "results", "report", "build", "dist"}
"""Top-level folders of generated files (a report's markdown is output, not documentation)."""
COMMAND = re.compile(r"(?:^|(?<=\s))(sa-arm \S|python training/)")
"""Where a command line starts: at the start of a code line, or inside its comment (``# or:
python training/intent_train.py intent``)."""
PLACEHOLDERS = {"N": "2", "S": "0", "J": "100", "K": "0"}
"""Numeric placeholders of the README's synopsis and a value tyro accepts for each; the others
(``PATH``, ``MODEL``, ``EPISODES.h5``) are strings as they stand."""
PLACEHOLDER = re.compile(r"^[A-Z][A-Z0-9_]*(\.[a-z0-9]+)?$")
CREATED_IN_PYTHON = {
    "fresh.json": "README: sample_scenes(...) saved with save_scene_set",
    "data/expert_obstacles_dagger1.h5": "training/motion.md 2b: aggregate_motion_states",
}
"""Inputs of documented commands that the docs create with a Python call, not a command."""


@dataclasses.dataclass(frozen=True)
class DocCommand:
    where: str  # "README.md:54"
    text: str  # the command, continuation lines joined, comments dropped
    inline: bool  # a `...` span of prose, not a line of a code block


def _doc_files() -> list[Path]:
    return sorted(
        p
        for p in ROOT.rglob("*.md")
        if not any(part.startswith(".") for part in p.relative_to(ROOT).parts)
        and p.relative_to(ROOT).parts[0] not in NOT_DOCS
        and not any(part.endswith(".egg-info") for part in p.parts)
    )


def _uncomment(line: str) -> str:
    return re.split(r"\s#\s", " " + line, maxsplit=1)[0].strip()


def _documented_commands() -> list[DocCommand]:
    """Every ``sa-arm ...`` and ``python training/...`` command line of the repository's
    markdown: lines of non-Python code blocks (with their ``\\`` or indented continuation
    lines) and inline code spans of the prose."""
    found = []
    for path in _doc_files():
        name = str(path.relative_to(ROOT))
        lines = path.read_text(encoding="utf-8").splitlines()
        prose = list(lines)
        fence: str | None = None
        i = 0
        while i < len(lines):
            line = lines[i]
            if line.lstrip().startswith("```"):
                fence = None if fence is not None else line.strip()[3:].strip()
                prose[i] = ""
                i += 1
                continue
            if fence is None:
                i += 1
                continue
            prose[i] = ""
            start = i
            if fence != "python" and (m := COMMAND.search(line)):
                parts = [line[m.start() :]]
                while parts[-1].rstrip().endswith("\\") or (
                    i + 1 < len(lines) and re.match(r"\s{4,}[-\[]", lines[i + 1])
                ):
                    parts[-1] = parts[-1].rstrip().removesuffix("\\")
                    i += 1
                    prose[i] = ""
                    parts.append(lines[i])
                # the command, and one more named in its comment ("# ...; or: python ...")
                text = " ".join(_uncomment(p) for p in parts)
                found.append(DocCommand(f"{name}:{start + 1}", " ".join(text.split()), False))
                comment = line[m.start() :].partition(" # ")[2]
                if n := COMMAND.search(comment):
                    extra = " ".join(comment[n.start() :].split())
                    found.append(DocCommand(f"{name}:{start + 1}", extra, False))
            i += 1
        text = "\n".join(prose)
        for m in re.finditer(r"`([^`]+)`", text):
            span = " ".join(m.group(1).split())
            if COMMAND.match(span):
                line_no = text.count("\n", 0, m.start()) + 1
                found.append(DocCommand(f"{name}:{line_no}", span, True))
    return found


def _variants(text: str) -> list[list[str]]:
    """The argument lists a documented line stands for: each choice of ``{a,b}``, with and
    without every ``[optional]`` group; ``--a/--b PATH`` is ``--a PATH --b PATH``, and the
    elisions ``--flag ...`` and ``a,b,...`` are left out."""
    text = re.sub(
        r"(--[\w-]+(?:/--[\w-]+)+) ([^\s\]]+)",
        lambda m: " ".join(f"{f} {m.group(2)}" for f in m.group(1).split("/")),
        text,
    )
    text = re.sub(r"--[\w.-]+ \.\.\.(?=[\s\]]|$)", "", text).replace(",...", "")
    braces = re.findall(r"\{[^{}]*\}", text)
    out = []
    for optional in (True, False):
        base = re.sub(r"\[([^\[\]]*)\]", r"\1" if optional else "", text)
        for choice in itertools.product(*(b[1:-1].split(",") for b in braces)):
            line = base
            for brace, value in zip(braces, choice):
                line = line.replace(brace, value, 1)
            tokens = shlex.split(line)
            tokens = [
                PLACEHOLDERS.get(t, t) if j and tokens[j - 1].startswith("--") else t
                for j, t in enumerate(tokens)
            ]
            if tokens not in out:
                out.append(tokens)
    return out


def _config_types(name: str) -> list[Any]:
    from sa_arm import cli

    if name == "train":
        from sa_arm.policy.intent_train import IntentTrainConfig
        from sa_arm.policy.motion_train import MotionTrainConfig

        return [MotionTrainConfig, IntentTrainConfig]
    return [cli._config(name)]


def _flags(cls: Any, prefix: str = "") -> set[str]:
    """The ``--flags`` tyro makes of dataclass ``cls`` (nested dataclasses as ``--net.x``)."""
    flags = set()
    hints = typing.get_type_hints(cls)
    for field in dataclasses.fields(cls):
        flag = prefix + field.name.replace("_", "-")
        kind = hints[field.name]
        if dataclasses.is_dataclass(kind):
            flags |= _flags(kind, flag + ".")
            continue
        flags.add("--" + flag)
        if kind is bool:
            head, _, last = flag.rpartition(".")
            flags.add("--" + (head + "." if head else "") + "no-" + last)
    return flags


def _parse(args: list[str]) -> tuple[Any, str]:
    """``sa-arm`` arguments parsed as the command would (nothing runs): (config, error)."""
    import tyro

    from sa_arm import cli

    errors = io.StringIO()
    try:
        with contextlib.redirect_stderr(errors), contextlib.redirect_stdout(errors):
            if args[0] == "train":
                return tyro.cli(cli._train_type(), args=args[1:], prog="sa-arm train"), ""
            return tyro.cli(cli._config(args[0]), args=args[1:], prog=f"sa-arm {args[0]}"), ""
    except SystemExit:
        lines = [ln.strip(" │╭╮╰╯─") for ln in errors.getvalue().splitlines()]
        keep = [ln for ln in lines if set(ln) - set("-─ ") and not ln.startswith("For full")]
        return None, " ".join(keep)


MANY_FAMILIES = ("IntentEvalConfig",)
"""Configs whose ``--scenes`` is a comma-separated list of families (``evaluate-intent``)."""


def _check_world(world: str) -> None:
    from sa_arm.errors import UnknownNameError
    from sa_arm.rollout import WORLDS

    if world not in WORLDS:
        raise UnknownNameError("world", world, WORLDS)


def _values_problems(cfg: Any) -> list[str]:
    """Values the parser takes as strings and the command would refuse: mode, scene family,
    world, participants, corruption."""
    from sa_arm.modes import check_mode, parse_modes
    from sa_arm.operators.corruptions import parse_corruption
    from sa_arm.operators.population import participants_of
    from sa_arm.scene import check_family

    checks: dict[str, Any] = {
        "modes": parse_modes,
        "mode": check_mode,
        "scenes": (
            (lambda v: [check_family(s.strip()) for s in v.split(",")])
            if type(cfg).__name__ in MANY_FAMILIES
            else check_family
        ),
        "world": _check_world,
        "participants": participants_of,
        "corruption": parse_corruption,
    }
    problems = []
    for field, check in checks.items():
        value = getattr(cfg, field, None)
        if isinstance(value, str):
            try:
                check(value)
            except Exception as exc:
                problems.append(f"--{field} {value}: {exc}")
    return problems


def _outputs(cfg: Any) -> set[str]:
    from sa_arm.cli import OUTPUT_FLAGS

    return {str(v).rstrip("/") for f in OUTPUT_FLAGS if (v := getattr(cfg, f, None))}


def _check_commands(commands: list[DocCommand]) -> list[str]:
    """What is wrong with each documented ``sa-arm`` line: a subcommand, flag or value the CLI
    refuses, or an input file the repository does not ship and no documented step creates."""
    from sa_arm.cli import COMMANDS, _input_paths

    problems: list[str] = []
    parsed: list[tuple[DocCommand, Any]] = []
    for command in commands:
        if not command.text.startswith("sa-arm "):
            continue
        head = f"{command.where}: `{command.text}`"
        for tokens in _variants(command.text):
            args = tokens[1:]
            if args[0] not in COMMANDS:
                problems.append(f"{head}: no subcommand {args[0]!r}")
                break
            # a mention in prose (`sa-arm replay`, `sa-arm evaluate --json`) names flags only
            if command.inline and all(a.startswith("--") for a in args[1:]):
                known = set().union(*(_flags(c) for c in _config_types(args[0])))
                problems += [f"{head}: no flag {a}" for a in args[1:] if a not in known]
                continue
            cfg, error = _parse(args)
            if cfg is None:
                problems.append(f"{head}: {error}")
                continue
            problems += [f"{head}: {p}" for p in _values_problems(cfg)]
            parsed.append((command, cfg))
    made = set(CREATED_IN_PYTHON).union(*(_outputs(cfg) for _, cfg in parsed))
    for command, cfg in parsed:
        for flag, path in _input_paths(cfg):
            path = path.rstrip("/")
            if (
                PLACEHOLDER.match(path)
                or (ROOT / path).exists()
                or any(path == m or path.startswith(m + "/") for m in made)
            ):
                continue
            problems.append(
                f"{command.where}: `{command.text}`: {flag} {path}: not in the repository "
                "and no documented command writes it"
            )
    return sorted(set(problems))


def test_the_docs_command_lines_are_found() -> None:
    commands = _documented_commands()
    texts = [c.text for c in commands]
    # the README's synopsis lists every subcommand, continuation lines joined
    from sa_arm.cli import COMMANDS

    synopsis = [c for c in commands if c.where.startswith("README.md:") and not c.inline]
    assert {c.text.split()[1] for c in synopsis} == set(COMMANDS)
    evaluate = next(t for t in texts if t.startswith("sa-arm evaluate --world {planar,arm}"))
    assert "--scene-set PATH" in evaluate and "# --world arm only" not in evaluate
    assert "python training/intent_train.py intent" in texts  # named in a comment
    assert any(
        t.endswith("--arbitration runs/adapt_H01_geometric/round_4.pt --json adapted.json")
        for t in texts
    )
    assert any(c.inline and c.where.startswith("sa_arm/worlds/arm/README.md") for c in commands)


def test_the_checker_catches_what_it_is_for() -> None:
    bad = [
        DocCommand("x.md:1", "sa-arm evaluate --modes direct,lerned --json a.json", False),
        DocCommand("x.md:2", "sa-arm transfer --episode 3", False),
        DocCommand("x.md:3", "sa-arm evaluate --scenes open,obstacles", False),
        DocCommand("x.md:4", "sa-arm train motion --data data/none.h5 --net.grid 28", False),
        DocCommand("x.md:5", "sa-arm evaluate --scene-set mine.json", False),
        DocCommand("x.md:6", "sa-arm view --jsn", True),
        DocCommand("x.md:7", "sa-arm simulate --json a.json", False),
        DocCommand("x.md:8", "sa-arm view --world {planar,robot}", False),
        DocCommand("x.md:9", "sa-arm collect --participants T99 --corruption lazy:0.2", False),
    ]
    problems = _check_commands(bad)
    for i in range(1, 10):
        assert any(p.startswith(f"x.md:{i}:") for p in problems), (i, problems)
    good = [
        DocCommand("x.md:1", "sa-arm evaluate --modes learned@2,direct+override --json a", False),
        DocCommand("x.md:2", "sa-arm aggregate --out runs/a", False),
        DocCommand("x.md:3", "sa-arm evaluate --modes learned --arbitration runs/a/r.pt", False),
        DocCommand("x.md:4", "sa-arm view --world {planar,arm} [--seed S]", False),
    ]
    assert _check_commands(good) == []


def test_every_documented_sa_arm_command_line_parses() -> None:
    """Each command line of the docs, as written, is accepted by the ``sa-arm`` parser (flags
    exist and take the values shown), names known modes, scene families, worlds, participants
    and corruptions, and reads only files that ship or that a documented step writes."""
    problems = _check_commands(_documented_commands())
    assert not problems, "\n".join(problems)


def test_every_documented_training_script_line_parses() -> None:
    """``python training/...`` lines: the script exists and its parser accepts the arguments
    (run with ``--help`` appended, so nothing trains); recipe names are in the recipe file."""
    seen: set[tuple[str, ...]] = set()
    for command in _documented_commands():
        if not command.text.startswith("python training/"):
            continue
        tokens = tuple(shlex.split(command.text)[1:])
        script = ROOT / tokens[0]
        assert script.is_file(), f"{command.where}: no {tokens[0]}"
        # --help must stop the script before it does anything: only argparse scripts qualify
        assert "argparse.ArgumentParser" in script.read_text(), command.where
        if tokens[0] == "training/intent_train.py":
            args = list(tokens[1:])
            recipes = ROOT / "training" / "intent.json"
            if "--recipes" in args:
                at = args.index("--recipes")
                recipes = ROOT / args[at + 1]
                del args[at : at + 2]
            known = json.loads(recipes.read_text())
            missing = [a for a in args if a not in known]
            assert not missing, f"{command.where}: no recipe {missing} in {recipes.name}"
        seen.add(tokens)
    assert len(seen) >= 3
    # one interpreter for all (one torch import): each script as __main__, argv + --help
    driver = (
        "import contextlib, io, json, runpy, sys\n"
        "codes = []\n"
        "for argv in json.loads(sys.argv[1]):\n"
        "    sys.argv = [*argv, '--help']\n"
        "    out = io.StringIO()\n"
        "    try:\n"
        "        with contextlib.redirect_stdout(out):\n"
        "            runpy.run_path(argv[0], run_name='__main__')\n"
        "        codes.append('no exit')\n"
        "    except SystemExit as e:\n"
        "        codes.append(e.code if 'usage:' in out.getvalue() else 'no usage')\n"
        "print(json.dumps(codes))\n"
    )
    order = sorted(seen)
    done = _run([sys.executable, "-c", driver, json.dumps([list(t) for t in order])], ROOT)
    assert done.returncode == 0, done.stderr[-2000:]
    codes = json.loads(done.stdout.strip().splitlines()[-1])
    assert dict(zip(order, codes)) == dict.fromkeys(order, 0), done.stderr[-2000:]
