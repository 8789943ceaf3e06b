"""Reproduce every shipped checkpoint in ``assets/checkpoints/`` in the paper's setting.

    python training/train_all.py            # everything (about 20 min on 2 cores: the steps
                                            # measured on 2026-12-15 sum to 18-20 min)
    python training/train_all.py --only arbitration

Steps (each skipped when its output exists, so a killed run resumes):

1. Direct-control data of the 19 training participants, 1,400 episodes per family
   (``sa-arm collect``): the intent training data.
2. Expert datasets: 3,000 optimized trajectories (open) and 24,000 (obstacles) (``sa-arm expert``).
3. Motion networks, including the obstacle network's on-policy aggregation round
   (see ``training/motion.md``).
4. Intent networks: ``intent.pt`` on open data, ``intent_obstacles.pt`` on obstacle data
   (``training/intent.json``, ``training/intent.md``).
5. Learned arbitration by hindsight data aggregation, per scene family, with the intent model
   trained on ``open`` only (the paper's setting): pretraining on 100 direct-control episodes,
   then 4 rounds of 30 shared-control episodes, each warm-started from the last
   (``sa-arm aggregate ... --install``), once with the paper's geometric blend and once with
   the linear blend (``--blend linear``, the ``learned-linear`` mode). The round checkpoints are
   shipped as ``arbitration_<family>[_linear]_r<R>.pt`` and the final ones as
   ``arbitration_<family>[_linear].pt``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CK = ROOT / "assets" / "checkpoints"
DATA = ROOT / "data"


def run(*args: str) -> None:
    print("+", " ".join(args), flush=True)
    subprocess.run(args, check=True, cwd=ROOT)


def sa_arm(*args: str) -> None:
    run(sys.executable, "-m", "sa_arm.cli", *args)


def data() -> None:
    for family in ("open", "obstacles"):
        out = DATA / f"direct_{family}.h5"
        sa_arm(
            "collect",
            "--world",
            "planar",
            "--mode",
            "direct",
            "--scenes",
            family,
            "--participants",
            "train",
            "--episodes",
            "1400",
            "--out",
            str(out),
        )
        expert = DATA / f"expert_{family}.h5"
        if not expert.exists():
            n = "3000" if family == "open" else "24000"
            sa_arm(
                "expert",
                "--scenes",
                family,
                "--trajectories",
                n,
                "--seed",
                "1",
                "--out",
                str(expert),
            )


def motion() -> None:
    if not (CK / "motion_open.pt").exists():
        sa_arm(
            "train",
            "motion",
            "--data",
            str(DATA / "expert_open.h5"),
            "--out",
            str(CK / "motion_open.pt"),
            "--epochs",
            "40",
            "--batch-size",
            "1024",
            "--lr",
            "2e-3",
        )
    if not (CK / "motion_obstacles.pt").exists():
        v0 = DATA / "motion_obstacles_v0.pt"
        if not v0.exists():
            sa_arm(
                "train",
                "motion",
                "--data",
                str(DATA / "expert_obstacles.h5"),
                "--out",
                str(v0),
                "--epochs",
                "20",
                "--batch-size",
                "2048",
                "--lr",
                "3e-3",
            )
        dagger = DATA / "expert_obstacles_dagger1.h5"
        if not dagger.exists():
            code = (
                "from sa_arm.policy.motion_dagger import MotionAggregateConfig, "
                "aggregate_motion_states as a\n"
                f"a(MotionAggregateConfig(checkpoint={str(v0)!r}, out={str(dagger)!r}, "
                "episodes=3000, states_per_episode=4, seed=2))"
            )
            run(sys.executable, "-c", code)
        sa_arm(
            "train",
            "motion",
            "--data",
            str(DATA / "expert_obstacles.h5"),
            "--extra-data",
            str(dagger),
            "--out",
            str(CK / "motion_obstacles.pt"),
            "--epochs",
            "20",
            "--batch-size",
            "2048",
            "--lr",
            "3e-3",
        )


def intent() -> None:
    recipes = json.loads((ROOT / "training" / "intent.json").read_text())
    todo = [name for name, r in recipes.items() if not (ROOT / r["out"]).exists()]
    if todo:
        run(sys.executable, str(ROOT / "training" / "intent_train.py"), *todo)


def arbitration() -> None:
    for family in ("open", "obstacles"):
        for blend, suffix in (("geometric", ""), ("linear", "_linear")):
            if (CK / f"arbitration_{family}{suffix}.pt").exists():
                continue
            sa_arm(
                "aggregate",
                "--scenes",
                family,
                "--blend",
                blend,
                "--out",
                str(ROOT / "runs" / f"aggregate_{family}{suffix}"),
                "--rounds",
                "4",
                "--episodes-per-round",
                "30",
                "--pretrain-episodes",
                "100",
                "--install",
            )


STEPS = {"data": data, "motion": motion, "intent": intent, "arbitration": arbitration}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--only", choices=sorted(STEPS), action="append")
    args = parser.parse_args()
    for name, step in STEPS.items():
        if not args.only or name in args.only:
            step()


if __name__ == "__main__":
    main()
