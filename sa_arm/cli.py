"""The ``sa-arm`` command. Each subcommand's flags are generated from its config dataclass."""

from __future__ import annotations

import json
import os
import sys
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from sa_arm.errors import SaArmError, check_counts


@dataclass(frozen=True)
class BenchConfig:
    """``sa-arm bench``: speed figures of every stage, each with a probe measured in the same run.

    Attributes:
        json: Output path.
        only: Run only the providers whose module path (after ``sa_arm.``) contains this, e.g.
            ``arm`` or ``intent``; the numpy baseline always runs.
    """

    json: str = "results/bench.json"
    only: str | None = None


@dataclass(frozen=True)
class CheckKinematicsConfig:
    """``sa-arm check-kinematics``: MuJoCo Baxter model against Pinocchio on the same URDF.

    Attributes:
        json: Output path.
        configurations: Random joint configurations within limits.
        seed: Sampling seed.
    """

    json: str = "results/check_kinematics.json"
    configurations: int = 1000
    seed: int = 0


def _write(path: str, payload: dict[str, Any]) -> None:
    from sa_arm.evaluation import write_json

    write_json(path, payload)
    print(f"wrote {path}", file=sys.stderr)


def cmd_collect(cfg: Any) -> None:
    from sa_arm.study import collect

    summary = collect(cfg)
    _print_json(summary)


def cmd_evaluate(cfg: Any) -> None:
    from sa_arm.evaluation import markdown_table
    from sa_arm.study import evaluate

    payload = evaluate(cfg)
    _write(cfg.json, payload)
    table = markdown_table(payload["results"])
    if cfg.markdown:
        from sa_arm.atomic import write_text

        write_text(cfg.markdown, table)
    print(table)


def cmd_bench(cfg: BenchConfig) -> None:
    from sa_arm.bench import PROBE_SPREAD_WARN, run_bench

    payload = run_bench(cfg.only, progress=True)
    _write(cfg.json, payload)
    for name, fig in payload["figures"].items():
        probe = f"  (probe {fig['probe_us']:.1f} us)" if "probe_us" in fig else ""
        print(
            f"{name:32s} median {fig['median']:>14.6g}  p99 {fig['p99']:>14.6g}  "
            f"{fig['unit']}{probe}"
        )
    spread = payload["machine"].get("probe")
    if spread and spread["ratio"] > PROBE_SPREAD_WARN:
        print(
            f"warning: the machine's speed changed during the run: the speed probe took "
            f"{spread['min_us']:.1f}-{spread['max_us']:.1f} us; read each figure against "
            "its own probe",
            file=sys.stderr,
        )
    for name, why in payload["skipped"].items():
        print(f"skipped {name}: {why}", file=sys.stderr)


def cmd_fitts(cfg: Any) -> None:
    from sa_arm.fitts import fitts_study

    payload = fitts_study(cfg)
    _write(cfg.json, payload)
    print(
        f"Fitts' law: MT = {payload['a_s']:.3f} s + {payload['b_s_per_bit']:.3f} s/bit x ID, "
        f"R^2 = {payload['r2']:.3f}"
    )


@dataclass(frozen=True)
class ArmTrackingConfig:
    """``sa-arm arm-tracking``: scripted pick-and-place on the arm: tracking, limits, success.

    Attributes:
        json: Output path.
        episodes: Episodes, each on its own random scene (alternating obstacles and open).
        seed: Scene seed.
        arm_jerk: Jerk limit of the arm's smoothed end-effector target [m/s^3] (default: the
            arm's ``EE_MAX_JERK``).
    """

    json: str = "results/arm_tracking.json"
    episodes: int = 100
    seed: int = 0
    arm_jerk: float | None = None


@dataclass(frozen=True)
class ArmReachabilityConfig:
    """``sa-arm arm-reachability``: the table rectangle on a grid, gripper down, two heights.

    Attributes:
        json: Output path.
        per_side: Grid points per side of the rectangle.
    """

    json: str = "results/arm_reachability.json"
    per_side: int = 9


def cmd_arm_tracking(cfg: ArmTrackingConfig) -> None:
    from sa_arm.study import arm_options
    from sa_arm.worlds.arm.tracking import tracking_evaluation

    payload = tracking_evaluation(cfg.episodes, cfg.seed, arm_options(cfg.arm_jerk), progress=True)
    _write(cfg.json, payload)
    _print_json({k: v for k, v in payload.items() if not isinstance(v, list)})


def cmd_arm_reachability(cfg: ArmReachabilityConfig) -> None:
    from sa_arm.worlds.arm.reachability import reachability_check

    payload = reachability_check(cfg.per_side)
    _write(cfg.json, payload)
    _print_json({k: v for k, v in payload.items() if not isinstance(v, list)})


def cmd_check_kinematics(cfg: CheckKinematicsConfig) -> None:
    from sa_arm.worlds.arm.kinematics_check import check_kinematics

    payload = check_kinematics(cfg.configurations, cfg.seed)
    _write(cfg.json, payload)
    _print_json(payload)


def cmd_transfer(cfg: Any) -> None:
    from sa_arm.transfer_eval import advantage_markdown, markdown, markdown_path, transfer

    payload = transfer(cfg)
    paired = payload["advantage_over_direct_paired"]
    print(markdown(payload["results"]) + advantage_markdown(paired))
    md = markdown_path(cfg)
    print(f"wrote {cfg.json}" + (f" and {md}" if md else ""))


def cmd_view(cfg: Any) -> None:
    from sa_arm.viz.live import view

    _print_json(view(cfg))


def cmd_replay(cfg: Any) -> None:
    from sa_arm.viz.replay import replay

    _print_json(replay(cfg))


def cmd_report(cfg: Any) -> None:
    from sa_arm.report import report

    result = report(cfg)
    print(f"wrote {result['report']}")


def _print_json(payload: Any) -> None:
    """Print strict JSON (NaN and inf as null, like the files)."""
    from sa_arm.evaluation import json_ready

    print(json.dumps(json_ready(payload), indent=2, default=str))


def cmd_expert(cfg: Any) -> None:
    from sa_arm.expert.dataset import generate_expert_dataset

    _print_json(generate_expert_dataset(cfg))


def cmd_train(cfg: Any) -> None:
    from sa_arm.policy.intent_train import IntentTrainConfig, train_intent
    from sa_arm.policy.motion_train import train_motion

    report = train_intent(cfg) if isinstance(cfg, IntentTrainConfig) else train_motion(cfg)
    _print_json({k: v for k, v in report.items() if k != "history"})


def cmd_evaluate_intent(cfg: Any) -> None:
    from sa_arm.policy.intent_eval import evaluate_intent

    payload = evaluate_intent(cfg)
    if cfg.json:
        _write(cfg.json, payload)
    for row in payload["results"]:
        acc = "  ".join(f"{k}: {100 * v:5.1f}%" for k, v in row["accuracy"].items())
        print(f"{row['model']:22s} {row['scenes']:9s} {acc}  ECE {row['ece']:.3f}")
    from sa_arm.policy.intent_eval import format_paired

    print(format_paired(payload.get("paired", [])), end="")


def cmd_aggregate(cfg: Any) -> None:
    from sa_arm.aggregation import aggregate

    summary = aggregate(cfg)
    for r in summary["rounds"]:
        col = r.get("collected", {})
        print(
            f"round {r['round']}: episodes {col.get('episodes', '-')}, success "
            f"{col.get('success_rate', float('nan')):.3f}, completion "
            f"{col.get('completion_time_mean', float('nan')):.2f} s, "
            f"{r.get('seconds', 0.0):.1f} s{' (resumed)' if r.get('resumed') else ''}"
        )
    for path in summary.get("installed", []):
        print(f"installed {path}", file=sys.stderr)
    for path in summary.get("removed", []):
        print(f"removed {path} (a round beyond this run's)", file=sys.stderr)
    if "replaced_backup" in summary:
        print(f"the checkpoints it replaced are in {summary['replaced_backup']}", file=sys.stderr)
    print(f"wrote {cfg.out}/aggregate.json", file=sys.stderr)


def _train_type() -> Any:
    from typing import Annotated, Union

    import tyro

    from sa_arm.policy.intent_train import IntentTrainConfig
    from sa_arm.policy.motion_train import MotionTrainConfig

    return Union[  # noqa: UP007 (tyro reads the subcommand annotations)
        Annotated[MotionTrainConfig, tyro.conf.subcommand("motion")],
        Annotated[IntentTrainConfig, tyro.conf.subcommand("intent")],
    ]


@dataclass(frozen=True)
class TrainHelp:
    """``sa-arm train {motion,intent} ...``: train the motion or the intent network."""


COMMANDS: dict[str, tuple[str, str]] = {
    "collect": ("sa_arm.study", "CollectConfig"),
    "evaluate": ("sa_arm.study", "EvaluateConfig"),
    "expert": ("sa_arm.expert.dataset", "ExpertDatasetConfig"),
    "train": ("sa_arm.cli", "TrainHelp"),
    "evaluate-intent": ("sa_arm.policy.intent_eval", "IntentEvalConfig"),
    "aggregate": ("sa_arm.aggregation", "AggregateConfig"),
    "transfer": ("sa_arm.transfer_eval", "TransferConfig"),
    "report": ("sa_arm.report", "ReportConfig"),
    "view": ("sa_arm.viz.commands", "ViewConfig"),
    "replay": ("sa_arm.viz.commands", "ReplayConfig"),
    "bench": ("sa_arm.cli", "BenchConfig"),
    "fitts": ("sa_arm.fitts", "FittsConfig"),
    "check-kinematics": ("sa_arm.cli", "CheckKinematicsConfig"),
    "arm-tracking": ("sa_arm.cli", "ArmTrackingConfig"),
    "arm-reachability": ("sa_arm.cli", "ArmReachabilityConfig"),
}
"""Each subcommand: (module, name of its config dataclass); its handler is ``cmd_<name>``
(dashes as underscores). Only the chosen command's module is imported, so ``sa-arm --help``
and the light commands start without torch."""


def _handler(name: str) -> Callable[[Any], None]:
    """The function that runs subcommand ``name``, looked up when it runs."""
    handler: Callable[[Any], None] = globals()["cmd_" + name.replace("-", "_")]
    return handler


def _config(name: str) -> Any:
    """The config dataclass of subcommand ``name`` (imports its module)."""
    import importlib

    module, cls = COMMANDS[name]
    return getattr(importlib.import_module(module), cls)


def _docstring(name: str) -> str:
    """The docstring of subcommand ``name``'s config class, read from its module's source
    without importing it (for the command list of ``sa-arm --help``)."""
    import ast
    import importlib.util

    module, cls = COMMANDS[name]
    spec = importlib.util.find_spec(module)
    if spec is None or spec.origin is None:  # pragma: no cover (an installed module)
        return ""
    with open(spec.origin, encoding="utf-8") as f:
        tree = ast.parse(f.read())
    for node in tree.body:
        if isinstance(node, ast.ClassDef) and node.name == cls:
            return ast.get_docstring(node) or ""
    raise RuntimeError(f"{module} has no class {cls}")  # pragma: no cover (a bug of COMMANDS)


def _command_list() -> dict[str, Any]:
    """Stand-ins of every subcommand's config with its docstring: enough for tyro to print the
    top-level help and the error for a missing or unknown subcommand."""
    from dataclasses import make_dataclass

    listing = {}
    for name in COMMANDS:
        stub = make_dataclass(name.replace("-", "_") + "_command", [], frozen=True)
        stub.__doc__ = _docstring(name)
        listing[name] = stub
    return listing


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``sa-arm``; returns the exit code."""
    import tyro

    args = sys.argv[1:] if argv is None else argv
    name = args[0] if args else ""
    if name == "train":
        cfg = tyro.cli(_train_type(), args=args[1:], prog="sa-arm train")
        return _run("train", _handler("train"), cfg)
    if name in COMMANDS:
        cfg = tyro.cli(_config(name), args=args[1:], prog=f"sa-arm {name}")
        return _run(name, _handler(name), cfg)
    # no subcommand, --help or an unknown one: tyro prints the list (and exits)
    tyro.extras.subcommand_cli_from_dict(
        _command_list(),
        args=args,
        prog="sa-arm",
        description="sa_arm: shared autonomy for robot teleoperation.",
    )
    raise AssertionError("tyro returned a stand-in command")  # pragma: no cover


OUTPUT_FLAGS = ("json", "markdown", "html", "out")
"""Config fields that name an output; checked before a command runs (:func:`check_outputs`)."""
DIRECTORY_OUTPUTS = {("aggregate", "out"), ("report", "out")}
"""(command, field) pairs whose output is a directory."""
TEXT_OUTPUTS = ("json", "markdown", "html")
"""Config fields whose output is a text file (JSON, markdown, HTML)."""
TRAINED_KIND = {"IntentTrainConfig": "intent", "MotionTrainConfig": "motion"}
"""The network ``sa-arm train`` writes to ``--out``, by the name of its config class."""


def _writes(name: str, field: str, cfg: Any) -> str | None:
    """What command ``name`` writes to output ``field`` (:func:`sa_arm.overwrite.check_overwrite`),
    or None for an episode file (its writer refuses a file of another kind itself) or a
    directory."""
    if field in TEXT_OUTPUTS:
        return "text"
    if name == "train" and type(cfg).__name__ in TRAINED_KIND:
        return "checkpoint:" + TRAINED_KIND[type(cfg).__name__]
    if name == "expert" and field == "out":
        return "expert"
    return None


INPUT_FLAGS = (
    "data",
    "extra_data",
    "assisted",
    "init",
    "episodes",
    "scene_set",
    "intent",
    "motion",
    "arbitration",
    "start",
    "checkpoints",
)
"""Config fields that name input files (a path, a list of paths, or comma-separated paths)."""


def _input_paths(cfg: Any) -> list[tuple[str, str]]:
    """``(flag, path)`` of every input file named in ``cfg`` (:data:`INPUT_FLAGS`)."""
    found = []
    for field in INPUT_FLAGS:
        value = getattr(cfg, field, None)
        if isinstance(value, str | os.PathLike):
            values = [p for p in str(value).split(",") if p.strip()]
        elif isinstance(value, list | tuple):
            values = [str(p) for p in value if isinstance(p, str | os.PathLike)]
        else:
            continue
        flag = "episodes" if field == "episodes" else "--" + field.replace("_", "-")
        found += [(flag, p.strip()) for p in values]
    return found


def check_outputs(name: str, cfg: Any) -> None:
    """Refuse unwritable output paths of command ``name`` before it computes anything, an
    output that is one of its input files (it would be overwritten), two outputs that are the
    same file (one would be lost), and an output that would replace a file of another kind
    (an episode file by a JSON table, a motion checkpoint by an intent one)."""
    from sa_arm.atomic import check_output_path
    from sa_arm.overwrite import check_overwrite

    def same(a: str, b: str) -> bool:
        return os.path.realpath(a) == os.path.realpath(b)

    outputs: list[tuple[str, str]] = []
    inputs = _input_paths(cfg)
    for field in OUTPUT_FLAGS:
        value = getattr(cfg, field, None)
        if isinstance(value, str | os.PathLike) and str(value):
            flag = "--" + field.replace("_", "-")
            for in_flag, path in inputs:
                if same(path, str(value)):
                    raise ValueError(
                        f"{flag} {value}: is also the input {in_flag}; it would be overwritten "
                        "(write the output elsewhere)"
                    )
            for other_flag, other in outputs:
                if same(other, str(value)):
                    raise ValueError(f"{flag} {value}: is also the output {other_flag}")
            check_output_path(value, flag, directory=(name, field) in DIRECTORY_OUTPUTS)
            writes = _writes(name, field, cfg)
            if writes is not None:
                check_overwrite(value, writes, flag)
            outputs.append((flag, str(value)))


TRACEBACK_ENV = "SA_ARM_TRACEBACK"
"""Set (to anything) to get the full traceback instead of the one-line error."""


def _user_frame(exc: BaseException) -> str:
    """``file:line in function`` of the innermost frame of ``exc`` outside sa_arm, the
    standard library and installed packages: where a plug-in (an operator model) raised it;
    "" if there is none. The frames of the exceptions it was raised from (``__cause__``) count,
    innermost last; a worker process's traceback comes as the text of one."""
    import re
    import sysconfig
    import traceback

    skip = [os.path.dirname(os.path.abspath(__file__))]
    skip += [sysconfig.get_paths()[k] for k in ("stdlib", "platstdlib", "purelib", "platlib")]
    frames = [(f.filename, f.lineno, f.name) for f in traceback.extract_tb(exc.__traceback__)]
    cause = exc.__cause__
    while cause is not None:  # e.g. an OperatorError raised from the factory's own error
        if type(cause).__name__ == "_RemoteTraceback":
            frames += [
                (m[0], int(m[1]), m[2])
                for m in re.findall(r'File "([^"]+)", line (\d+), in (\S+)', str(cause))
            ]
        else:
            frames += [
                (f.filename, f.lineno, f.name) for f in traceback.extract_tb(cause.__traceback__)
            ]
        cause = cause.__cause__
    for filename, line, function in reversed(frames):
        path = os.path.abspath(filename)
        # a compiled extension's frame names a source file relative to nowhere: not a plug-in
        if any(path.startswith(d) for d in skip if d) or not os.path.isfile(path):
            continue
        return f"{os.path.relpath(path)}:{line} in {function}"
    return ""


def _run(name: str, fn: Callable[[Any], None], cfg: Any) -> int:
    try:
        check_counts(cfg)
        check_outputs(name, cfg)
        fn(cfg)
    except KeyboardInterrupt:
        print(
            f"sa-arm {name}: interrupted; files already written are whole, and the commands "
            "that resume (collect, aggregate, report --reuse) go on from them",
            file=sys.stderr,
        )
        return 130
    except Exception as exc:
        # sa_arm's own errors, bad values and OS errors, and any error raised in a plug-in,
        # get one line; any other error is a bug of sa_arm's own: the whole traceback
        ours = isinstance(exc, SaArmError | ValueError | OSError)
        where = _user_frame(exc)
        if os.environ.get(TRACEBACK_ENV) or not (ours or where):
            raise
        origin = f" (raised at {where})" if where else ""
        kind = "" if ours else f"{type(exc).__name__}: "
        print(
            f"sa-arm {name}: error: {kind}{exc}{origin}"
            + (f"; set {TRACEBACK_ENV}=1 for the traceback" if where else ""),
            file=sys.stderr,
        )
        return 2
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
