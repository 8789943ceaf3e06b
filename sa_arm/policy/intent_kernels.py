"""The numpy kernels of :class:`~sa_arm.policy.intent_predictor.IntentPredictor`.

:class:`TapDeconv` is a stride-2 transposed convolution (kernel 4, padding 1) computed tap by
tap: output pixel ``(2m + a, 2n + b)`` only sees inputs ``(m + d, n + e)``,
``d, e in {-1, 0, 1}``, through tap ``k(a, d)`` with ``k(0, 0) = 1, k(0, -1) = 3, k(1, 1) = 0,
k(1, 0) = 2`` (from ``y = 2 i - 1 + k``), i.e. four taps per output pixel (the sub-pixel view of
Shi et al. 2016). :class:`OneEpisode` is the predictor's whole step at batch 1, the live loops,
with :class:`ObjectCell`, the object-wise LSTM's step, for the models that have one.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, cast

import numpy as np

from sa_arm.constants import N_OBJECTS
from sa_arm.policy.intent import PER_OBJECT, axis_masks, check_features

if TYPE_CHECKING:
    from sa_arm.policy.intent_predictor import IntentPredictor

TAP = {(0, 0): 1, (0, -1): 3, (1, 1): 0, (1, 0): 2}
"""Sub-pixel tap table ``(output parity a, input offset d) -> kernel index k``."""


class TapDeconv:
    """One stride-2 ConvTranspose2d (kernel 4, padding 1): a product, then a 4-tap gather.

    ``Z = W^T X`` gives every kernel tap's contribution at every input pixel (one product over
    the input channels); output pixel ``(2m + a, 2n + b)`` is the sum of the four taps
    ``(k(a, d), k(b, e))`` read at input pixel ``(m + d, n + e)`` of the zero-padded map.
    """

    def __init__(self, weight: np.ndarray, bias: np.ndarray, size: int) -> None:
        self.c_in, self.c_out = weight.shape[:2]
        self.size = s = size
        self.wt = weight.reshape(self.c_in, self.c_out * 16).T.copy()  # rows (c_out, ky, kx)
        self.bias = bias[:, None, None]
        p = s + 2
        co, m, a, n, b = np.meshgrid(
            np.arange(self.c_out), np.arange(s), (0, 1), np.arange(s), (0, 1), indexing="ij"
        )
        taps = []
        for (pa, d), ky in TAP.items():
            for (pb, e), kx in TAP.items():
                taps.append((pa, d, ky, pb, e, kx))
        idx = np.zeros((*co.shape, 4), dtype=np.int64)
        for ta in (0, 1):
            for tb in (0, 1):
                sel = [t for t in taps if t[0] == ta and t[3] == tb]
                where = (a == ta) & (b == tb)
                for j, (_, d, ky, _, e, kx) in enumerate(sel):
                    row = co * 16 + ky * 4 + kx
                    col = (m + 1 + d) * p + (n + 1 + e)
                    idx[..., j][where] = (row * p * p + col)[where]
        self.idx = np.ascontiguousarray(np.moveaxis(idx, -1, 0).reshape(4, -1))
        self.pad = np.zeros((0, self.c_in, p * p))
        # batch 1: the same taps read from the unpadded product W^T X (rows (c_out, ky, kx),
        # columns (m, n)); a tap that falls on the zero border reads the 0.0 kept after it
        rows, cols = np.divmod(self.idx, p * p)
        r, c = np.divmod(cols, p)
        inside = (r >= 1) & (r <= s) & (c >= 1) & (c <= s)
        flat = rows * s * s + (r - 1) * s + (c - 1)
        n_z = self.c_out * 16 * s * s
        # z_one = [products W^T X | 0.0 | bias]: a fifth "tap" reads each output's bias
        bias_tap = n_z + 1 + np.repeat(np.arange(self.c_out), 4 * s * s)
        self.idx_one = np.vstack([np.where(inside, flat, n_z), bias_tap])
        self.z_one = np.zeros(n_z + 1 + self.c_out, dtype=weight.dtype)
        self.z_one[n_z + 1 :] = bias
        self._products = self.z_one[:n_z].reshape(len(self.wt), s * s)
        self._taps = np.empty(self.idx_one.shape, dtype=weight.dtype)

    def one(self, x: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """One map (C_in, size * size) -> (C_out, 4 size * size), rows (c_out), columns in
        :meth:`__call__`'s pixel order: the same products, the four taps and the bias summed
        in one reduction (4 numpy calls). ``out``: a (C_out * 4 size * size,) buffer."""
        np.matmul(self.wt, x, out=self._products)
        np.take(self.z_one, self.idx_one, out=self._taps, mode="clip")  # indices in range
        return np.add.reduce(self._taps, axis=0, out=out).reshape(self.c_out, -1)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """(N, C_in, size, size) -> (N, C_out, 2 size, 2 size)."""
        n, s = len(x), self.size
        if n == 1:
            y = self.one(x.reshape(self.c_in, s * s))
            return y.reshape(n, self.c_out, 2 * s, 2 * s)
        if len(self.pad) != n:
            self.pad = np.zeros((n, self.c_in, (s + 2) * (s + 2)), dtype=self.wt.dtype)
        self.pad.reshape(n, self.c_in, s + 2, s + 2)[:, :, 1:-1, 1:-1] = x
        # batches: one 2-D product, then 16 shifted slice-adds (no index arrays)
        p2 = self.pad.shape[-1]
        z = self.wt @ self.pad.transpose(1, 0, 2).reshape(self.c_in, n * p2)
        z = z.reshape(self.c_out, 4, 4, n, s + 2, s + 2)
        out = np.empty((n, self.c_out, s, 2, s, 2), dtype=self.wt.dtype)
        for a in (0, 1):
            for b in (0, 1):
                acc: float | np.ndarray = 0.0
                for (pa, d), ky in TAP.items():
                    for (pb, e), kx in TAP.items():
                        if pa == a and pb == b:
                            acc = acc + z[:, ky, kx, :, 1 + d : 1 + d + s, 1 + e : 1 + e + s]
                # every (a, b) has four taps, so acc is an array here
                out[:, :, :, a, :, b] = np.moveaxis(cast(np.ndarray, acc), 1, 0)
        return out.reshape(n, self.c_out, 2 * s, 2 * s) + self.bias


class ObjectCell:
    """The object-wise LSTM of one episode (:meth:`IntentPredictor._object_step` at batch 1).

    The four slots are the rows of one product ``[f_i | |v| |a_u| | h_i | 1] @ [W_own; W_speed;
    W_h; b]`` (4, 4 H_o), and the raster-weight term ``w . h_i + b`` is a second product on the
    ``[h_i | 1]`` columns of the same buffer, where the cell writes ``h_i``.
    """

    def __init__(self, pred: IntentPredictor) -> None:
        dt, ho = pred.dtype, pred.object_hidden
        speeds = 2
        self.w = np.concatenate([pred._wxo_own, pred._wxo_speed, pred._who, pred._bo[None]])
        self.w_out = np.append(pred._wout, pred._bout).astype(dt)  # (H_o + 1,)
        self.xo = np.zeros((N_OBJECTS, PER_OBJECT + speeds + ho + 1), dtype=dt)
        k = PER_OBJECT + speeds
        self.own, self.speeds = self.xo[:, :PER_OBJECT], self.xo[:, PER_OBJECT:k]
        self.h, self.h1 = self.xo[:, k : k + ho], self.xo[:, k:]
        self.c = np.zeros((N_OBJECTS, ho), dtype=dt)
        self.z = np.zeros((N_OBJECTS, 4 * ho), dtype=dt)
        self.s = np.zeros((N_OBJECTS, 4 * ho), dtype=dt)
        self.s_i, self.s_f = self.s[:, :ho], self.s[:, ho : 2 * ho]
        self.z_g, self.s_o = self.z[:, 2 * ho : 3 * ho], self.s[:, 3 * ho :]
        self.out = np.zeros(N_OBJECTS, dtype=dt)

    def reset(self) -> tuple[np.ndarray, np.ndarray]:
        """Zero the state; views ``(h_o, c_o)`` (4, H_o) of it for the predictor."""
        self.xo[:] = 0.0
        self.xo[:, -1] = 1.0
        self.c[:] = 0.0
        return self.h, self.c

    def step(self, x: np.ndarray) -> np.ndarray:
        """Advance on the step's features ``x`` (F,): the raster-weight terms (4,)."""
        self.own[:] = x[6 : 6 + PER_OBJECT * N_OBJECTS].reshape(N_OBJECTS, PER_OBJECT)
        self.speeds[:] = np.hypot(x[2:5:2], x[3:6:2])  # |v|, |a_u| [m/s], every slot
        z, s, c = self.z, self.s, self.c
        np.matmul(self.xo, self.w, out=z)
        np.tanh(z, out=z)  # pre-halved i, f, o sums, as in the global LSTM
        np.multiply(z, 0.5, out=s)
        s += 0.5
        c *= self.s_f
        c += self.s_i * self.z_g
        np.tanh(c, out=self.h)
        self.h *= self.s_o
        return np.matmul(self.h1, self.w_out, out=self.out)


class OneEpisode:
    """The step of one episode (batch 1, the live loops) for every decoder.

    The same function as :meth:`IntentPredictor._advance` plus the read-out, on preallocated
    buffers of the predictor's precision, in ~25 numpy calls instead of ~70:

    - the LSTM's two products are one, ``[x, h] @ [W_x; W_h]``, and ``h`` lives in that input;
    - ``fc`` and the scene-skip weights ``beta`` are one product on ``h``;
    - the skip term is one product ``R beta`` with ``R[(i, j), k] = e_x[k, i] e_y[k, j]``, and
      the read-out is ``c = M e / sum(e)`` with ``M[k, (i, j)] = m_x[k, i] m_y[k, j]`` on the
      unnormalised ``e = exp(l - max l)``; ``R`` and ``M`` are rebuilt when an object moves;
    - the object-wise LSTM (:class:`ObjectCell`) adds its terms to ``beta`` before ``R beta``;
    - the mixture decoder's scores need no map: with ``pi = softmax(beta)`` and ``K`` the
      unit-mass rasters (rows of ``R^T``), ``c = pi_free M e / sum(e) + A pi_goals`` with
      ``A = M K^T`` (4, 5), rebuilt with ``M`` and ``R``; the map is only formed if asked for.
    """

    def __init__(self, pred: IntentPredictor) -> None:
        self.pred = pred
        dt, hd, g2 = pred.dtype, pred.hidden, pred.grid**2
        self.n_in = n_in = pred._wx.shape[0]
        # biases as weights of a constant input 1.0 kept after h: [x | h | 1] @ [W_x; W_h; b]
        self.w = np.concatenate([pred._wx, pred._wh, pred._b[None]])  # (F + H + 1, 4 H)
        self.xh1 = np.zeros(n_in + hd + 1, dtype=dt)
        self.x, self.h, self.h1 = self.xh1[:n_in], self.xh1[n_in:-1], self.xh1[n_in:]
        self.c = np.zeros(hd, dtype=dt)
        self.z = np.zeros(4 * hd, dtype=dt)
        self.s = np.zeros(4 * hd, dtype=dt)
        # gate views: sigmoid(i), sigmoid(f), tanh(g), sigmoid(o)
        self.s_i, self.s_f, self.z_g, self.s_o = (
            self.s[:hd],
            self.s[hd : 2 * hd],
            self.z[2 * hd : 3 * hd],
            self.s[3 * hd :],
        )
        n_fc = pred._wfc.shape[1]
        heads = [pred._wfc, pred._wb] if pred._skip else [pred._wfc]
        b_head = np.concatenate([pred._bfc, pred._bb] if pred._skip else [pred._bfc])
        self.w_head = np.concatenate([np.concatenate(heads, axis=1), b_head[None]])
        self.head = np.zeros(self.w_head.shape[1], dtype=dt)
        self.fc, self.beta = self.head[:n_fc], self.head[n_fc:]
        self.fc_map = self.fc.reshape(pred._c0, -1)
        d1, d2 = pred._d1, pred._d2
        self.y1 = np.zeros(d1.c_out * 4 * pred._base**2, dtype=dt)
        self.y1_map = self.y1.reshape(d1.c_out, -1)
        # d2 without its bias (one constant on every logit: the softmax removes it), and the
        # skip term R beta as a fifth row of its taps, so one reduction sums both
        self.idx2 = np.ascontiguousarray(d2.idx_one[:4])
        self.taps2 = np.zeros((5, g2), dtype=dt)
        self.logits = np.zeros(g2, dtype=dt)
        # M with a row of ones below it: M' e = (c_1 ... c_4, sum e) in one product
        self.read = np.ones((N_OBJECTS + 1, g2), dtype=dt)
        self.masks = self.read[:N_OBJECTS].reshape(N_OBJECTS, pred.grid, pred.grid)
        self.rasters = np.zeros((N_OBJECTS + 1, pred.grid, pred.grid), dtype=dt)  # R^T
        self.rasters_t = self.rasters.reshape(N_OBJECTS + 1, g2)
        self.mixture = pred.mixture
        self.mass = np.zeros((N_OBJECTS, N_OBJECTS + 1), dtype=dt)  # A = M K^T (mixture)
        self.objects = ObjectCell(pred) if pred.object_hidden else None

    def reset(self) -> tuple[np.ndarray, np.ndarray]:
        """Zero the LSTM states; views ``(h, c)`` (1, H) of the global one for the predictor
        (the object-wise one's: :attr:`objects`)."""
        self.xh1[:] = 0.0
        self.xh1[-1] = 1.0
        self.c[:] = 0.0
        if self.objects is not None:
            self.objects.reset()
        self.scene: tuple[list[list[float]], list[float], list[float]] | None = None
        return self.h[None], self.c[None]

    def set_scene(self, objects: np.ndarray, sides: np.ndarray, place: np.ndarray) -> None:
        """Rebuild ``M`` and ``R`` for objects (1, 4, 2), sides (1, 4) [m], place (1, 2) [m].

        :func:`axis_masks` and :meth:`IntentPredictor._raster_factors` on one episode's arrays.
        In a carry only the held object moves, so only the rows of objects that moved since the
        last call are rebuilt.
        """
        scene = (objects[0].tolist(), sides[0].tolist(), place[0].tolist())
        last, self.scene = self.scene, scene
        if last is None or scene[1:] != last[1:]:  # a new scene: every row
            self._rows(objects[0], sides[0], np.concatenate([objects[0], place]))
        else:
            for k, (now, then) in enumerate(zip(scene[0], last[0], strict=True)):
                if now != then:
                    o, s = objects[0, k : k + 1], sides[0, k : k + 1]
                    self._rows(o, s, o, k)
        if self.mixture:
            np.matmul(self.read[:N_OBJECTS], self.rasters_t.T, out=self.mass)

    def _rows(self, o: np.ndarray, sides: np.ndarray, goals: np.ndarray, k: int = 0) -> None:
        """Rows ``k, k + 1, ...`` of ``M`` (objects ``o`` (K, 2), ``sides`` (K,) [m]) and of
        ``R^T`` (goals (K', 2) [m])."""
        mx, my = axis_masks(o, sides, self.pred.grid)
        np.multiply(mx[:, :, None], my[:, None, :], out=self.masks[k : k + len(o)])
        if self.pred._skip:
            ex, ey = self.pred._raster_factors(goals)
            np.multiply(ex[:, :, None], ey[:, None, :], out=self.rasters[k : k + len(goals)])

    def step(self, row: list[float], heatmap: bool) -> tuple[np.ndarray, np.ndarray | None]:
        """Advance on one feature row: scores (1, 4), and the (1, G, G) map if asked for.

        Raises:
            InvalidCommandError: NaN / inf in the features (the state is left as it was).
        """
        x, z, s, c, h = self.x, self.z, self.s, self.c, self.h
        x[:] = row
        if not math.isfinite(x.sum()):
            check_features(x[None])  # names the problem
        np.matmul(self.xh1, self.w, out=z)
        np.tanh(z, out=z)  # pre-halved i, f, o sums: sigmoid = (1 + tanh(z / 2)) / 2
        np.multiply(z, 0.5, out=s)
        s += 0.5
        c *= self.s_f
        c += self.s_i * self.z_g
        np.tanh(c, out=h)
        h *= self.s_o
        np.matmul(self.h1, self.w_head, out=self.head)
        if self.objects is not None:
            self.beta[:N_OBJECTS] += self.objects.step(x)
        np.maximum(self.fc, 0.0, out=self.fc)
        self.pred._d1.one(self.fc_map, out=self.y1)
        np.maximum(self.y1, 0.0, out=self.y1)
        d2 = self.pred._d2
        np.matmul(d2.wt, self.y1_map, out=d2._products)
        taps2 = self.taps2
        np.take(d2.z_one, self.idx2, out=taps2[:4], mode="clip")
        if self.pred._skip and not self.mixture:
            np.matmul(self.beta, self.rasters_t, out=taps2[4])
        e = np.add.reduce(taps2, axis=0, out=self.logits)
        e -= e.max()
        np.exp(e, out=e)
        read = np.matmul(self.read, e)  # (c_1 ... c_4, sum e), unnormalised
        if self.mixture:
            return self._mixture(e, read, heatmap)
        scores = read[:N_OBJECTS] / read[N_OBJECTS]
        if not heatmap:
            return scores[None], None
        return scores[None], (e / read[N_OBJECTS]).reshape(1, self.pred.grid, self.pred.grid)

    def _mixture(
        self, e: np.ndarray, read: np.ndarray, heatmap: bool
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """The mixture decoder's scores (and map) from the free part's unnormalised ``e``."""
        pi = np.exp(self.beta - self.beta.max())
        pi /= pi.sum()
        free, goals = pi[-1] / read[N_OBJECTS], pi[:-1]
        scores = free * read[:N_OBJECTS] + self.mass @ goals
        if not heatmap:
            return scores[None], None
        p = free * e + goals @ self.rasters_t
        return scores[None], p.reshape(1, self.pred.grid, self.pred.grid)
