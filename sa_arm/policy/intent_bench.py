"""Speed of intent inference: the stateful step of the live loop (``intent.step_us``).

``intent.step_us`` is one :meth:`IntentPredictor.step` at batch 1 (features, LSTM cell,
decoder, softmax heatmap, read-out, window, goal) [us], timed with ``time.perf_counter_ns``
after a warm-up. Beside it, for comparison in the same run: the object-wise model
(``intent.objectwise_step_us``, if ``intent_objectwise.pt`` is shipped), the same step in
eager torch under ``torch.inference_mode`` (``intent.torch_step_us``) and a batched step of
1024 episodes (``intent.batch_step_us``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from sa_arm.bench import figure, timed, timed_with_probe
from sa_arm.policy.intent import IntentNet, intent_features
from sa_arm.policy.intent_eval import shipped_checkpoints
from sa_arm.policy.intent_predictor import IntentPredictor


def _net() -> IntentNet:
    shipped = shipped_checkpoints()
    return IntentNet.load(shipped[0]) if shipped else IntentNet().eval()


_Inputs = tuple[
    np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray
]
"""position, velocity, a_u, objects, place, obstacles, held, object_sides (step's order)."""


def _inputs(n: int, seed: int = 0) -> _Inputs:
    rng = np.random.default_rng(seed)
    return (
        rng.uniform(0.0, 0.4, (n, 2)),
        rng.normal(0.0, 0.1, (n, 2)),
        rng.normal(0.0, 0.1, (n, 2)),
        rng.uniform(0.0, 0.4, (n, 4, 2)),
        rng.uniform(0.0, 0.4, (n, 2)),
        np.zeros((n, 3, 6)),
        np.full(n, -1),
        np.full((n, 4), 0.04),
    )


def bench_intent(repeats: int = 3000) -> dict[str, dict[str, Any]]:
    """``{"intent.step_us": {"median", "p99", "unit"}, ...}`` (see the module docstring)."""
    net = _net()
    pred = IntentPredictor(net)
    one = _inputs(1)
    pred.reset(1)
    samples, probe = timed_with_probe(lambda: pred.step(*one), repeats, 200)
    figures = {"intent.step_us": figure(samples, "us", probe, batch=1, model=pred.name)}
    objectwise = [p for p in shipped_checkpoints() if p.endswith("intent_objectwise.pt")]
    if objectwise:  # the object-wise model beside it, same inputs, same run
        ow = IntentPredictor.from_checkpoint(objectwise[0])
        ow.reset(1)
        samples, probe = timed_with_probe(lambda: ow.step(*one), repeats, 200)
        figures["intent.objectwise_step_us"] = figure(samples, "us", probe, batch=1, model=ow.name)
    batch = _inputs(1024)
    big = IntentPredictor(net)
    big.reset(1024)
    figures["intent.batch_step_us"] = figure(
        timed(lambda: big.step(*batch), 50, 5), "us", batch=1024
    )
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    state: dict[str, Any] = {"s": None}
    p, v, u, o, pl, obs, held, _ = (torch.as_tensor(a) for a in one)
    start = p.clone()
    goals = torch.cat([o, pl[:, None]], 1)[:, None].float()

    def torch_step() -> None:
        with torch.inference_mode():
            x = intent_features(p, v, u, o, pl, held, obs, start)[:, None].float()
            logits, state["s"] = net(x, goals, state["s"])
            torch.softmax(logits.flatten(-2), -1)

    figures["intent.torch_step_us"] = figure(timed(torch_step, 500, 50), "us", batch=1)
    torch.set_num_threads(threads)
    return figures
