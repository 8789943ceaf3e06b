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
"""

from __future__ import annotations

from collections.abc import Sequence
from ctypes import c_int

import daqp
import mink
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
