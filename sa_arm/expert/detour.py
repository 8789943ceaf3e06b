"""Detour initialisations: a shortest collision-free polyline, for when the direct one fails.

Gauss-Newton on clearance hinges is local: started through an obstacle, it can settle in a
penetrating local minimum. The fallback initialisation is the shortest 8-connected path on a
grid of the free space (cells clearing every obstacle by the hinge margin), shortened by
string pulling into a polyline.
"""

from __future__ import annotations

import itertools

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from sa_arm.constants import WORKSPACE_SIZE
from sa_arm.geometry import scene_sdf

RESOLUTION = 0.005
"""Grid spacing of the free-space search [m]."""


def polyline_clearance(pts: np.ndarray, obstacles: np.ndarray, step: float = 0.003) -> float:
    """Smallest signed distance to the obstacles along a polyline, sampled every ``step`` [m]."""
    samples = [pts[:1]]
    for a, b in itertools.pairwise(pts):
        n = max(2, int(np.linalg.norm(b - a) / step) + 1)
        samples.append(a + np.linspace(0.0, 1.0, n)[:, None] * (b - a))
    return float(np.min(scene_sdf(np.vstack(samples), obstacles)))


def _grid() -> tuple[np.ndarray, int, int]:
    nx = round(WORKSPACE_SIZE[0] / RESOLUTION) + 1
    ny = round(WORKSPACE_SIZE[1] / RESOLUTION) + 1
    xs = np.linspace(0.0, WORKSPACE_SIZE[0], nx)
    ys = np.linspace(0.0, WORKSPACE_SIZE[1], ny)
    return np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1), nx, ny


_GRID, _NX, _NY = _grid()


def shortest_free_path(
    start: np.ndarray, goal: np.ndarray, obstacles: np.ndarray, clearance: float
) -> np.ndarray | None:
    """Shortest polyline ``start -> goal`` clearing ``obstacles`` by ``clearance`` [m].

    Returns:
        Polyline vertices (M, 2) [m] from start to goal, or ``None`` without a free path.
    """
    free = scene_sdf(_GRID, obstacles) >= clearance
    ids = np.arange(_NX * _NY).reshape(_NX, _NY)
    rows, cols, weights = [], [], []
    for di, dj in ((1, 0), (0, 1), (1, 1), (1, -1)):
        a = ids[max(0, -di) : _NX - max(0, di), max(0, -dj) : _NY - max(0, dj)]
        b = ids[max(0, di) : _NX + min(0, di) or None, max(0, dj) : _NY + min(0, dj) or None]
        fa = free.reshape(-1)[a.reshape(-1)]
        fb = free.reshape(-1)[b.reshape(-1)]
        ok = fa & fb
        rows.append(a.reshape(-1)[ok])
        cols.append(b.reshape(-1)[ok])
        weights.append(np.full(int(ok.sum()), RESOLUTION * np.hypot(di, dj)))
    n = _NX * _NY
    graph = coo_matrix(
        (np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)
    ).tocsr()

    def nearest_free(p: np.ndarray) -> int | None:
        d = np.linalg.norm(_GRID - p, axis=-1)
        d = np.where(free, d, np.inf)
        k = int(np.argmin(d))
        return k if np.isfinite(d.reshape(-1)[k]) and d.reshape(-1)[k] < 0.05 else None

    s, g = nearest_free(start), nearest_free(goal)
    if s is None or g is None:
        return None
    dist, pred = dijkstra(graph, directed=False, indices=s, return_predecessors=True)
    if not np.isfinite(dist[g]):
        return None
    cells = [g]
    while cells[-1] != s:
        cells.append(int(pred[cells[-1]]))
    pts = np.vstack([start, _GRID.reshape(-1, 2)[cells[::-1]], goal])
    return _string_pull(pts, obstacles, clearance)


def _string_pull(pts: np.ndarray, obstacles: np.ndarray, clearance: float) -> np.ndarray:
    """Greedy shortcutting: from each kept vertex jump to the farthest one in clear sight."""
    out = [pts[0]]
    i = 0
    while i < len(pts) - 1:
        j = len(pts) - 1
        while j > i + 1:
            seg = np.stack([pts[i], pts[j]])
            need = min(clearance, float(np.min(scene_sdf(seg, obstacles)))) - 1e-9
            if polyline_clearance(seg, obstacles) >= need:
                break
            j -= 1
        out.append(pts[j])
        i = j
    return np.array(out)
