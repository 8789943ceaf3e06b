"""One differential-IK step: mink's quadratic program, solved by DAQP without the qpsolvers layer.

:func:`mink.solve_ik` builds the QP with :func:`mink.build_ik` (tasks -> ``H, c``; limits ->
``G dq <= h``) and hands it to DAQP through ``qpsolvers.solve_problem``, which unpacks the
problem, allocates the bounds and wraps the answer in a ``Solution``. At the control rate that
wrapping is ~20 % of the IK step here (measured 300 -> 230 us per step in an interleaved A/B on
the shared 2-core machine). :func:`solve_ik_step` builds the same problem with
:func:`mink.build_ik` and calls ``daqp.solve`` with the arguments qpsolvers passes for a problem
with inequalities only (``blower = -1e30``, every row an inequality), so the result is the same
``v`` (``tests/test_arm_qp.py`` compares it with :func:`mink.solve_ik`). It skips
:meth:`mink.Configuration.check_limits`, which only logs a warning when ``safety_break`` is off;
the controller clips and counts limit violations itself.

:class:`IkProblem` goes further for the controller's fixed tasks and limits: it assembles the
same QP into arrays allocated once and computes the configuration-independent blocks once
(IK step 353 -> 166 us in an interleaved A/B here; arm episodes bit-identical).
"""

from __future__ import annotations

from collections.abc import Sequence
from ctypes import c_int
from typing import cast

import daqp
import mink
import mujoco
import numpy as np

LOWER_UNBOUNDED = -1e30
"""DAQP's lower bound of a one-sided inequality (the value qpsolvers' DAQP interface passes)."""


def solve_ik_step(
    configuration: mink.Configuration,
    tasks: Sequence[mink.tasks.BaseTask],
    dt: float,
    damping: float,
    limits: Sequence[mink.Limit],
) -> np.ndarray:
    """Tangent velocity ``v`` (nv,) [rad/s] of mink's IK problem for one step of ``dt`` [s].

    Args:
        configuration: Robot configuration (mink).
        tasks: mink tasks, as for :func:`mink.solve_ik`.
        dt: Step [s].
        damping: Levenberg-Marquardt damping on every dof [-].
        limits: mink limits; an empty list means none.

    Raises:
        mink.NoSolutionFound: DAQP reports the problem infeasible or did not converge.
    """
    problem = mink.build_ik(configuration, tasks, dt, damping, list(limits))
    G = np.zeros((0, problem.q.size)) if problem.G is None else np.asarray(problem.G)
    h = np.zeros(0) if problem.h is None else np.asarray(problem.h)
    m = G.shape[0]
    x, _obj, exitflag, _info = daqp.solve(
        problem.P, problem.q, G, h, np.full(m, LOWER_UNBOUNDED), np.zeros(m, dtype=c_int)
    )
    if exitflag <= 0:
        raise mink.NoSolutionFound("daqp")
    v: np.ndarray = x / dt
    return v


def _joint_bounds(
    limit: mink.ConfigurationLimit,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Limited dof indices, their lower and upper positions [rad or m] and the limit's gain."""
    idx = limit.indices
    return idx, limit.lower[idx], limit.upper[idx], float(limit.gain)


class IkProblem:
    """mink's IK problem for a fixed set of tasks and limits, assembled into reused arrays.

    :func:`mink.build_ik` allocates and stacks every block each call (~55 % of a control tick
    here). This class performs the same arithmetic on arrays allocated once: the weighted
    residual ``W, e`` of each task (mink's low-rank path), ``H = W^T W + (damping + sum mu) I``,
    ``c = -(e W)``, and the limits' rows in list order. On a model whose joints are all hinges
    or slides (``nq == nv``, so ``q1 (-) q0 = q1 - q0`` exactly, as ``mj_differentiatePos``
    computes it), the blocks that do not depend on the configuration are computed once:

    - :class:`mink.PostureTask`: Jacobian ``I``, error ``q - q*``;
    - :class:`mink.ConfigurationLimit` (no ball joints): rows ``+-P``, bounds
      ``gain (q_max - q)`` and ``gain (q - q_min)``;
    - :class:`mink.VelocityLimit`: rows ``+-P``, bounds ``v_max dt``.

    Every other task or limit goes through its own mink method each call. The problem is the
    one :func:`mink.build_ik` builds, element for element (``tests/test_arm_qp.py``).

    Args:
        configuration: Robot configuration (mink); its model is the one the tasks act on.
        tasks: mink tasks with a weighted residual (``compute_qp_residual`` not ``None``).
        limits: mink limits, each returning rows every call (none inactive).
        dt: Step [s].
        damping: Levenberg-Marquardt damping on every dof [-].
    """

    def __init__(
        self,
        configuration: mink.Configuration,
        tasks: Sequence[mink.tasks.BaseTask],
        limits: Sequence[mink.Limit],
        dt: float,
        damping: float,
    ) -> None:
        model = configuration.model
        self.configuration = configuration
        self.tasks = list(tasks)
        self.limits = list(limits)
        self.dt = float(dt)
        self.damping = float(damping)
        nv = model.nv
        self._nv = nv
        simple = model.nq == nv and all(
            int(model.jnt_type[j])
            in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
            for j in range(model.njnt)
        )
        self._eye = np.eye(nv)
        # Residual rows of each task (its error dimension, from one evaluation).
        self._task_rows: list[slice] = []
        self._fast_posture: list[bool] = []
        start = 0
        for task in self.tasks:
            if not isinstance(task, mink.Task):
                raise TypeError(f"{type(task).__name__} is not a mink.Task with a cost vector")
            k = int(np.asarray(task.cost).shape[0])  # mink: one cost per error coordinate
            self._task_rows.append(slice(start, start + k))
            self._fast_posture.append(simple and type(task) is mink.PostureTask)
            start += k
        self._W = np.zeros((start, nv))
        self._e = np.zeros(start)
        # Inequality rows of each limit, in list order; constant rows filled in once.
        self._limit_rows: list[slice] = []
        self._limit_kind: list[str] = []
        blocks = []
        start = 0
        for limit in self.limits:
            con = limit.compute_qp_inequalities(configuration, self.dt)
            if con.inactive:
                raise ValueError(f"{type(limit).__name__} is inactive: it adds no rows")
            assert con.G is not None and con.h is not None
            m = con.G.shape[0]
            kind = "generic"
            if simple and type(limit) is mink.ConfigurationLimit and not len(limit._ball_qposadr):
                kind = "configuration"
            elif type(limit) is mink.VelocityLimit:
                kind = "velocity"
            blocks.append(con)
            self._limit_rows.append(slice(start, start + m))
            self._limit_kind.append(kind)
            start += m
        self._G = np.zeros((start, nv))
        self._h = np.zeros(start)
        for rows, con in zip(self._limit_rows, blocks):
            self._G[rows] = con.G
            self._h[rows] = con.h
        self._lower = np.full(start, LOWER_UNBOUNDED)
        self._sense = np.zeros(start, dtype=c_int)
        self._config_bounds = [
            _joint_bounds(cast(mink.ConfigurationLimit, limit)) if kind == "configuration" else None
            for limit, kind in zip(self.limits, self._limit_kind)
        ]

    def objective(self) -> tuple[np.ndarray, np.ndarray]:
        """``H`` (nv, nv) and ``c`` (nv,) of the QP at the current configuration."""
        cfg = self.configuration
        W, e = self._W, self._e
        mu_total = 0.0
        for task, rows, fast in zip(self.tasks, self._task_rows, self._fast_posture):
            if fast:
                posture = cast(mink.PostureTask, task)
                if posture.target_q is None:
                    raise mink.TargetNotSet(type(task).__name__)
                error = cfg.q - posture.target_q
                W[rows] = posture.cost[:, None] * self._eye
                we = posture.cost * (-posture.gain * error)
                mu = posture.lm_damping * float(we @ we)
            else:
                residual = task.compute_qp_residual(cfg)
                if residual is None:
                    raise TypeError(f"{type(task).__name__} has no weighted residual")
                wj, we, mu = residual
                W[rows] = wj
            e[rows] = we
            mu_total += mu
        H = W.T @ W
        c = -(e @ W)
        H.flat[:: self._nv + 1] += self.damping + mu_total
        return H, c

    def inequalities(self) -> tuple[np.ndarray, np.ndarray]:
        """``G`` and ``h`` of ``G dq <= h`` at the current configuration (views of reused
        arrays: copy them to keep them)."""
        cfg = self.configuration
        q = cfg.q
        for limit, rows, kind, bounds in zip(
            self.limits, self._limit_rows, self._limit_kind, self._config_bounds
        ):
            if kind == "velocity":
                continue
            if bounds is not None:
                idx, lower, upper, gain = bounds
                qi = q[idx]
                n = idx.size
                self._h[rows.start : rows.start + n] = gain * (upper - qi)
                self._h[rows.start + n : rows.stop] = gain * (qi - lower)
                continue
            con = limit.compute_qp_inequalities(cfg, self.dt)
            assert con.G is not None and con.h is not None
            self._G[rows] = con.G
            self._h[rows] = con.h
        return self._G, self._h

    def solve(self) -> np.ndarray:
        """Tangent velocity ``v`` (nv,) [rad/s] of one step of ``dt``, by DAQP.

        Raises:
            mink.NoSolutionFound: DAQP reports the problem infeasible or did not converge.
        """
        H, c = self.objective()
        G, h = self.inequalities()
        x, _obj, exitflag, _info = daqp.solve(H, c, G, h, self._lower, self._sense)
        if exitflag <= 0:
            raise mink.NoSolutionFound("daqp")
        v: np.ndarray = x / self.dt
        return v
