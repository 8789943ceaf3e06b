"""Build the fixed evaluation scene sets shipped in assets/scenes/ (reproducible).

python tools/build_scene_sets.py
"""

from __future__ import annotations

from pathlib import Path

from sa_arm.scene import EVAL_SET_SEED, EVAL_SET_SIZE, SCENE_FAMILIES, sample_scenes, save_scene_set

OUT = Path(__file__).resolve().parents[1] / "assets" / "scenes"


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    for family in SCENE_FAMILIES:
        scenes = sample_scenes(family, EVAL_SET_SIZE, EVAL_SET_SEED)
        save_scene_set(OUT / f"{family}.json", scenes, family=family, seed=EVAL_SET_SEED)
        print(f"{family}: {len(scenes)} scenes -> {OUT / f'{family}.json'}")


if __name__ == "__main__":
    main()
