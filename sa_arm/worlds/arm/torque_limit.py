"""The actuators' effort as a limit of the IK step: no command the motors cannot follow.

mink's limits bound each joint's position and velocity, not its acceleration, so the QP's
solution can change from one tick to the next by as much as the tasks ask. When a joint reaches
its velocity limit the QP moves the rest of the motion to the other joints within one tick:
measured on the arm (``learned`` with the noisily optimal operator, episode 26), ``right_s0``
went from 0.37 to 0.03 rad/s in two 2 ms ticks (about 170 rad/s^2). The inverse-dynamics
feed-forward for that is past the 50 N m the URDF allows, the actuator clips it, the joint lags,
and the coupled joints overshoot their commands: ``right_e0`` ran to 1.63 rad/s against 1.455
commanded and 1.5 allowed.

This limit asks the step to be one the actuators can produce. The feed-forward of
:meth:`~sa_arm.worlds.arm.world.ArmWorld.tick` for the step ``dq`` of one tick ``dt`` is

    tau = M (dq / dt - v_prev) / dt + b,

``M`` the arm's joint-space inertia (with armature), ``v_prev`` the last commanded velocity and
``b`` the bias forces less the passive ones (Coriolis and damping; gravity is compensated), so
``|tau| <= f tau_max`` is linear in ``dq``. Multiplied by ``dt^2`` (rows of the same scale as the
other limits'):

    M dq <= dt^2 (f tau_max - b) + dt M v_prev,
    -M dq <= dt^2 (f tau_max + b) - dt M v_prev.

``f`` is :data:`~sa_arm.worlds.arm.constants.IK_EFFORT_FRACTION`: the rest of the effort is left
to the PD's corrections. The world gives ``M`` and ``b`` each tick (:meth:`set_dynamics`);
without them the rows are inactive (``h`` at DAQP's infinity), e.g. for a bare controller. The
controller solves the QP with these rows only when the step without them is not
:meth:`admits`-ible (:meth:`~sa_arm.worlds.arm.controller.TaskSpaceController._solve`).
"""

from __future__ import annotations

import mink
import numpy as np
from mink.limits.limit import Constraint

from sa_arm.worlds.arm.qp import LOWER_UNBOUNDED

UNBOUNDED = -LOWER_UNBOUNDED
"""Right-hand side of an inactive row: DAQP's infinity, the bound :mod:`~sa_arm.worlds.arm.qp`
passes as the rows' lower side."""


class TorqueLimit(mink.Limit):
    """``|M (dq / dt - v_prev) / dt + b| <= fraction * effort`` on the arm's dofs (module doc).

    Args:
        effort: Actuator effort limits tau_max (nv,) [N m] (the URDF's).
        fraction: Fraction ``f`` of them the feed-forward may use [-].
    """

    def __init__(self, effort: np.ndarray, fraction: float) -> None:
        self.bound = fraction * np.asarray(effort, dtype=float)
        self._loose = (self.bound * (1.0 + 1e-9)).tolist()
        n = len(self.bound)
        self._G = np.zeros((2 * n, n))
        self._h = np.full(2 * n, UNBOUNDED)
        self._mass: np.ndarray | None = None
        self._bias = np.zeros(n)
        self._velocity = np.zeros(n)

    @property
    def has_dynamics(self) -> bool:
        """Whether :meth:`set_dynamics` has given the rows something to bound."""
        return self._mass is not None

    def set_dynamics(self, mass: np.ndarray, bias: np.ndarray, velocity: np.ndarray) -> None:
        """The arm's inertia ``M`` (nv, nv) [kg m^2], bias less passive forces ``b`` (nv,)
        [N m] and the last commanded velocity ``v_prev`` (nv,) [rad/s] for the next step."""
        self._mass = mass
        self._bias = bias
        self._velocity = velocity

    def admits(self, v: np.ndarray, dt: float) -> bool:
        """Whether the commanded velocity ``v`` (nv,) [rad/s] of a step of ``dt`` [s] needs at
        most the bound: ``|M (v - v_prev) / dt + b| <= f tau_max`` (to 1e-9 relative)."""
        if self._mass is None:
            return True
        inv = 1.0 / dt
        change = np.dot(self._mass, v - self._velocity).tolist()  # M (v - v_prev) [N m s]
        # Python floats for the 7 comparisons: a third of the cost of the numpy reductions
        for m_dv, b, bound in zip(change, self._bias.tolist(), self._loose, strict=True):
            if abs(m_dv * inv + b) > bound:
                return False
        return True

    def compute_qp_inequalities(self, configuration: mink.Configuration, dt: float) -> Constraint:
        n = len(self.bound)
        G, h = self._G, self._h
        if self._mass is None:
            G[:] = 0.0
            h[:] = UNBOUNDED
            return Constraint(G=G, h=h)
        M = self._mass
        G[:n] = M
        G[n:] = -M
        carry = dt * (M @ self._velocity)
        h[:n] = dt * dt * (self.bound - self._bias) + carry
        h[n:] = dt * dt * (self.bound + self._bias) - carry
        return Constraint(G=G, h=h)
