"""Reading the intent heatmap: cells under each object, window sums, goal and confidence.

The formulas of :mod:`sa_arm.policy.intent` (paper Sec. "User intention inference"):
``c_i = sum_{cells under object i} p(cell)``; ``g*_t = argmax_i sum_{n=t-k+1}^{t} c_{i,n}``
(the paper's argmin is a typo: "the object with the maximum sum of scores"); confidence
``max_i S_i / sum_i S_i`` of the window sums ``S``. numpy and torch alike where it matters.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from sa_arm.constants import INTENT_GRID, N_OBJECTS, WORKSPACE_SIZE


def cell_centres(grid: int = INTENT_GRID, workspace: Any = WORKSPACE_SIZE) -> np.ndarray:
    """Cell centres along x and y, shape (2, grid) [m]."""
    key = (int(grid), float(workspace[0]), float(workspace[1]))
    if key not in _CENTRES:
        k = np.arange(grid) + 0.5
        _CENTRES[key] = np.stack([k * key[1] / grid, k * key[2] / grid])
        _CENTRES[key].flags.writeable = False
    return _CENTRES[key]


_CENTRES: dict[tuple[int, float, float], np.ndarray] = {}


def axis_masks(centres: Any, sides: Any, grid: int = INTENT_GRID) -> tuple[Any, Any]:
    """Cells under each square along x and y: ``|x_i - c_x| <= s / 2`` (separable masks).

    Args:
        centres: Square centres (..., K, 2) [m].
        sides: Side lengths (..., K) [m].

    Returns:
        ``(mx, my)``, each (..., K, grid), 1.0 under the square and 0.0 elsewhere.
    """
    torch_in = isinstance(centres, torch.Tensor)
    cc: np.ndarray | torch.Tensor = cell_centres(grid)
    if torch_in:
        cc = torch.tensor(cc, dtype=centres.dtype)
    half = sides[..., None] / 2.0
    mx = abs(cc[0] - centres[..., 0:1]) <= half
    my = abs(cc[1] - centres[..., 1:2]) <= half
    if torch_in:
        return mx.to(centres.dtype), my.to(centres.dtype)
    return mx.astype(float), my.astype(float)


def read_scores(heatmap: Any, objects: Any, sides: Any) -> Any:
    """Per-object scores ``c_i = sum_{cells under object i} p(cell)`` (the paper's ``c``).

    Args:
        heatmap: Probabilities (..., G, G) (``ij`` indexing).
        objects: Object centres (..., 4, 2) [m].
        sides: Object side lengths (..., 4) [m].

    Returns:
        Scores (..., 4) in [0, 1].
    """
    mx, my = axis_masks(objects, sides, heatmap.shape[-1])
    es = torch.einsum if isinstance(heatmap, torch.Tensor) else np.einsum
    return es("...ij,...ki,...kj->...k", heatmap, mx, my)


def window_sums(scores: Any, k: int) -> Any:
    """``S_t = sum_{n=max(0, t-k+1)}^{t} c_n`` over a time axis -2 of (..., T, 4) scores."""
    if isinstance(scores, torch.Tensor):
        cs = torch.cumsum(scores, dim=-2)
        lag = torch.zeros_like(cs)
        lag[..., k:, :] = cs[..., :-k, :]
        return cs - lag
    cs_np = np.cumsum(scores, axis=-2)
    lag_np = np.zeros_like(cs_np)
    lag_np[..., k:, :] = cs_np[..., :-k, :]
    return cs_np - lag_np


def goal_and_confidence(window: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``g* = argmax_i S_i`` and confidence ``max_i S_i / sum_i S_i`` of window sums (..., 4)."""
    total = window.sum(-1)
    g = np.argmax(window, axis=-1)
    top = window.max(-1)
    conf = np.where(total > 0, top / np.maximum(total, 1e-300), 1.0 / N_OBJECTS)
    return g, conf


def predict_goal(scores: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """``g*_t`` and confidence for every step of score sequences (..., T, 4) (window ``k``)."""
    return goal_and_confidence(window_sums(np.asarray(scores, dtype=float), k))
