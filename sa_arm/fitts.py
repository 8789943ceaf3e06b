"""An independent check that the simulated participants move like people: Fitts' law.

Fitts (1954) found that the time to acquire a target of width ``W`` at distance ``A`` is
``MT = a + b log2(A / W + 1)`` (Shannon form, MacKenzie 1992), with R^2 > 0.9 for people. The
participant model contains no such law: it emerges from submovements with signal-dependent noise
and their corrections. Here each (A, W) condition places one square target of side ``W`` at
distance ``A`` from the start (the other objects far off to the side), runs direct control with
the held-out participants, and measures the time from the start to the grasp press that
succeeds. The law is fitted to the condition means by least squares.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from sa_arm.operators.participant import SimulatedParticipants
from sa_arm.operators.population import participants_of
from sa_arm.rollout import episode_seed
from sa_arm.scene import Scene
from sa_arm.worlds.base import Phase
from sa_arm.worlds.planar import PlanarWorldBatch

DISTANCES = (0.06, 0.10, 0.16, 0.24)
"""Target distances A [m]."""
WIDTHS = (0.02, 0.03, 0.045, 0.06)
"""Target widths W (object sides) [m]."""


def fitts_scene(distance: float, width: float, angle: float) -> Scene:
    """Start at the bottom centre; the target at ``distance`` along ``angle`` [rad]."""
    start = np.array([0.20, 0.06])
    target = start + distance * np.array([np.cos(angle), np.sin(angle)])
    others = np.array([[0.03, 0.37], [0.37, 0.37], [0.03, 0.03]])
    return Scene(
        objects=np.vstack([target, others]),
        object_sides=np.array([width, 0.03, 0.03, 0.03]),
        target=0,
        place=np.array([0.37, 0.03]),
        start=start,
        family="open",
    )


@dataclass(frozen=True)
class FittsConfig:
    """``sa-arm fitts``: fit Fitts' law to simulated participants' direct-control reaches.

    Attributes:
        json: Output path.
        repetitions: Reaches per (A, W) condition and participant.
        seed: Run seed.
        participants: Participant split, or one participant's name (e.g. ``H03``).
    """

    json: str = "results/fitts.json"
    repetitions: int = 8
    seed: int = 0
    participants: str = "heldout"


def fitts_study(cfg: FittsConfig) -> dict[str, Any]:
    people = participants_of(cfg.participants)
    scenes, params, conds, seeds = [], [], [], []
    i = 0
    for a in DISTANCES:
        for w in WIDTHS:
            for p in people:
                for r in range(cfg.repetitions):
                    angle = np.pi / 2 + (r / max(cfg.repetitions - 1, 1) - 0.5) * np.pi / 2
                    scenes.append(fitts_scene(a, w, angle))
                    params.append(p)
                    conds.append((a, w))
                    seeds.append(episode_seed(cfg.seed, i))
                    i += 1
    world = PlanarWorldBatch(scenes)
    ops = SimulatedParticipants(params)
    ops.reset(scenes, seeds)
    view = world.view()
    grasp_time = np.full(len(scenes), np.nan)
    while not world.done.all() and np.isnan(grasp_time).any():
        a_u, press = ops.act(view)
        view, _, _ = world.step(a_u, press)
        newly = np.isnan(grasp_time) & (view.phase == int(Phase.GRASP))
        grasp_time[newly] = view.time[newly]
    conds_arr = np.array(conds)
    rows = []
    for a in DISTANCES:
        for w in WIDTHS:
            sel = (conds_arr[:, 0] == a) & (conds_arr[:, 1] == w)
            t = grasp_time[sel]
            rows.append(
                {
                    "A_m": a,
                    "W_m": w,
                    "ID_bits": float(np.log2(a / w + 1)),
                    "MT_mean_s": float(np.nanmean(t)),
                    "acquired": float(np.mean(np.isfinite(t))),
                    "n": int(sel.sum()),
                }
            )
    ids = np.array([r["ID_bits"] for r in rows])
    mts = np.array([r["MT_mean_s"] for r in rows])
    b, a0 = np.polyfit(ids, mts, 1)
    pred = a0 + b * ids
    r2 = 1.0 - np.sum((mts - pred) ** 2) / np.sum((mts - mts.mean()) ** 2)
    return {
        "law": "MT = a + b log2(A/W + 1)",
        "a_s": float(a0),
        "b_s_per_bit": float(b),
        "r2": float(r2),
        "conditions": rows,
        "config": cfg.__dict__,
    }
