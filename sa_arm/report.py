"""``sa-arm report``: run (or read) the evaluations and write a markdown report with figures.

Contents (held-out participants throughout; shipped default checkpoints unless overridden):

- E1, the paper's first study: direct against every shared-control mode, ``open`` and
  ``obstacles``, intent trained on ``open`` only; tables, paired comparisons, Fig. 4 box plots;
  ``obstacles`` again without the motion deadlock rescue (:data:`RESCUE_MODES`).
- E2: completion time of the learned arbiter after each aggregation round (Fig. 5).
- E3 (Fig. 3): the arbiters after round 1 and after the last round (30 and 120 shared-control
  episodes) on the same ``open`` episodes: alpha while ``g*`` is wrong and while it is right,
  and the episode with the longest wrong prediction under both, its trajectory with
  a_u / a_r / a_s and alpha, grabbed state, confidence and the timid baseline over time.
- Fig. 2: intent heatmaps over an episode, and the motion policy's quiver with and without
  obstacles.
- Training loss: the paper's hindsight-alpha MSE against the action-space loss through the
  blend, paired on the same episodes (:mod:`sa_arm.loss_comparison`).
- Robustness: the main modes with corrupted operators (:data:`CORRUPTIONS`), ``open``, paired
  against direct control by the same corrupted people; and with another operator family, the
  noisily optimal user (:data:`OTHER_OPERATOR`), ``open`` and ``obstacles``.
- Intent inference against the baselines, and the transfer to the arm.

With ``--reuse`` the JSON results already in ``out/`` are read instead of recomputed.
"""

from __future__ import annotations

import itertools
import json
import math
import sys
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from sa_arm.atomic import write_text
from sa_arm.evaluation import (
    episode_rows,
    fmt,
    markdown_table,
    paired_comparison,
    paired_comparisons,
    paired_field,
    write_json,
)
from sa_arm.scene import check_family

SHARED_MODES = ("linear-timid", "linear-aggressive", "margin-gate", "geometric-handcrafted")
CEILING = ("hindsight", "oracle-geometric", "hindsight-linear", "oracle-linear")
"""Oracle rows of E1 (:mod:`sa_arm.policy.ceiling`): what each blend reaches given the true goal."""
CEILING_NOTE = (
    "Oracle rows (given the true goal, like `autonomy`; `sa_arm/policy/ceiling.py`): "
    "`hindsight[-linear]` plays the hindsight alpha the learned arbiter is trained to imitate "
    "(its label policy: `learned - hindsight` near 0 means the arbiter learned what it was "
    "taught); `oracle-geometric` / `oracle-linear` assist fully toward the true goal. A "
    "learned mode cannot be expected to beat its blend's oracle rows.\n"
)

PAIRED_CAPTION = (
    "completion time on the episodes both completed, disagreement angle on every episode where "
    "both have one"
)
"""What the paired tables (:func:`sa_arm.evaluation.paired_comparison`) pair."""

CORRUPTIONS = ("laggy:0.8", "noisy:0.3")
"""Operator corruptions of the robustness section (:mod:`sa_arm.operators.corruptions`): strong
ones, of the kind of the synthetic laggy and noisy pilots of Reddy, Dragan & Levine (2018). At
20 Hz, ``laggy:0.8`` holds a command for 5 steps (0.25 s) on average; ``noisy:0.3`` replaces
30 % of the commands by random ones. Fixed before the section was first run, never tuned."""
ROBUSTNESS_MODES = (
    "direct",
    "linear-aggressive",
    "geometric-handcrafted",
    "learned",
    "learned-linear",
)
"""Modes of the robustness section: direct, the best hand-crafted arbiter of each blend, learned."""
RESCUE_MODES = ("direct", "linear-aggressive", "learned", "learned-linear", "autonomy")
"""Modes of E1 ``obstacles`` run again without the motion deadlock rescue."""
OTHER_OPERATOR = "sa_arm.operators.pursuit:factory"
"""The second operator family of the robustness section (:mod:`sa_arm.operators.pursuit`): a
plug-in model structurally unlike the simulated participants every network was trained on."""


@dataclass(frozen=True)
class ReportConfig:
    """``sa-arm report``: every experiment, table and figure in one markdown report.

    Attributes:
        out: Report folder.
        episodes: Episodes per mode in the planar evaluations (the paper's protocol here: >= 200).
        transfer_episodes: Episodes per mode and world in the transfer section.
        rounds: Aggregation rounds shown in E2 (learned@0 ... learned@rounds).
        seed: Run seed.
        reuse: Read results already in ``out`` instead of recomputing them.
        transfer: Include the arm transfer section (the slow part).
        transfer_scenes: Scene families of the transfer section, each on its shipped
            evaluation set (``transfer.json`` for ``open``, ``transfer_<family>.json`` else);
            space- or comma-separated.
        robustness: Include the corrupted-operator section (:data:`CORRUPTIONS`).
        rescue_comparison: Include E1 ``obstacles`` without the motion deadlock rescue
            (:data:`RESCUE_MODES`).
        loss_comparison: Include the training-loss comparison (two aggregation runs, about
            a minute each, kept in ``out/loss_runs`` and resumed).
        backend: ``process``, ``ray`` or ``serial``.
        workers: Worker processes.
    """

    out: str = "report"
    episodes: int = 200
    transfer_episodes: int = 24
    rounds: int = 4
    seed: int = 0
    reuse: bool = False
    transfer: bool = True
    transfer_scenes: tuple[str, ...] = ("open", "obstacles")
    robustness: bool = True
    rescue_comparison: bool = True
    loss_comparison: bool = True
    backend: str = "process"
    workers: int | None = None


def _cached(
    path: Path, reuse: bool, make: Any, expect: dict[str, Any] | None = None
) -> dict[str, Any]:
    """``make()``, written to ``path`` as JSON; with ``reuse``, the file's payload instead.

    A reused payload is recomputed if its ``config`` records another value of a key in
    ``expect`` (e.g. ``--episodes``): ``--reuse`` never mixes runs of other sizes into one
    report. A file that is not a JSON object with ``results`` (emptied or edited by hand) is
    recomputed too, and the reason printed.
    """
    if reuse and path.exists():
        reused = _reusable(path, expect or {})
        if reused is not None:
            _say(f"{path.name}: reused")
            return reused
    with _section(path.name):
        payload = make()
    write_json(path, payload)
    return json.loads(path.read_text())


def _say(line: str) -> None:
    """One progress line of the report on stderr."""
    print(f"sa-arm report: {line}", file=sys.stderr, flush=True)


@contextmanager
def _section(name: str) -> Iterator[None]:
    """Progress of one part of the report: a line when it starts and one with its time."""
    _say(f"{name} ...")
    t0 = time.perf_counter()
    yield
    _say(f"{name}: done in {time.perf_counter() - t0:.0f} s")


def _reusable(path: Path, expect: dict[str, Any]) -> dict[str, Any] | None:
    """The payload cached in ``path`` if :func:`_cached` may reuse it, else None (the reason
    printed)."""
    try:
        payload = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        why = f"not JSON ({exc})"
    else:
        if isinstance(payload, dict) and "results" in payload:
            config = payload.get("config")
            config = config if isinstance(config, dict) else {}  # a loss comparison has none
            stale = {k: (config[k], v) for k, v in expect.items() if k in config and config[k] != v}
            if not stale:
                return payload
            changes = ", ".join(f"{k} {a!r} -> {b!r}" for k, (a, b) in stale.items())
            print(
                f"sa-arm report: {path} was made with other settings ({changes}); recomputing",
                file=sys.stderr,
            )
            return None
        why = (
            "without 'results' (not a result of sa-arm report)"
            if isinstance(payload, dict)
            else f"a JSON {type(payload).__name__}"
        )
    print(f"sa-arm report: {path} is {why}; recomputing it", file=sys.stderr)
    return None


def _run_settings(cfg: ReportConfig) -> dict[str, Any]:
    """The settings an evaluation of the report was made with (checked on ``--reuse``)."""
    return {"episodes": cfg.episodes, "seed": cfg.seed}


def _evaluate(
    cfg: ReportConfig,
    scenes: str,
    modes: Sequence[str],
    corruption: str | None = None,
    operator: str | None = None,
    rescue: bool = True,
) -> dict[str, Any]:
    from sa_arm.study import EvaluateConfig, evaluate

    ecfg = EvaluateConfig(
        json="",
        scenes=scenes,
        modes=",".join(modes),
        episodes=cfg.episodes,
        seed=cfg.seed,
        backend=cfg.backend,
        workers=cfg.workers,
        corruption=corruption,
        operator=operator,
        rescue=rescue,
    )
    return evaluate(ecfg, progress=False)


E3_EPISODES = 40
"""Held-out episodes per arbiter in E3 (the episode of the figure is one of them)."""


def wrong_prediction_study(scenes: str, modes: Sequence[str], n: int, seed: int) -> dict[str, Any]:
    """E3 (the paper's Fig. 3): the same ``n`` held-out episodes under each learned arbiter in
    ``modes`` (e.g. ``learned@1`` and ``learned@4``: trained on 30 and on 120 shared-control
    episodes), and how much authority each takes while ``g*`` is wrong.

    Per mode, over the reach steps of all ``n`` episodes: the fraction whose ``g*`` is not the
    hidden target, mean alpha on those steps and on the others. The figure's episode is the one
    where ``g*`` is wrong longest during the reach under the first mode, among the episodes
    every mode completes.

    Returns:
        ``{"scenes", "episodes", "window", "modes": {mode: {"wrong_fraction",
        "alpha_wrong_mean", "alpha_right_mean", "wrong_steps", "reach_steps", "success_rate"}},
        "index": chosen episode index or None, "wrong_steps": {mode: int} of that episode,
        "wrong_by_episode": {mode: {index: int}}, "alpha_wrong_paired": {"later - first":
        paired difference of the episode-mean alpha while g* is wrong, on the episodes where
        both have such steps (:func:`~sa_arm.evaluation.paired_field`)}, "figure_episodes":
        [(mode, Episode)]}``.
    """
    from sa_arm.modes import ModeConfig
    from sa_arm.policy.defaults import default_checkpoint
    from sa_arm.policy.intent import IntentNet, predict_goal
    from sa_arm.rollout import make_jobs, run_rollouts
    from sa_arm.scene import eval_scene_set
    from sa_arm.study import episode_specs, to_episode

    window = IntentNet.load(default_checkpoint("intent", scenes)).window
    specs = episode_specs(eval_scene_set(scenes), n, seed, "heldout")
    runs: dict[str, dict[int, Any]] = {}
    wrong_by: dict[str, dict[int, int]] = {}
    per_episode: dict[str, list[dict[str, Any]]] = {}
    stats: dict[str, dict[str, float]] = {}
    for mode in modes:
        results = run_rollouts(
            make_jobs("planar", mode, specs, mode_config=ModeConfig(scenes)),
            backend="serial",
            progress=False,
        )
        runs[mode] = {int(r.attrs["index"]): r for r in results}
        wrong_by[mode] = {}
        per_episode[mode] = []
        a_wrong, a_right = [], []
        for i, r in runs[mode].items():
            st = r.steps
            g, _ = predict_goal(st["intent_scores"], window)
            reach = st["phase"] == 0
            wrong = reach & (g != st["goal_index"])
            wrong_by[mode][i] = int(wrong.sum())
            per_episode[mode].append(
                {
                    "index": i,
                    "success": bool(r.attrs["success"]),
                    "alpha_wrong": float(st["alpha"][wrong].mean()) if wrong.any() else math.nan,
                }
            )
            a_wrong.append(st["alpha"][wrong])
            a_right.append(st["alpha"][reach & ~wrong])
        aw, ar = np.concatenate(a_wrong), np.concatenate(a_right)
        stats[mode] = {
            "reach_steps": int(aw.size + ar.size),
            "wrong_steps": int(aw.size),
            "wrong_fraction": aw.size / max(aw.size + ar.size, 1),
            "alpha_wrong_mean": float(aw.mean()) if aw.size else float("nan"),
            "alpha_right_mean": float(ar.mean()) if ar.size else float("nan"),
            "success_rate": float(np.mean([r.attrs["success"] for r in runs[mode].values()])),
        }
    first = modes[0]
    paired = {
        f"{m} - {first}": paired_field(per_episode[m], per_episode[first], "alpha_wrong", False)
        for m in modes[1:]
    }
    both = [i for i in runs[first] if all(runs[m][i].attrs["success"] for m in modes)]
    index = max(both, key=lambda i: wrong_by[first][i], default=None)
    return {
        "scenes": scenes,
        "episodes": n,
        "window": window,
        "modes": stats,
        "index": index,
        "wrong_steps": {m: wrong_by[m][index] for m in modes} if index is not None else {},
        "wrong_by_episode": wrong_by,
        "alpha_wrong_paired": paired,
        "figure_episodes": [(m, to_episode(runs[m][index])) for m in modes]
        if index is not None
        else [],
    }


def e3_note(study: dict[str, Any]) -> str:
    """E3's markdown: the per-arbiter table and the figure's episode."""
    lines = [
        f"The same {study['episodes']} held-out `{study['scenes']}` episodes under each arbiter "
        "(`learned@R`: the model after aggregation round R, trained on 30 x R shared-control "
        "episodes); over their reach steps, how often `g*` is not the hidden target and how "
        "much authority the arbiter takes then (as in the paper's Fig. 3, where the later "
        "model gives control back while the prediction is wrong).\n",
        "| arbiter | success | reach steps | g* wrong | alpha while g* wrong "
        "| alpha while g* right |",
        "|---|---|---|---|---|---|",
    ]
    for mode, st in study["modes"].items():
        lines.append(
            f"| {mode} | {st['success_rate']:.1%} | {st['reach_steps']} | "
            f"{st['wrong_fraction']:.1%} | {fmt(st['alpha_wrong_mean'], '.3f')} | "
            f"{fmt(st['alpha_right_mean'], '.3f')} |"
        )
    for name, p in study["alpha_wrong_paired"].items():
        lines.append(
            f"\nPaired by episode, mean alpha while `g*` is wrong, {name}: "
            f"{fmt(p['difference_mean'], '+.3f')} ± {fmt(p['difference_ci95'], '.3f')} "
            f"({p['pairs']} episodes, Wilcoxon p {fmt(p['wilcoxon_p'], '.3g')})."
        )
    if study["index"] is not None:
        wrong = ", ".join(f"{m} {w}" for m, w in study["wrong_steps"].items())
        lines.append(
            f"\nFigure: episode {study['index']} (the longest wrong prediction under "
            f"{next(iter(study['modes']))} among episodes every arbiter completes); reach steps "
            f"with `g*` wrong: {wrong}. Same person, scene and seed in each row.\n"
        )
    return "\n".join(lines) + "\n"


def transfer_families(cfg: ReportConfig) -> list[str]:
    """The transfer section's scene families (``open obstacles`` or ``open,obstacles``)."""
    names = [x.strip() for item in cfg.transfer_scenes for x in item.split(",") if x.strip()]
    return [check_family(x) for x in names]


def check_report(cfg: ReportConfig) -> None:
    """Refuse what would fail late, before the first evaluation runs.

    Raises:
        UnknownNameError: an unknown transfer scene family.
        CheckpointError: a round of E2 (``--rounds``) has no shipped checkpoint.
    """
    from sa_arm.modes import ModeConfig, preflight_modes

    transfer_families(cfg)
    preflight_modes(round_modes(cfg), ModeConfig("open"))


def round_modes(cfg: ReportConfig) -> list[str]:
    """The modes of E2: every shipped round of both learned arbiters, up to ``cfg.rounds``."""
    return [f"{m}@{r}" for m in ("learned", "learned-linear") for r in range(cfg.rounds + 1)]


def report(cfg: ReportConfig) -> dict[str, Any]:
    """Write ``out/report.md`` and its figures; returns the paths and headline numbers."""
    check_report(cfg)
    from sa_arm.viz.study_figures import completion_boxplots, rounds_figure, transfer_figure

    out = Path(cfg.out)
    (out / "figures").mkdir(parents=True, exist_ok=True)
    modes = ["direct", *SHARED_MODES, "learned", "learned-linear", *CEILING, "autonomy"]
    run = _run_settings(cfg)
    e1 = {
        s: _cached(out / f"e1_{s}.json", cfg.reuse, lambda s=s: _evaluate(cfg, s, modes), run)
        for s in ("open", "obstacles")
    }
    rounds = round_modes(cfg)
    e2 = _cached(
        out / "e2_rounds.json", cfg.reuse, lambda: _evaluate(cfg, "open", ["direct", *rounds]), run
    )
    figs: dict[str, str] = {}
    figs["fig4"] = str(
        completion_boxplots(
            [("open", e1["open"]), ("obstacles (intent trained on open)", e1["obstacles"])],
            ["direct", "geometric-handcrafted", "linear-aggressive", "learned", "learned-linear"],
            out / "figures" / "fig4_completion.png",
        )
    )
    figs["fig5"] = str(rounds_figure(e2, out / "figures" / "fig5_rounds.png"))
    figs.update(_paper_figures(cfg, out))
    sections = [
        "# sa_arm report\n",
        "Held-out simulated participants; shipped default checkpoints. "
        "Completion times over successful episodes, 95 % CI (Student t).\n",
        "## E1: direct against shared control\n",
    ]
    for s in ("open", "obstacles"):
        sections += [
            f"### {s}\n",
            markdown_table(e1[s]["results"]),
            "\n" + CEILING_NOTE,
            f"\nPaired (oracle row - direct), {PAIRED_CAPTION}:\n",
            _paired(_against(e1[s], CEILING, "direct")),
            f"\nPaired (learned - other), {PAIRED_CAPTION}:\n",
            _paired(paired_comparisons(_episodes(e1[s]))),
        ]
    if cfg.rescue_comparison:
        sections += _rescue_section(cfg, out, e1["obstacles"])
    sections += [
        f"\n![Fig. 4]({Path(figs['fig4']).relative_to(out)})\n",
        "## E2: after each aggregation round\n",
        markdown_table(e2["results"]),
        *_round_trend(e2, cfg.rounds),
        f"\n![Fig. 5]({Path(figs['fig5']).relative_to(out)})\n",
    ]
    if "fig3_note" in figs:
        sections += ["## E3: a wrong prediction\n", figs["fig3_note"]]
    if "fig3" in figs:
        sections.append(f"\n![Fig. 3]({Path(figs['fig3']).relative_to(out)})\n")
    sections += fig2_sections(figs, out)
    if cfg.loss_comparison:
        from sa_arm.loss_comparison import compare_losses

        losses = _cached(
            out / "loss_comparison.json",
            cfg.reuse,
            lambda: compare_losses(
                e1["open"],
                out / "loss_runs",
                cfg.episodes,
                cfg.seed,
                cfg.rounds,
                cfg.backend,
                cfg.workers,
            ),
        )
        sections += [
            "## Training loss: hindsight-alpha MSE against the action-space loss (open)\n",
            "Both arbiters by the same aggregation recipe (100 direct + 4 x 30 shared episodes, "
            "training participants); the action-loss arbiter is trained through the blend on "
            "|a_s - a_h|^2.\n",
            markdown_table(losses["results"]),
            f"\nPaired (action loss - alpha MSE), {PAIRED_CAPTION}:\n",
            _paired(losses["paired"]),
        ]
    if cfg.robustness:
        sections += _robustness_section(cfg, out, e1["open"])
    intent = _intent_section(cfg, out)
    sections += intent
    if cfg.transfer:
        from sa_arm.transfer_eval import TransferConfig, advantage_markdown, markdown, transfer

        sections.append("## Transfer to the arm\n")
        for scenes in transfer_families(cfg):
            name = "transfer" if scenes == "open" else f"transfer_{scenes}"
            tcfg = TransferConfig(
                json=str(out / f"{name}.json"),
                markdown=None,
                scenes=scenes,
                episodes=cfg.transfer_episodes,
                seed=cfg.seed,
                backend=cfg.backend,
                workers=cfg.workers,
            )
            tr = _cached(
                out / f"{name}.json",
                cfg.reuse,
                lambda t=tcfg: transfer(t, progress=False),
                {"episodes": cfg.transfer_episodes, "seed": cfg.seed},
            )
            figs[name] = str(transfer_figure(tr, out / "figures" / f"{name}.png"))
            sections += [
                f"### `{scenes}` scenes\n",
                markdown(tr["results"])
                + advantage_markdown(tr.get("advantage_over_direct_paired", {})),
                f"\n![{name}]({Path(figs[name]).relative_to(out)})\n",
            ]
    text = "\n".join(sections)
    write_text(out / "report.md", text)
    trend = round_trend(e2, cfg.rounds)
    return {
        "report": str(out / "report.md"),
        "figures": figs,
        "e2_non_increasing": {mode: t["non_increasing"] for mode, t in trend.items()},
    }


def _episodes(result: dict[str, Any]) -> dict[str, list[dict[str, Any]]]:
    """An evaluation's per-episode lists, one dict per episode, by mode."""
    return {mode: episode_rows(columns) for mode, columns in result["episodes"].items()}


def _against(result: dict[str, Any], modes: Sequence[str], base: str) -> dict[str, Any]:
    """Paired comparisons ``mode - base`` from an evaluation's per-episode lists."""
    episodes = _episodes(result)
    return {
        f"{m}-vs-{base}": paired_comparison(episodes[m], episodes[base])
        for m in modes
        if m in episodes and base in episodes
    }


def round_trend(result: dict[str, Any], rounds: int) -> dict[str, dict[str, Any]]:
    """Whether completion time is non-increasing from round 1 to round ``rounds``, within CI.

    Per learned mode (``learned``, ``learned-linear``) of an E2 evaluation: the paired
    comparisons (:func:`~sa_arm.evaluation.paired_comparison`) of each round ``r`` against
    round ``r - 1`` for ``r = 2 .. rounds``, and of the last round against round 1, and
    ``non_increasing``: no round is slower than the one before with a 95 % interval above 0
    (``difference_mean - difference_ci95 > 0``). A mode without every round is left out.
    """
    episodes = _episodes(result)
    out: dict[str, dict[str, Any]] = {}
    for mode in ("learned", "learned-linear"):
        names = [f"{mode}@{r}" for r in range(1, rounds + 1)]
        if rounds < 2 or not all(n in episodes for n in names):
            continue
        steps = {
            f"{b}-vs-{a}": paired_comparison(episodes[b], episodes[a])
            for a, b in itertools.pairwise(names)
        }
        up = [
            k
            for k, p in steps.items()
            if math.isfinite(p["difference_mean"])
            and math.isfinite(p["difference_ci95"])
            and p["difference_mean"] - p["difference_ci95"] > 0
        ]
        last = {
            f"{names[-1]}-vs-{names[0]}": paired_comparison(episodes[names[-1]], episodes[names[0]])
        }
        out[mode] = {
            "steps": steps,
            "last_vs_first": last,
            "non_increasing": not up,
            "increases": up,
        }
    return out


def _round_trend(result: dict[str, Any], rounds: int) -> list[str]:
    """E2's paired round-to-round table and verdict (:func:`round_trend`)."""
    lines = []
    for mode, t in round_trend(result, rounds).items():
        verdict = (
            "non-increasing within CI"
            if t["non_increasing"]
            else f"increases beyond its CI: {', '.join(t['increases'])}"
        )
        lines += [
            f"\n{mode}, each round - the one before ({PAIRED_CAPTION}): {verdict} from round 1 "
            f"to round {rounds}.\n",
            _paired({**t["steps"], **t["last_vs_first"]}),
        ]
    return lines


def _rescue_section(cfg: ReportConfig, out: Path, rescued: dict[str, Any]) -> list[str]:
    """E1 ``obstacles`` again for :data:`RESCUE_MODES` with the motion deadlock rescue off."""
    res = _cached(
        out / "e1_obstacles_no_rescue.json",
        cfg.reuse,
        lambda: _evaluate(cfg, "obstacles", RESCUE_MODES, rescue=False),
        _run_settings(cfg),
    )
    paired = {
        f"{m}: rescue - no rescue": paired_comparison(
            episode_rows(rescued["episodes"][m]), episode_rows(res["episodes"][m])
        )
        for m in RESCUE_MODES
        if m in rescued["episodes"]
    }
    return [
        "### obstacles without the motion deadlock rescue\n",
        "The same episodes with `--no-rescue` (`sa_arm/policy/motion_rescue.py`): pi_r alone, "
        "as before the rescue. Its timeouts are the network's deadlocks against obstacles "
        "(`stalls`).\n",
        markdown_table(res["results"]),
        f"\nPaired (with the rescue - without it), {PAIRED_CAPTION}:\n",
        _paired(paired),
    ]


def _robustness_section(cfg: ReportConfig, out: Path, clean: dict[str, Any]) -> list[str]:
    """Tables of :data:`ROBUSTNESS_MODES` under each of :data:`CORRUPTIONS` (``open``)."""
    sections = [
        "## Robustness: corrupted operators, and another operator family\n",
        "The same held-out people, scenes and seeds as E1, their commands corrupted "
        f"({', '.join(f'`{c}`' for c in CORRUPTIONS)}; `sa_arm/operators/corruptions.py`); "
        "nothing was trained on corrupted commands.\n",
    ]
    rows = [r for r in clean["results"] if r["mode"] in ROBUSTNESS_MODES]
    sections += ["### uncorrupted (from E1)\n", markdown_table(rows)]
    for c in CORRUPTIONS:
        name = c.replace(":", "_").replace(".", "")
        res = _cached(
            out / f"robustness_{name}.json",
            cfg.reuse,
            lambda c=c: _evaluate(cfg, "open", ROBUSTNESS_MODES, corruption=c),
            _run_settings(cfg),
        )
        sections += _against_direct(f"### {c}\n", res, "both corrupted")
    sections += [
        "### another operator family: the noisily optimal user\n",
        f"`--operator {OTHER_OPERATOR}` (`sa_arm/operators/pursuit.py`): the shortest "
        "collision-free path at a steady speed plus i.i.d. Gaussian command noise, with none of "
        "the participants' submovements, delays or corrective steering; parameters fixed before "
        "its first run. No network was trained on it. The same scenes and seeds as E1.\n",
    ]
    for scenes in ("open", "obstacles"):
        res = _cached(
            out / f"robustness_pursuit_{scenes}.json",
            cfg.reuse,
            lambda s=scenes: _evaluate(cfg, s, ROBUSTNESS_MODES, operator=OTHER_OPERATOR),
            _run_settings(cfg),
        )
        sections += _against_direct(f"#### {scenes}\n", res, "the same operators")
    return sections


def _against_direct(title: str, res: dict[str, Any], who: str) -> list[str]:
    """A robustness table of :data:`ROBUSTNESS_MODES` and each mode paired against direct."""
    return [
        title,
        markdown_table(res["results"]),
        f"\nPaired (mode - direct, {who}), {PAIRED_CAPTION}:\n",
        _paired(_against(res, ROBUSTNESS_MODES[1:], "direct")),
    ]


def _paired(paired: dict[str, Any]) -> str:
    """Paired comparisons as a table: completion time, then disagreement angle when present."""
    lines = [
        "| comparison | pairs | difference [s] | 95 % CI | Wilcoxon p "
        "| disagreement difference [deg] | 95 % CI | Wilcoxon p |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, p in paired.items():
        lines.append(
            f"| {name} | {p['pairs']} | {fmt(p['difference_mean'], '+.2f')} | "
            f"± {fmt(p['difference_ci95'], '.2f')} | {fmt(p['wilcoxon_p'], '.3g')} | "
            f"{fmt(p.get('disagreement_difference_mean'), '+.1f')} | "
            f"± {fmt(p.get('disagreement_difference_ci95'), '.1f')} | "
            f"{fmt(p.get('disagreement_wilcoxon_p'), '.3g')} |"
        )
    return "\n".join(lines) + "\n"


FIG2 = (
    ("fig2_heatmaps", "Fig. 2 (top): intent heatmaps"),
    ("fig2_quiver", "Fig. 2 (bottom): the motion policy"),
)
"""Keys and titles of the report's Fig. 2 panels (``figs[key]`` the PNG, ``key + "_error"``
what stopped it)."""


def _heatmap_panel(out: Path) -> Path:
    from sa_arm.policy.defaults import default_checkpoint
    from sa_arm.viz.heatmaps import heatmap_figure

    return heatmap_figure(
        str(default_checkpoint("intent", "open")), out / "figures" / "fig2_heatmaps.png"
    )


def _quiver_panel(out: Path) -> Path:
    from sa_arm.policy.defaults import default_checkpoint
    from sa_arm.policy.motion import MotionPolicy
    from sa_arm.scene import eval_scene_set
    from sa_arm.viz.quiver import plot_motion_quiver_pair

    return plot_motion_quiver_pair(
        MotionPolicy.from_checkpoint(default_checkpoint("motion", "open")),
        MotionPolicy.from_checkpoint(default_checkpoint("motion", "obstacles")),
        eval_scene_set("open")[0],
        eval_scene_set("obstacles")[0],
        out / "figures" / "fig2_quiver.png",
    )


def fig2_figures(out: Path) -> dict[str, str]:
    """Draw Fig. 2's panels; a panel that fails is reported (stderr, and the markdown says
    why it is missing) and does not sink the report, whose tables took minutes."""
    figs: dict[str, str] = {}
    for (key, title), draw in zip(FIG2, (_heatmap_panel, _quiver_panel)):
        try:
            figs[key] = str(draw(out))
        except Exception as exc:  # any failure of one figure is reported, not raised
            figs[f"{key}_error"] = f"{type(exc).__name__}: {exc}"
            _say(f"{title} not drawn: {figs[f'{key}_error']}")
    return figs


def fig2_sections(figs: dict[str, str], out: Path) -> list[str]:
    """The markdown of Fig. 2's panels: the image, or the error that stopped it."""
    sections = []
    for key, title in FIG2:
        if key in figs:
            sections.append(f"## {title}\n\n![{title}]({Path(figs[key]).relative_to(out)})\n")
        elif f"{key}_error" in figs:
            sections.append(f"## {title}\n\nNot drawn: {figs[f'{key}_error']}\n")
    return sections


def _paper_figures(cfg: ReportConfig, out: Path) -> dict[str, str]:
    figs = fig2_figures(out)
    from sa_arm.viz.figures import plot_episodes

    rounds = (1, cfg.rounds) if cfg.rounds > 1 else (cfg.rounds,)
    with _section("E3 (a wrong prediction)"):
        study = wrong_prediction_study(
            "open", [f"learned@{r}" for r in rounds], E3_EPISODES, cfg.seed
        )
    if study["figure_episodes"]:
        figs["fig3"] = str(
            plot_episodes(
                [
                    (f"{m}: g* wrong for {study['wrong_steps'][m]} reach steps", ep)
                    for m, ep in study["figure_episodes"]
                ],
                out / "figures" / "fig3_wrong_prediction.png",
                window=study["window"],
            )
        )
    figs["fig3_note"] = e3_note(study)
    return figs


def _intent_section(cfg: ReportConfig, out: Path) -> list[str]:
    try:
        from sa_arm.policy.intent_eval import IntentEvalConfig, evaluate_intent, format_paired
    except ImportError:
        return []
    icfg = IntentEvalConfig(
        json=None,
        scenes="open,obstacles",
        episodes=cfg.episodes,
        backend=cfg.backend,
        workers=cfg.workers,
        progress=False,
    )
    payload = _cached(
        out / "intent.json",
        cfg.reuse,
        lambda: evaluate_intent(replace(icfg)),
        {"episodes": cfg.episodes},
    )
    lines = [
        "## Intent inference (held-out participants)\n",
        "| model | scenes | 10 % | 25 % | 50 % | 75 % | 90 % | ECE | last change |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in payload["results"]:
        acc = " | ".join(
            f"{100 * r['accuracy'][k]:.1f}" for k in ("0.1", "0.25", "0.5", "0.75", "0.9")
        )
        lines.append(
            f"| {r['model']} | {r['scenes']} | {acc} | {r['ece']:.3f} | "
            f"{r['last_change_fraction']:.2f} |"
        )
    sections = ["\n".join(lines) + "\n"]
    if payload.get("paired"):
        sections.append(
            "Paired on the same episodes (accuracy difference in points, McNemar's exact "
            "p-value):\n\n" + format_paired(payload["paired"])
        )
    return sections
