"""A collision-avoidance limit whose bound is a displacement, with recovery from penetration.

mink's :class:`mink.CollisionAvoidanceLimit` bounds the approach of each geom pair by
``gain (d - d_min) / dt`` on the QP variable, which is the *displacement* ``dq`` of one step
(mink's other limits bound ``dq``, e.g. ``VelocityLimit``: ``|dq| <= v_max dt``). At a 2 ms tick
that bound is 500 times looser than intended, and below ``d_min`` it is 0, so second-order
drift (sliding along a curved obstacle) accumulates into penetration. This subclass keeps mink's
pair selection, broad phase and contact-normal Jacobian, and bounds the approach by

    n^T (J_2 - J_1) dq >= -(dt / tau) (d - d_min),     clipped below at -v_recover dt,

a first-order approach to the margin with time constant ``tau`` [s] that pushes back out, at up
to ``v_recover`` [m/s], once inside it.
"""

from __future__ import annotations

from collections.abc import Sequence

import mink
import mujoco
import numpy as np
from mink.limits.collision_avoidance_limit import compute_contact_normal_jacobian
from mink.limits.limit import Constraint

RECOVERY_SPEED = 0.02
"""Largest speed [m/s] at which a pair inside its margin is pushed apart."""


class DisplacementCollisionLimit(mink.CollisionAvoidanceLimit):
    """Collision avoidance with a displacement bound (see module docstring).

    Args:
        model: MuJoCo model.
        geom_pairs: Pairs of geom groups, as for :class:`mink.CollisionAvoidanceLimit`.
        time_constant: Time constant ``tau`` of the approach to the margin [s].
        minimum_distance_from_collisions: Margin ``d_min`` [m].
        collision_detection_distance: Distance below which a pair is constrained [m].
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        geom_pairs: Sequence[tuple[Sequence[int | str], Sequence[int | str]]],
        time_constant: float,
        minimum_distance_from_collisions: float,
        collision_detection_distance: float,
    ) -> None:
        super().__init__(
            model,
            geom_pairs,
            minimum_distance_from_collisions=minimum_distance_from_collisions,
            collision_detection_distance=collision_detection_distance,
            # MuJoCo's own early-out in mj_geomDistance beats mink's numpy broad phase for the
            # ~20 pairs of this model (measured 10.7 vs 16.4 us per evaluation).
            broadphase=False,
        )
        self.time_constant = float(time_constant)

    def compute_qp_inequalities(self, configuration: mink.Configuration, dt: float) -> Constraint:
        model, data = self.model, configuration.data
        n = self.max_num_contacts
        h = np.full(n, np.inf)
        G = np.zeros((n, model.nv))
        rate = min(1.0, dt / self.time_constant)
        floor = -RECOVERY_SPEED * dt
        indices: np.ndarray | range
        if self.broadphase and n >= self.broadphase_min_pairs:
            indices = self._broadphase_survivors(data)
        else:
            indices = range(n)
        for idx in indices:
            g1, g2 = self.geom_id_pairs[idx]
            dist = mujoco.mj_geomDistance(
                model, data, g1, g2, self.collision_detection_distance, self._fromto
            )
            if dist >= self.collision_detection_distance:
                continue
            row = compute_contact_normal_jacobian(
                model, data, g1, g2, self._fromto, self._normal, self._jac1, self._jac2
            )
            # ``row dq`` is the change of the separation along the from->to direction, which
            # points from geom 1 to geom 2 when apart and reverses when they overlap.
            sep = row if dist >= 0 else -row
            G[idx] = -sep
            h[idx] = max(rate * (dist - self.minimum_distance_from_collisions), floor)
        return Constraint(G=G, h=h)
