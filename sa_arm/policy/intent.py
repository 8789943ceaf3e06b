"""User intent inference: an LSTM and a transposed-convolution decoder to a 28 x 28 heatmap.

The paper (Sec. "User intention inference", Fig. 2 top) predicts "the likelihood of intended
goal position given observed hand movement as a 28x28 discrete heatmap grid over the
environment", with an LSTM "followed by a convolution transpose layer to predict value for each
grid cell". Each object's score ``c`` is read from the grid, and the predicted goal is the
object with the largest score summed over the last ``k`` steps (the paper writes argmin; the
text says maximum, so it is argmax).

**Grid.** ``heatmap[..., i, j]`` is cell ``i`` along x and ``j`` along y (``ij`` indexing), of
centre ``((i + 1/2) W / G, (j + 1/2) H / G)`` [m] for a workspace ``W x H`` and ``G = 28``. The
heatmap is a distribution: ``p = softmax(logits)`` over all ``G^2`` cells.

**Inputs** (:func:`intent_features`, ``N_FEATURES = 55`` per step), chosen so that the LSTM sees
what a person at the screen sees, and nothing that reveals the target:

- gripper position ``p`` [m] (where the hand is says which objects are still plausible),
- gripper velocity ``v`` [m/s] and operator command ``a_u`` [m/s] (the hand motion itself;
  ``a_u`` leads ``v`` by the gripper's response time, so it carries the newest information),
- objects relative to the gripper ``r_i = o_i - p`` (4 x 2) [m]: goal-directedness is a
  relation between motion and goal, so relative positions let one set of weights serve every
  layout; with it, per object, the distance ``d_i = |r_i|`` [m], the direction agreements
  ``r_i . v / (d_i (|v| + v0))`` and ``r_i . a_u / (d_i (|a_u| + v0))`` (``v0`` =
  :data:`SPEED_SOFTENING`, so they fade to 0 at rest), and the progress made toward it since the
  start ``S`` of the episode, ``|o_i - S| - d_i`` [m] (the sufficient statistic of the
  Boltzmann-rational predictor of Dragan & Srinivasa 2013, given to the LSTM as a feature), and
  the distance of the object from the ray along the motion, ``|r_i x v| / (|v| + v0)`` [m],
- place location relative to the gripper ``place - p`` [m] (the goal of the carry phase),
- a holding flag (``held >= 0``): the goal switches from the target object to the place
  location at the grasp, and the flag is on the screen,
- obstacles in the relative (3, 6) encoding of :mod:`sa_arm.policy.motion` (present, is_box,
  ``c - p``, size) [m]: with obstacles, curved paths around them are not a change of mind.

**Decoder.** ``h_t -> Linear -> (C0, G/4, G/4) -> ConvT(4, stride 2) -> ConvT(4, stride 2) ->
(G, G)`` logits. With ``scene_skip`` (default) the logits also get a scene-conditioned term
``sum_j beta_j(h_t) R_j(cell)`` where ``R_j`` is a fixed Gaussian raster (SD one cell) of
candidate goal ``j`` (4 objects, place) and ``beta = Linear(h_t)``. A transposed-convolution
decoder from a vector must otherwise learn a coordinate-to-pixel map, which generalises poorly
to unseen layouts (Liu et al. 2018, "CoordConv"); the raster lets the mass land on the objects
while the ConvT part keeps a free-form spatial likelihood. ``scene_skip=False`` is the plain
decoder (an ablation).

**Object-wise evidence** (``object_hidden > 0``, with ``scene_skip``). A second, small LSTM
with one set of weights runs once per object slot, on that object's features (``r_i``, ``d_i``,
the two direction agreements, progress, ray distance) and the speeds ``|v|``, ``|a_u|``
(:data:`OBJECT_FEATURES`, normalised with statistics pooled over the slots). Its hidden state
``h_i`` adds ``w . h_i + b`` to object ``i``'s raster weight ``beta_i``. The slot order means
nothing, and this path is permutation-equivariant by construction: the same evidence raises
the same object whatever slot it sits in, which the single LSTM has to learn from data (and,
trained on ~1,400 episodes, does not, early in the reach; ``training/intent.md``).

**Mixture decoder** (``mixture``). The heatmap is the mixture
``p = sum_j pi_j K_j + pi_free softmax(ConvT logits)`` with ``pi = softmax(beta_1..5,
beta_free)``, ``K_j`` the Gaussian raster of candidate ``j`` normalised to unit mass (the shape of
the training target's blob), and the returned logits are ``log p``. Each object's score is then
about ``pi_i`` times the raster mass under its square, so the read-out term of the loss trains
the object weights ``beta_i`` as a softmax over the candidates, rather than through their
raster added to free-form logits (where, on ~1,400 episodes, the ConvT part memorises layouts
and the object path is left underfitted; ``training/intent.md``).

**The object-wise model** (``intent_objectwise.pt``): ``object_hidden = 16``, the mixture
decoder and ``global_scene = False`` (the global LSTM reads the motion, the holding flag and
the obstacles, and sets the place weight and the free-form part). On 1,000 held-out episodes it
lifts top-1 accuracy at 25 % of the reach from 74.0 to 81.5 % and at 50 % from 88.1 to 91.4 %,
but it lowers shared-control performance, so the defaults (and ``intent.pt``, used by every
shared-control mode) stay the single-LSTM model: the paper's LSTM + transposed-convolution
architecture, with this module's inputs and raster skip (above; ``training/intent.md``). Checkpoints
without these fields load as that model.

**Read-out** (:func:`read_scores`): ``c_i = sum_{cells under object i} p(cell)``, the cells
whose centres lie inside object ``i``'s square of side ``s_i``.
**Goal** (:func:`predict_goal`): ``g*_t = argmax_i sum_{n=t-k+1}^{t} c_{i,n}`` (window cut at the
episode start; ``k`` is chosen on validation data at training and stored in the checkpoint).
**Confidence**: ``max_i S_i / sum_i S_i`` with ``S`` the window sums, the normalised window
score of ``g*`` in [1/4, 1] (meaningful in the reach; in the carry the goal is the place).

**Use.** :meth:`IntentNet.infer` runs raw (B, T) sequences differentiably inside a larger torch
graph (stateful: pass ``state`` back); :class:`sa_arm.policy.intent_predictor.IntentPredictor`
is the fast numpy, stateful, batched step of live loops. Inputs constant in training are
switched off (:data:`CONSTANT_STD`), so the ``open`` model ignores obstacles it never saw.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import torch
from torch import nn

from sa_arm.constants import INTENT_GRID, MAX_OBSTACLES, N_OBJECTS, WORKSPACE_SIZE
from sa_arm.errors import CheckpointError, InvalidCommandError
from sa_arm.geometry import OBSTACLE_FEATURES
from sa_arm.policy.checkpoint import check_sds, load_checkpoint, save_checkpoint
from sa_arm.policy.intent_readout import (
    axis_masks,
    cell_centres,
    goal_and_confidence,
    predict_goal,
    read_scores,
    window_sums,
)

KIND = "intent"
N_CANDIDATES = N_OBJECTS + 1
"""Candidate goals: the four objects and the place location."""
PER_OBJECT = 7
"""Features per object: r_i (2), d_i, cos_v, cos_u, progress, ray distance."""
N_FEATURES = 6 + PER_OBJECT * N_OBJECTS + 2 + 1 + MAX_OBSTACLES * OBSTACLE_FEATURES
"""Per-step input width: p, v, a_u, 4 x (r_i, d_i, cos_v, cos_u, progress, ray distance),
place - p, holding, 3 x obstacle slot."""
CONSTANT_STD = 1e-6
"""Input features whose training SD is below this are constant there and switched off
(normalised to 0), so that a model never relies on an input it has not seen vary (e.g. the
obstacle slots of a model trained on open scenes)."""
SPEED_SOFTENING = 0.02
"""Speed added to |v| and |a_u| in the direction cosines [m/s], so that they fade to 0 at rest."""
OBJECT_FEATURES = PER_OBJECT + 2
"""Inputs per object of the object-wise LSTM: the object's features and ``|v|``, ``|a_u|``."""
SCENE_COLUMNS = (
    *range(0, 2),
    *range(6, 6 + PER_OBJECT * N_OBJECTS),
    6 + PER_OBJECT * N_OBJECTS,
    6 + PER_OBJECT * N_OBJECTS + 1,
)
"""Feature columns of the layout: gripper position, the objects' features, place - p."""
STATE = tuple[torch.Tensor, ...]
"""Recurrent state of :class:`IntentNet`: ``(h, c)``, and ``(h_o, c_o)`` of the object LSTM."""


def object_inputs(features: torch.Tensor) -> torch.Tensor:
    """Raw inputs of the object-wise LSTM, (..., 4, OBJECT_FEATURES), from (..., N_FEATURES).

    Per object slot: its ``PER_OBJECT`` features, then the speeds ``|v|`` and ``|a_u|`` [m/s].
    (The numpy step of :class:`~sa_arm.policy.intent_predictor.IntentPredictor` splits the
    input weights instead of building this array.)
    """
    per = features[..., 6 : 6 + PER_OBJECT * N_OBJECTS]
    per = per.reshape(*per.shape[:-1], N_OBJECTS, PER_OBJECT)
    speeds = torch.stack(
        [
            torch.linalg.vector_norm(features[..., 2:4], dim=-1),
            torch.linalg.vector_norm(features[..., 4:6], dim=-1),
        ],
        -1,
    )
    return torch.cat([per, speeds[..., None, :].expand(*per.shape[:-1], 2)], -1)


@dataclass(frozen=True)
class IntentNetConfig:
    """Architecture of :class:`IntentNet`.

    Attributes:
        hidden: LSTM hidden units [-].
        channels: Channels of the decoder's first map and of the map after the first ConvT [-].
        scene_skip: Add the scene-conditioned raster term to the logits (module docstring).
        grid: Cells per side (the paper's 28; a multiple of 4) [-].
        workspace: Workspace size (x, y) the grid covers [m].
        raster_sigma: SD of the candidate rasters of ``scene_skip`` [cells].
        object_hidden: Units of the object-wise LSTM (module docstring, "Object-wise
            evidence"); 0 turns it off (the model of the paper's figure alone) [-].
        mixture: Decode the heatmap as a mixture (module docstring, "Mixture decoder")
            instead of adding the raster term to the ConvT logits (needs ``scene_skip``).
        global_scene: The global LSTM reads the layout (absolute gripper position, objects,
            place); False switches those inputs off (:data:`SCENE_COLUMNS`), so that goal
            evidence reaches the map only through the object path and the rasters (needs
            ``object_hidden``).
    """

    hidden: int = 64
    channels: tuple[int, int] = (16, 8)
    scene_skip: bool = True
    grid: int = INTENT_GRID
    workspace: tuple[float, float] = WORKSPACE_SIZE
    raster_sigma: float = 1.0
    object_hidden: int = 0
    mixture: bool = False
    global_scene: bool = True

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["channels"] = list(self.channels)
        d["workspace"] = list(self.workspace)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> IntentNetConfig:
        return cls(
            hidden=int(d["hidden"]),
            channels=(int(d["channels"][0]), int(d["channels"][1])),
            scene_skip=bool(d["scene_skip"]),
            grid=int(d["grid"]),
            workspace=(float(d["workspace"][0]), float(d["workspace"][1])),
            raster_sigma=float(d["raster_sigma"]),
            object_hidden=int(d.get("object_hidden", 0)),
            mixture=bool(d.get("mixture", False)),
            global_scene=bool(d.get("global_scene", True)),
        )


def check_grid(grid: int, workspace: Any, where: str = "checkpoint") -> None:
    """Refuse a heatmap grid or workspace other than this package's.

    Raises:
        CheckpointError: ``grid`` differs from :data:`INTENT_GRID` or ``workspace`` [m] from
            :data:`WORKSPACE_SIZE`; the message names both.
    """
    if int(grid) != INTENT_GRID:
        raise CheckpointError(
            f"{where}: intent grid is {grid} x {grid} cells, the scene's is "
            f"{INTENT_GRID} x {INTENT_GRID}"
        )
    if not np.allclose(np.asarray(workspace, dtype=float), WORKSPACE_SIZE):
        raise CheckpointError(
            f"{where}: intent heatmap covers a workspace of {tuple(workspace)} m, the scene's is "
            f"{WORKSPACE_SIZE} m"
        )


def check_features(x: Any) -> None:
    """Refuse features of the wrong width or with NaN / inf.

    Raises:
        InvalidCommandError: last dimension not :data:`N_FEATURES`, or a non-finite entry.
    """
    shape = tuple(x.shape)
    if not shape or shape[-1] != N_FEATURES:
        raise InvalidCommandError(
            f"intent features: expected width {N_FEATURES} (p, v, a_u, 4 x {PER_OBJECT} object "
            f"features, "
            f"place, holding, 3 obstacle slots), got shape {shape}"
        )
    finite = torch.isfinite(x).all() if isinstance(x, torch.Tensor) else np.isfinite(x).all()
    if not bool(finite):
        raise InvalidCommandError("intent features: contain NaN or inf")


def check_goals(goals: torch.Tensor, lead: tuple[int, ...]) -> None:
    """Refuse decoder goals (..., 5, 2) [m] of another shape than the steps ``lead`` they
    belong to (broadcasting allowed), or with NaN / inf (their rasters would make the heatmap
    NaN).

    Raises:
        InvalidCommandError: naming the shapes, or the NaN / inf.
    """
    shape = tuple(goals.shape)
    want = f"(..., {N_CANDIDATES}, 2) for steps {lead} (the 4 objects and the place location [m])"
    if shape[-2:] != (N_CANDIDATES, 2):
        raise InvalidCommandError(f"goals: expected shape {want}, got {shape}")
    try:
        torch.broadcast_shapes(shape[:-2], lead)
    except RuntimeError:
        raise InvalidCommandError(f"goals: expected shape {want}, got {shape}") from None
    if not bool(torch.isfinite(goals).all()):
        raise InvalidCommandError("goals: contain NaN or inf")


def intent_features(
    position: Any,
    velocity: Any,
    a_u: Any,
    objects: Any,
    place: Any,
    held: Any,
    obstacles: Any,
    start: Any,
) -> Any:
    """Raw per-step inputs (..., N_FEATURES); numpy or torch (differentiable) alike.

    Args:
        position: Gripper position (..., 2) [m].
        velocity: Gripper velocity (..., 2) [m/s].
        a_u: Operator command (..., 2) [m/s].
        objects: Object centres (..., 4, 2) [m].
        place: Place location (..., 2) [m].
        held: Held object index (...,), -1 if none.
        obstacles: Obstacle encoding (..., 3, 6).
        start: Gripper position at the first step of the episode (..., 2) [m].
    """
    torch_in = isinstance(position, torch.Tensor)
    cat: Callable[..., Any] = torch.cat if torch_in else np.concatenate
    shape = tuple(obstacles.shape)
    if len(shape) < 2 or shape[-2:] != (MAX_OBSTACLES, OBSTACLE_FEATURES):
        raise InvalidCommandError(
            f"obstacles: expected shape (..., {MAX_OBSTACLES}, {OBSTACLE_FEATURES}), got {shape}"
        )
    if tuple(objects.shape)[-2:] != (N_OBJECTS, 2):
        raise InvalidCommandError(
            f"objects: expected shape (..., {N_OBJECTS}, 2), got {tuple(objects.shape)}"
        )
    for name, value in (
        ("position", position),
        ("velocity", velocity),
        ("a_u", a_u),
        ("place", place),
        ("start", start),
    ):
        if tuple(np.shape(value))[-1:] != (2,):
            raise InvalidCommandError(
                f"{name}: expected shape (..., 2) (x, y), got {tuple(np.shape(value))}"
            )
    p = position[..., None, :]
    norm = (
        (lambda a: torch.linalg.vector_norm(a, dim=-1))
        if torch_in
        else (lambda a: np.sqrt((a * a).sum(-1)))
    )
    r = objects - p
    d = norm(r)
    inv = 1.0 / (d + 1e-3)
    v0 = SPEED_SOFTENING
    cos_v = (r * velocity[..., None, :]).sum(-1) * inv / (norm(velocity)[..., None] + v0)
    cos_u = (r * a_u[..., None, :]).sum(-1) * inv / (norm(a_u)[..., None] + v0)
    progress = norm(objects - start[..., None, :]) - d
    cross = r[..., 0] * velocity[..., None, 1] - r[..., 1] * velocity[..., None, 0]
    ray = abs(cross) / (norm(velocity)[..., None] + v0)
    stack: Callable[..., Any] = torch.stack if torch_in else np.stack
    per_obj = stack([r[..., 0], r[..., 1], d, cos_v, cos_u, progress, ray], -1)
    rel_obj = per_obj.reshape(*objects.shape[:-2], PER_OBJECT * N_OBJECTS)
    present = obstacles[..., 0:1]
    obs = cat(
        [
            present,
            obstacles[..., 1:2] * present,
            (obstacles[..., 2:4] - p) * present,
            obstacles[..., 4:6] * present,
        ],
        -1,
    )
    obs = obs.reshape(*obs.shape[:-2], MAX_OBSTACLES * OBSTACLE_FEATURES)
    holding = (held >= 0)[..., None]
    holding = holding.to(position.dtype) if torch_in else holding.astype(position.dtype)
    return cat([position, velocity, a_u, rel_obj, place - position, holding, obs], -1)


class IntentNet(nn.Module):
    """LSTM + transposed-convolution heatmap decoder (see the module docstring).

    Args:
        cfg: Architecture.
    """

    # Buffers (register_buffer in __init__), declared for type checkers.
    in_mean: torch.Tensor
    in_std: torch.Tensor
    centres: torch.Tensor
    object_mean: torch.Tensor
    object_std: torch.Tensor

    def __init__(self, cfg: IntentNetConfig | None = None) -> None:
        super().__init__()
        self.cfg = cfg = cfg or IntentNetConfig()
        self.name = KIND
        self.window = 5
        if cfg.grid % 4:
            raise ValueError(f"grid: expected a multiple of 4 (two stride-2 ConvT), got {cfg.grid}")
        c0, c1 = cfg.channels
        self.base = cfg.grid // 4
        self.lstm = nn.LSTM(N_FEATURES, cfg.hidden, batch_first=True)
        self.fc = nn.Linear(cfg.hidden, c0 * self.base * self.base)
        self.deconv1 = nn.ConvTranspose2d(c0, c1, 4, stride=2, padding=1)
        self.deconv2 = nn.ConvTranspose2d(c1, 1, 4, stride=2, padding=1)
        if cfg.mixture and not cfg.scene_skip:
            raise ValueError("mixture: the mixture decoder needs scene_skip=True")
        n_beta = N_CANDIDATES + int(cfg.mixture)  # the mixture's free-form weight last
        self.beta = nn.Linear(cfg.hidden, n_beta) if cfg.scene_skip else None
        self.object_lstm: nn.LSTM | None = None
        self.object_out: nn.Linear | None = None
        if not cfg.global_scene and not cfg.object_hidden:
            raise ValueError("global_scene=False needs the object path (object_hidden > 0)")
        if cfg.object_hidden:
            if not cfg.scene_skip:
                raise ValueError("object_hidden: the object-wise LSTM needs scene_skip=True")
            self.object_lstm = nn.LSTM(OBJECT_FEATURES, cfg.object_hidden, batch_first=True)
            self.object_out = nn.Linear(cfg.object_hidden, 1)
            self.register_buffer("object_mean", torch.zeros(OBJECT_FEATURES))
            self.register_buffer("object_std", torch.ones(OBJECT_FEATURES))
        self.register_buffer("in_mean", torch.zeros(N_FEATURES))
        self.register_buffer("in_std", torch.ones(N_FEATURES))
        self.register_buffer("centres", torch.tensor(cell_centres(cfg.grid, cfg.workspace)))

    def set_normalisation(self, features: torch.Tensor) -> None:
        """Input mean and SD from training features (M, N_FEATURES).

        Features constant in training (SD < :data:`CONSTANT_STD`) get an SD of 1e9: they are
        normalised to 0 whatever their value later; so do the :data:`SCENE_COLUMNS` without
        ``global_scene``.
        """
        std = features.std(0)
        self.in_mean.copy_(features.mean(0))
        self.in_std.copy_(
            torch.where(std < CONSTANT_STD, torch.full_like(std, 1e9), std.clamp_min(1e-3))
        )
        if not self.cfg.global_scene:
            self.in_std[list(SCENE_COLUMNS)] = 1e9
        if self.object_lstm is not None:
            pooled = object_inputs(features).reshape(-1, OBJECT_FEATURES)
            self.object_mean.copy_(pooled.mean(0))
            self.object_std.copy_(pooled.std(0).clamp_min(1e-3))

    def encode(
        self, features: torch.Tensor, state: STATE | None = None
    ) -> tuple[torch.Tensor, STATE]:
        """LSTMs over (B, T, N_FEATURES) features -> hidden (B, T, H), final state.

        ``H = hidden`` (+ ``4 object_hidden``: the object LSTM's states, slot-major, appended).

        Raises:
            InvalidCommandError: features not (B, T, N_FEATURES), or with NaN / inf.
        """
        if features.ndim != 3:
            raise InvalidCommandError(
                f"intent features: expected shape (B, T, {N_FEATURES}) (episodes, steps, "
                f"features), got {tuple(features.shape)}"
            )
        check_features(features)
        hidden, (h, c) = self.lstm(
            (features - self.in_mean) / self.in_std, None if state is None else state[:2]
        )
        if self.object_lstm is None:
            return hidden, (h, c)
        b, t = features.shape[:2]
        xo = (object_inputs(features) - self.object_mean) / self.object_std  # (B, T, 4, F_o)
        xo = xo.permute(0, 2, 1, 3).reshape(b * N_OBJECTS, t, OBJECT_FEATURES)
        ho, (h_o, c_o) = self.object_lstm(xo, None if state is None else state[2:])
        ho = ho.reshape(b, N_OBJECTS, t, -1).permute(0, 2, 1, 3).reshape(b, t, -1)
        return torch.cat([hidden, ho], -1), (h, c, h_o, c_o)

    def raster(self, goals: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Separable Gaussian rasters of candidate goals (..., 5, 2) [m] -> (ex, ey) (..., 5, G)."""
        sigma = self.cfg.raster_sigma * self.cfg.workspace[0] / self.cfg.grid
        c = self.centres.to(goals.dtype)
        ex = torch.exp(-0.5 * ((c[0] - goals[..., 0:1]) / sigma) ** 2)
        ey = torch.exp(-0.5 * ((c[1] - goals[..., 1:2]) / sigma) ** 2)
        return ex, ey

    def decode(self, hidden: torch.Tensor, goals: torch.Tensor | None = None) -> torch.Tensor:
        """Heatmap logits (..., G, G) from hidden states (..., hidden) and goals (..., 5, 2) [m]."""
        lead = hidden.shape[:-1]
        hidden, objects = hidden[..., : self.cfg.hidden], hidden[..., self.cfg.hidden :]
        x = torch.relu(self.fc(hidden.reshape(-1, hidden.shape[-1])))
        x = x.view(-1, self.cfg.channels[0], self.base, self.base)
        x = self.deconv2(torch.relu(self.deconv1(x)))
        logits = x.view(*lead, self.cfg.grid, self.cfg.grid)
        if self.beta is not None:
            if goals is None:
                raise InvalidCommandError("goals: the scene_skip decoder needs (..., 5, 2) goals")
            check_goals(goals, tuple(lead))
            ex, ey = self.raster(goals)
            beta = self.beta(hidden)
            if self.object_out is not None:
                per = self.object_out(objects.reshape(*lead, N_OBJECTS, -1))[..., 0]
                beta = beta + torch.nn.functional.pad(per, (0, beta.shape[-1] - N_OBJECTS))
            if self.cfg.mixture:
                return self._mixture(logits, beta, ex, ey)
            logits = logits + torch.einsum("...k,...ki,...kj->...ij", beta, ex, ey)
        return logits

    def _mixture(
        self, free: torch.Tensor, beta: torch.Tensor, ex: torch.Tensor, ey: torch.Tensor
    ) -> torch.Tensor:
        """``log p`` of the mixture decoder (module docstring) (..., G, G)."""
        log_pi = torch.log_softmax(beta, -1)
        lx = torch.log(ex) - torch.logsumexp(torch.log(ex), -1, keepdim=True)
        ly = torch.log(ey) - torch.logsumexp(torch.log(ey), -1, keepdim=True)
        log_k = lx[..., :, None] + ly[..., None, :]  # (..., 5, G, G), unit mass each
        log_free = torch.log_softmax(free.flatten(-2), -1).view_as(free)
        parts = torch.cat(
            [
                log_pi[..., :N_CANDIDATES, None, None] + log_k,
                log_pi[..., -1:, None, None] + log_free[..., None, :, :],
            ],
            -3,
        )
        return torch.logsumexp(parts, -3)

    def forward(
        self,
        features: torch.Tensor,
        goals: torch.Tensor | None = None,
        state: STATE | None = None,
    ) -> tuple[torch.Tensor, STATE]:
        """Logits (B, T, G, G) for features (B, T, N_FEATURES) and goals (B, T, 5, 2) [m].

        Stateful: pass the returned ``state`` back to continue the sequences (T = 1 per step).
        """
        hidden, state = self.encode(features, state)
        return self.decode(hidden, goals), state

    def heatmap(self, *args: Any, **kwargs: Any) -> torch.Tensor:
        """Probabilities ``softmax(logits)`` over the G x G cells, (B, T, G, G)."""
        logits, _ = self.forward(*args, **kwargs)
        g = self.cfg.grid
        return torch.softmax(logits.flatten(-2), -1).unflatten(-1, (g, g))

    def infer(
        self,
        position: torch.Tensor,
        velocity: torch.Tensor,
        a_u: torch.Tensor,
        objects: torch.Tensor,
        place: torch.Tensor,
        held: torch.Tensor,
        obstacles: torch.Tensor,
        sides: torch.Tensor,
        state: STATE | None = None,
        start: torch.Tensor | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor, STATE]:
        """Differentiable (B, T) inference from raw sequences, for a larger torch graph.

        Args:
            position, velocity, a_u: (B, T, 2) [m], [m/s], [m/s].
            objects: (B, T, 4, 2) [m]. place: (B, T, 2) [m]. held: (B, T) (-1: none).
            obstacles: (B, T, 3, 6). sides: (B, T, 4) [m].
            state: LSTM state to continue from (None: new episodes).
            start: (B, 2) episode start [m] (default: ``position[:, 0]``; pass it when
                continuing a sequence).

        Returns:
            ``(scores (B, T, 4), heatmap (B, T, G, G), state)``.

        Raises:
            InvalidCommandError: an input of the wrong shape, NaN / inf in one, or an object
                side that is not > 0 m (its score would read 0).
        """
        if tuple(sides.shape)[-1:] != (N_OBJECTS,):
            raise InvalidCommandError(
                f"sides: expected shape (..., {N_OBJECTS}) [m], got {tuple(sides.shape)}"
            )
        if not bool((torch.isfinite(sides) & (sides > 0)).all()):
            raise InvalidCommandError("sides: expected finite object sides > 0 m")
        s0 = position[:, :1] if start is None else start[:, None]
        x = intent_features(
            position, velocity, a_u, objects, place, held, obstacles, s0.expand_as(position)
        )
        goals = torch.cat([objects, place[..., None, :]], -2)
        logits, state = self.forward(x.to(self.in_mean.dtype), goals.to(self.in_mean.dtype), state)
        g = self.cfg.grid
        heat = torch.softmax(logits.flatten(-2), -1).unflatten(-1, (g, g))
        return read_scores(heat, objects.to(heat.dtype), sides.to(heat.dtype)), heat, state

    # --- checkpoints --------------------------------------------------------------------
    def save(
        self,
        path: str | os.PathLike[str],
        train_config: dict[str, Any],
        data_hash: str,
        name: str = KIND,
    ) -> None:
        """Write this network as an ``intent`` checkpoint (``name`` reported by evaluations)."""
        config = {
            "net": self.cfg.to_dict(),
            "train": train_config,
            "name": name,
            "features": N_FEATURES,
        }
        save_checkpoint(path, KIND, config, self.state_dict(), {}, data_hash)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> IntentNet:
        """Load an ``intent`` checkpoint, refusing one of another grid or workspace.

        Raises:
            sa_arm.errors.CheckpointError: not an intent checkpoint, another package version,
                another grid or workspace, weights that do not fit the architecture, or an
                input normalisation SD <= 0.
        """
        ckpt = load_checkpoint(path, KIND)
        try:
            cfg = IntentNetConfig.from_dict(ckpt.config["net"])
        except (KeyError, TypeError, ValueError, IndexError) as exc:
            raise CheckpointError(f"{path}: malformed intent config ({exc!r})") from None
        check_grid(cfg.grid, cfg.workspace, str(path))
        width = ckpt.config.get("features", N_FEATURES)
        if width != N_FEATURES:
            raise CheckpointError(
                f"{path}: the network reads {width} input features per step, this package "
                f"computes {N_FEATURES}; retrain it"
            )
        try:
            net = cls(cfg)
            net.load_state_dict(ckpt.state_dict)
        except (RuntimeError, KeyError, TypeError, ValueError) as exc:
            raise CheckpointError(
                f"{path}: weights do not fit the stored architecture ({exc})"
            ) from None
        check_sds(path, ckpt.state_dict, ("in_std", "object_std"), "every step divides by it: NaN")
        train = ckpt.config.get("train", {})
        window = train.get("window", 5) if isinstance(train, dict) else None
        if isinstance(window, bool) or not isinstance(window, int) or window < 1:
            raise CheckpointError(
                f"{path}: malformed intent checkpoint (train window {window!r}, expected a "
                "positive integer number of steps)"
            )
        net.name = str(ckpt.config.get("name", KIND))
        net.window = window
        net.eval()
        return net


__all__ = [
    "KIND",
    "N_FEATURES",
    "OBJECT_FEATURES",
    "IntentNet",
    "IntentNetConfig",
    "axis_masks",
    "cell_centres",
    "check_features",
    "check_goals",
    "check_grid",
    "goal_and_confidence",
    "intent_features",
    "object_inputs",
    "predict_goal",
    "read_scores",
    "window_sums",
]
