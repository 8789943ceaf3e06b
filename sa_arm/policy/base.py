"""The assistance interface: how a shared-control mode turns ``a_u`` into ``a_s``.

An assistance policy sees what the world shows in the plane (an observation with the
attributes of :class:`PlanarObservation`, batched over episodes) and the operator's command
``a_u``. It returns the shared command ``a_s`` and what it used to get there. It never sees the
hidden target, except the oracle ``autonomy`` mode, which is given it explicitly at reset.
Policies never import a world: they read observations by attribute.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np


class PlanarObservation(Protocol):
    """The fields of :class:`sa_arm.worlds.base.PlanarView` a policy may read (batched)."""

    # Read-only members (properties), so frozen dataclasses such as PlanarView conform.
    @property
    def time(self) -> np.ndarray: ...

    @property
    def position(self) -> np.ndarray: ...

    @property
    def velocity(self) -> np.ndarray: ...

    @property
    def phase(self) -> np.ndarray: ...

    @property
    def held(self) -> np.ndarray: ...

    @property
    def objects(self) -> np.ndarray: ...

    @property
    def object_sides(self) -> np.ndarray: ...

    @property
    def place(self) -> np.ndarray: ...

    @property
    def place_radius(self) -> np.ndarray: ...

    @property
    def obstacles(self) -> np.ndarray: ...


@dataclass
class AssistOutput:
    """One batched assistance step.

    Attributes:
        a_s: Shared command (N, 2) [m/s].
        alpha: Arbitration value (N,) in [0, 1] (0: the person's command unchanged).
        a_r: Robot command (N, 2) [m/s]; NaN where the mode has none.
        scores: Per-object intent scores (N, 4), or None when no intent model ran.
        fallback: Rows that fell back to direct control (N,) [bool], e.g. a network gave NaN.
        grasp: Grasp presses the mode adds (N,) [bool] (only fully autonomous modes), or None.
        g_star: Predicted goal object (N,) the mode assisted toward, or None when no intent
            model ran (the rollout scores it against the hidden target in reach steps).
        override: Rows where the person took authority back from a stalled assistance (N,)
            [bool] (modes ``NAME+override``, :mod:`sa_arm.policy.override`), or None.
        rescue: Rows whose a_r came from the motion policy's deadlock rescue (N,) [bool]
            (:mod:`sa_arm.policy.motion_rescue`), or None for modes without pi_r.
        heatmap: The intent model's heatmap (N, G, G) (probabilities, ``ij`` indexing) when
            the mode was asked for it (``return_heatmap``, e.g. by the live viewer), else None.
    """

    a_s: np.ndarray
    alpha: np.ndarray
    a_r: np.ndarray
    scores: np.ndarray | None
    fallback: np.ndarray
    grasp: np.ndarray | None = None
    g_star: np.ndarray | None = None
    override: np.ndarray | None = None
    rescue: np.ndarray | None = None
    heatmap: np.ndarray | None = None


class Assistance(Protocol):
    """A shared-control mode over N episodes."""

    def reset(self, obs: PlanarObservation, targets: np.ndarray | None = None) -> None:
        """Start N episodes. ``targets`` (hidden target per row) only for oracle modes."""
        ...

    def step(self, obs: PlanarObservation, a_u: np.ndarray) -> AssistOutput:
        """Blend the operator's command ``a_u`` (N, 2) [m/s] for the current observation."""
        ...


class Direct:
    """Direct control: ``a_s = a_u``, ``alpha = 0`` (no assistance)."""

    def reset(self, obs: PlanarObservation, targets: np.ndarray | None = None) -> None:
        self.n = len(obs.position)

    def step(self, obs: PlanarObservation, a_u: np.ndarray) -> AssistOutput:
        n = len(a_u)
        return AssistOutput(
            a_s=np.array(a_u, dtype=float),
            alpha=np.zeros(n),
            a_r=np.full((n, 2), np.nan),
            scores=None,
            fallback=np.zeros(n, dtype=bool),
        )
