"""Levenberg-Marquardt trajectory optimizer: the expert the motion network imitates.

The paper trains its motion generation network on trajectories of a Gauss-Newton trajectory
optimizer (Sec. "Motion generation", after Mainprice et al. 2016). This module solves the
sum-of-squares problem of :mod:`sa_arm.expert.problem` by Gauss-Newton steps damped
Levenberg-Marquardt style, each solving the banded normal equations with
:func:`scipy.linalg.solveh_banded` (O(T) per iteration).

Initialisation is the exact solution of the quadratic part (smoothness + goal tracking; one banded
solve). If that ends infeasible (a clearance local minimum through an obstacle), the solver
restarts from the shortest free polyline around the obstacles (:mod:`sa_arm.expert.detour`),
re-timed to the world's limits, and keeps the best feasible solution.

Only if both of those fail (about 0.3 % of the expert-dataset problems), the *fallback* runs, so a
problem solved by them gets the very same trajectory as without it. Its initialisation brakes the
start velocity to rest along its own direction and then follows the shortest free polyline from
that stopping point (the detour above ignores the start velocity's direction, and the large first
steps it causes can carry the path through a thin obstacle). Its LM iterations are capped in step
length (:attr:`SolverConfig.fallback_max_step`, so no step tunnels through an obstacle) and get a
larger budget. If that stationary point still breaks a hard limit by a little (typically the
workspace edge: in a gap between an obstacle and the edge narrower than the preferred clearance,
the soft preferred-clearance term outweighs the soft workspace hinge), the weights of the violated
limits are raised by :attr:`SolverConfig.escalation_factor` and LM continues from there (a penalty
continuation), up to :attr:`SolverConfig.escalation_rounds` times. Such a result is a stationary
point of the problem with the raised weights; its status says so, and its reported cost is that
of the original problem.

The returned trajectory is always checked against the hard limits; anything infeasible or
unconverged says so in :attr:`TrajectoryResult.converged` and :attr:`TrajectoryResult.status`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import TypedDict

import numpy as np
from numpy.typing import ArrayLike
from scipy.linalg import LinAlgError, solveh_banded

from sa_arm.constants import DT, WORKSPACE_SIZE
from sa_arm.errors import InvalidCommandError, SaArmError, SceneError, check_finite_vector
from sa_arm.expert.detour import shortest_free_path
from sa_arm.expert.problem import (
    BANDWIDTH,
    RESPONSE_GAIN,
    ProblemConfig,
    Residuals,
    accelerations,
    commands,
)
from sa_arm.geometry import OBSTACLE_FEATURES, scene_sdf

FEASIBILITY_TOL = 1e-6
"""Tolerance of the hard-limit checks [m], [m/s], [m/s^2]."""
DETOUR_EXTRA_CLEARANCE = 0.003
"""Clearance of the detour polylines beyond the hinge's target ``margin + margin_slack`` [m]."""
RETIME_ACCEL_FRACTION = 0.8
"""Fraction of the acceleration target the re-timed initialisations change speed by [-]."""


class InfeasibleProblemError(SaArmError, ValueError):
    """A trajectory problem that cannot have a feasible solution (a goal inside an obstacle)."""


@dataclass(frozen=True)
class SolverConfig:
    """Levenberg-Marquardt settings.

    Attributes:
        problem: Weights and limits of the problem.
        max_iterations: Iterations per initialisation [-].
        ftol: Stop when the relative cost decrease of an accepted step is below this [-].
        xtol: Stop when the largest position update is below this [m].
        damping: Initial Marquardt damping, relative to the diagonal of J^T J [-].
        line_search_steps: Damping increases tried per LM iteration before it gives up [-]
            (each try multiplies the damping by 4 and solves again; no step is halved).
        detours: When the straight initialisation fails, restart from the shortest free
            polyline around the obstacles, re-timed (:mod:`sa_arm.expert.detour`).
        fallback: When the direct and the detour attempts both fail, try the brake-then-detour
            initialisation with capped steps and limit-weight escalation (module docstring);
            only with ``detours``.
        fallback_iterations: Iterations of each fallback LM run [-].
        fallback_line_search_steps: Damping increases tried per fallback LM iteration [-] (the
            damping grows 4-fold per try; 40 tries span 24 decades, enough to find a decrease
            from any non-stationary point, where 20 can stall a capped step near a hinge).
        fallback_max_step: Largest position change of one fallback LM step, any coordinate [m];
            well below the thinnest obstacle's half-width plus the margin (2.2 cm), so that a
            step cannot jump across an obstacle.
        escalation_factor: Factor on the weight of each violated hard limit per escalation
            round [-].
        escalation_rounds: Escalation rounds at most [-].
    """

    problem: ProblemConfig = field(default_factory=ProblemConfig)
    max_iterations: int = 100
    ftol: float = 1e-7
    xtol: float = 1e-7
    damping: float = 1e-3
    line_search_steps: int = 20
    detours: bool = True
    fallback: bool = True
    fallback_iterations: int = 300
    fallback_line_search_steps: int = 40
    fallback_max_step: float = 0.005
    escalation_factor: float = 10.0
    escalation_rounds: int = 3

    def check(self) -> SolverConfig:
        """Refuse settings the optimizer cannot run with; returns ``self``.

        Raises:
            ValueError: naming the flag (``--solver.NAME`` / ``--solver.problem.NAME``), the
                bound and the value.
        """
        p = self.problem
        positive = {
            "problem.max-speed": p.max_speed,
            "problem.max-accel": p.max_accel,
            "ftol": self.ftol,
            "xtol": self.xtol,
            "damping": self.damping,
            "fallback-max-step": self.fallback_max_step,
            "escalation-factor": self.escalation_factor,
        }
        if p.horizon < 2:  # x_1 .. x_{T-1} are the unknowns: none below 2
            raise ValueError(
                f"--solver.problem.horizon: expected at least 2 steps (the positions x_1 .. "
                f"x_(T-1) are the unknowns), got {p.horizon}"
            )
        at_least_one = {
            "max-iterations": self.max_iterations,
            "line-search-steps": self.line_search_steps,
            "fallback-iterations": self.fallback_iterations,
            "fallback-line-search-steps": self.fallback_line_search_steps,
        }
        non_negative = {
            "escalation-rounds": self.escalation_rounds,
            **{f"problem.{k.replace('_', '-')}": getattr(p, k) for k in _WEIGHTS_AND_MARGINS},
        }
        for name, v in positive.items():
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"--solver.{name}: expected a finite value > 0, got {v}")
        for name, v in at_least_one.items():
            if v < 1:
                raise ValueError(f"--solver.{name}: expected at least 1, got {v}")
        for name, v in non_negative.items():
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"--solver.{name}: expected a finite value >= 0, got {v}")
        if not 0 < p.limit_slack <= 1:
            slack = p.limit_slack
            raise ValueError(f"--solver.problem.limit-slack: expected in (0, 1], got {slack}")
        return self


_WEIGHTS_AND_MARGINS = (
    "w_acc",
    "w_goal",
    "w_limit",
    "w_accel_limit",
    "w_clear",
    "w_prefer",
    "prefer",
    "margin",
    "margin_slack",
)
"""Problem fields that must be finite and non-negative."""


@dataclass(frozen=True)
class Violation:
    """Largest excess over each hard limit (0 when satisfied).

    Attributes:
        speed: Over the speed limit, commands and velocities [m/s].
        accel: Over the acceleration limit [m/s^2].
        clearance: Short of the obstacle margin [m].
        workspace: Outside the workspace [m].
    """

    speed: float
    accel: float
    clearance: float
    workspace: float

    @property
    def feasible(self) -> bool:
        return max(self.speed, self.accel, self.clearance, self.workspace) <= FEASIBILITY_TOL


@dataclass(frozen=True)
class TrajectoryResult:
    """One optimized trajectory, ``t = 0..T`` at the decision period DT.

    Attributes:
        positions: Positions ``x_t`` (T+1, 2) [m]; ``x_0`` the start, ``x_T`` the goal.
        velocities: Velocities ``v_t`` (T+1, 2) [m/s]; ``v_0`` the start velocity.
        commands: Commands ``u_t`` (T+1, 2) [m/s] that drive the planar world from
            ``(x_t, v_t)`` to ``(x_{t+1}, v_{t+1})`` (the motion network's labels).
        cost: Final value of half the squared residual sum, with the weights of ``cfg`` also
            after a fallback escalation [-].
        violation: Hard-limit excess of the returned trajectory.
        converged: The solver stopped on its tolerances *and* the trajectory is feasible.
        iterations: LM iterations in total over all initialisations [-].
        status: Why the solver stopped, in words; names the fallback (and any raised weights)
            when it ran.
    """

    positions: np.ndarray
    velocities: np.ndarray
    commands: np.ndarray
    cost: float
    violation: Violation
    converged: bool
    iterations: int
    status: str


def _check_inputs(
    start: object, start_velocity: object, goal: object, obstacles: ArrayLike, margin: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    p0 = check_finite_vector(start, "start", (2,))
    v0 = check_finite_vector(start_velocity, "start_velocity", (2,))
    g = check_finite_vector(goal, "goal", (2,))
    try:
        obs = np.asarray(obstacles, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidCommandError(f"obstacles: not numbers ({exc})") from None
    if not obs.size:
        obs = np.zeros((0, OBSTACLE_FEATURES))
    if obs.ndim != 2 or obs.shape[1] != OBSTACLE_FEATURES:
        raise InvalidCommandError(
            f"obstacles: expected shape (K, {OBSTACLE_FEATURES}) (one row [present, is_box, cx, "
            f"cy, sx, sy] per obstacle), got {obs.shape}"
        )
    if not np.all(np.isfinite(obs)):
        raise InvalidCommandError("obstacles: contains NaN or inf")
    hi = np.asarray(WORKSPACE_SIZE)
    for name, p in (("start", p0), ("goal", g)):
        if np.any(p < 0) or np.any(p > hi):
            raise SceneError(f"{name}: outside the workspace [0, {hi[0]}] x [0, {hi[1]}] m: {p}")
    obs = obs[obs[:, 0] > 0.5]
    if len(obs):
        d_goal = float(scene_sdf(g, obs))
        if d_goal < margin:
            raise InfeasibleProblemError(
                f"goal {g.tolist()} is {d_goal:.4f} m from an obstacle; it must be at least the "
                f"margin {margin} m away"
            )
    return p0, v0, g, obs


def _violation(P: np.ndarray, obs: np.ndarray, cfg: ProblemConfig) -> Violation:
    u = commands(P)
    v = (P[1:] - P[:-1]) / DT
    a = accelerations(P)
    speed = max(np.max(np.linalg.norm(u, axis=1)), np.max(np.linalg.norm(v[1:], axis=1)))
    x = P[2:-2]
    hi = np.asarray(WORKSPACE_SIZE)
    ws = float(max(np.max(-x), np.max(x - hi), 0.0))
    clear = 0.0
    if len(obs):
        clear = max(0.0, cfg.margin - float(np.min(scene_sdf(x, obs))))
    return Violation(
        speed=max(0.0, float(speed) - cfg.max_speed),
        accel=max(0.0, float(np.max(np.linalg.norm(a, axis=1))) - cfg.max_accel),
        clearance=clear,
        workspace=ws,
    )


def _solve_lm(
    res: Residuals,
    z0: np.ndarray,
    cfg: SolverConfig,
    max_iterations: int | None = None,
    max_step: float = math.inf,
    line_search_steps: int | None = None,
) -> tuple[np.ndarray, float, int, str]:
    """Levenberg-Marquardt from ``z0`` (T-1, 2); returns (z, cost, iterations, status).

    Args:
        max_iterations: Iteration budget (default ``cfg.max_iterations``) [-].
        max_step: Steps whose largest coordinate change exceeds this are shortened to it [m].
        line_search_steps: Damping increases per iteration (default ``cfg.line_search_steps``).
    """
    budget = cfg.max_iterations if max_iterations is None else max_iterations
    tries = cfg.line_search_steps if line_search_steps is None else line_search_steps
    z = z0
    terms = res.cost_terms(res.padded(z))
    f = res.cost(terms)
    lam = None
    for it in range(1, budget + 1):
        ab, g = res.normal_equations(terms)
        if lam is None:
            lam = cfg.damping
        scale = np.maximum(ab[BANDWIDTH], 1e-6 * float(np.max(ab[BANDWIDTH])))
        for _ in range(tries):
            abd = ab.copy()
            abd[BANDWIDTH] += lam * scale
            try:
                step = -solveh_banded(abd, g, check_finite=False)
            except LinAlgError:
                lam *= 10.0
                continue
            if max_step < math.inf:
                longest = float(np.max(np.abs(step)))
                if longest > max_step:
                    step *= max_step / longest
            z_new = z + step.reshape(-1, 2)
            t_new = res.cost_terms(res.padded(z_new))
            f_new = res.cost(t_new)
            if f_new <= f:
                break
            lam *= 4.0
        else:
            return z, f, it, "no cost decrease at any damping"
        dx = float(np.max(np.abs(step)))
        decrease = f - f_new
        z, terms, f = z_new, t_new, f_new
        lam = max(lam / 10.0, 1e-12)
        if decrease <= cfg.ftol * max(f, 1e-12) or dx <= cfg.xtol:
            return z, f, it, "converged"
    return z, f, budget, "iteration limit"


def _quadratic_init(res: Residuals, via: list[tuple[int, np.ndarray]], w_via: float) -> np.ndarray:
    """Exact minimiser of the quadratic terms (+ optional via points), one banded solve."""
    T = res.T
    zero = np.zeros((T - 1, 2))
    terms = res.cost_terms(res.padded(zero))
    for k in ("r_speed", "r_accel", "r_lo", "r_hi", "r_clear", "r_prefer", "un", "an"):
        if k in terms:
            terms[k] = np.zeros_like(terms[k])
    terms["x"] = np.full_like(terms["x"], 0.5 * WORKSPACE_SIZE[0])
    if "d" in terms:
        terms["d"] = np.full_like(terms["d"], np.inf)
    ab, g = res.normal_equations(terms)
    g = g.reshape(-1, 2)
    for t, p in via:
        ab[BANDWIDTH, 2 * (t - 1) : 2 * t] += w_via**2
        g[t - 1] -= w_via**2 * p
    return -solveh_banded(ab, g.reshape(-1), check_finite=False).reshape(-1, 2)


def _retime(res: Residuals, path: np.ndarray, cfg: ProblemConfig) -> np.ndarray:
    """Re-time a geometric path so that it respects the world's limits (a feasible-ish init).

    The path starts at the start state with its speed (not its direction). Returns (T-1, 2) [m].
    """
    speed = float(np.linalg.norm(res.start_velocity))
    return _retime_along(res.start, speed, path, res.goal, res.T - 1, cfg)


def _retime_along(
    start: np.ndarray,
    speed: float,
    path: np.ndarray,
    goal: np.ndarray,
    steps: int,
    cfg: ProblemConfig,
) -> np.ndarray:
    """``steps`` positions along ``start -> path -> goal`` [m] from ``speed`` [m/s].

    Simulates the planar world's first-order response along the path's arc length: the command
    is the largest speed that can still brake to rest at the goal, capped at the speed target;
    the speed change per step is capped by :data:`RETIME_ACCEL_FRACTION` of the acceleration
    target. Returns (steps, 2) [m].
    """
    pts = np.vstack([start, path, goal])
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    length = float(arc[-1])
    k = RESPONSE_GAIN
    v_cap = cfg.speed_target
    dv_cap = RETIME_ACCEL_FRACTION * cfg.accel_target * DT
    brake = 0.5 * cfg.accel_target
    v = min(speed, v_cap)
    s = 0.0
    out = np.empty(steps)
    for t in range(steps):
        cmd = min(v_cap, math.sqrt(2.0 * brake * max(length - s, 0.0)))
        v = v + max(-dv_cap, min(dv_cap, k * (cmd - v)))
        s = min(s + v * DT, length)
        out[t] = s
    return np.stack([np.interp(out, arc, pts[:, 0]), np.interp(out, arc, pts[:, 1])], axis=-1)


def _detour_clearance(cfg: ProblemConfig) -> float:
    """Clearance of the detour polylines from the obstacles [m]."""
    return cfg.margin + cfg.margin_slack + DETOUR_EXTRA_CLEARANCE


def _detour_inits(res: Residuals, cfg: ProblemConfig) -> list[np.ndarray]:
    """The shortest free polyline around the obstacles, re-timed (empty if there is none)."""
    pts = shortest_free_path(res.start, res.goal, res.obstacles, _detour_clearance(cfg))
    if pts is None:
        return []
    return [_retime(res, _resample(pts, res.T), cfg)]


def _brake_to_rest(res: Residuals, cfg: ProblemConfig) -> np.ndarray:
    """Positions (n, 2) [m] of braking from the start state to rest along its velocity.

    The speed falls by :data:`RETIME_ACCEL_FRACTION` of the acceleration target per step, the
    direction is kept; the last row is the stopping point (empty when the start is at rest).
    """
    dv = RETIME_ACCEL_FRACTION * cfg.accel_target * DT
    p = res.start.copy()
    v = res.start_velocity.copy()
    out: list[np.ndarray] = []
    speed = float(np.linalg.norm(v))
    while speed > 0.0 and len(out) < res.T - 2:
        slower = max(0.0, speed - dv)
        v = v * (slower / speed)
        p = p + v * DT
        out.append(p.copy())
        speed = slower
    return np.array(out).reshape(-1, 2)


def _brake_detour_init(res: Residuals, cfg: ProblemConfig) -> np.ndarray | None:
    """Brake to rest along the start velocity, then the re-timed shortest free polyline.

    Returns (T-1, 2) [m], or ``None`` without a free path from the stopping point.
    """
    head = _brake_to_rest(res, cfg)
    stop = head[-1] if len(head) else res.start
    pts = shortest_free_path(stop, res.goal, res.obstacles, _detour_clearance(cfg))
    if pts is None:
        return None
    tail = _retime_along(stop, 0.0, pts[1:-1], res.goal, res.T - 1 - len(head), cfg)
    return np.vstack([head, tail])


class _LMBudget(TypedDict):
    """Keyword arguments of :func:`_solve_lm` that set the fallback's budget."""

    max_iterations: int | None
    max_step: float
    line_search_steps: int | None


_ESCALATED = {"speed": "w_limit", "workspace": "w_limit", "accel": "w_accel_limit"}
"""Weight of :class:`ProblemConfig` that prices each :class:`Violation` field (but clearance)."""


def _fallback(res: Residuals, cfg: SolverConfig) -> tuple[np.ndarray | None, str, int]:
    """The fallback attempt (module docstring): ``(z or None, note, iterations)``.

    ``z`` (T-1, 2) [m] is converged *and* feasible when it is not ``None``.
    """
    pc = cfg.problem
    z0 = _brake_detour_init(res, pc)
    if z0 is None:
        return None, "no free path for the fallback", 0
    solve: _LMBudget = {
        "max_iterations": cfg.fallback_iterations,
        "max_step": cfg.fallback_max_step,
        "line_search_steps": cfg.fallback_line_search_steps,
    }
    z, _, iterations, status = _solve_lm(res, z0, cfg, **solve)
    weights = {"w_limit": pc.w_limit, "w_accel_limit": pc.w_accel_limit, "w_clear": pc.w_clear}
    for rounds in range(cfg.escalation_rounds + 1):
        if status != "converged":
            return None, f"fallback: {status}", iterations
        viol = _violation(res.padded(z), res.obstacles, pc)
        if viol.feasible:
            raised = [
                f"{k} x{v / getattr(pc, k):g}" for k, v in weights.items() if v > getattr(pc, k)
            ]
            how = f", {', '.join(raised)}" if raised else ""
            return z, f"fallback: brake-then-detour init{how}", iterations
        if rounds == cfg.escalation_rounds:
            break
        names = {_ESCALATED[k] for k in _ESCALATED if getattr(viol, k) > FEASIBILITY_TOL}
        if viol.clearance > FEASIBILITY_TOL:
            names.add("w_clear")
        for k in names:
            weights[k] *= cfg.escalation_factor
        stiff = Residuals(
            res.start,
            res.start_velocity,
            res.goal,
            res.obstacles,
            replace(
                pc,
                w_limit=weights["w_limit"],
                w_accel_limit=weights["w_accel_limit"],
                w_clear=weights["w_clear"],
            ),
        )
        z, _, it, status = _solve_lm(stiff, z, cfg, **solve)
        iterations += it
    return None, f"fallback: infeasible after {cfg.escalation_rounds} escalations", iterations


def _resample(pts: np.ndarray, n: int) -> np.ndarray:
    """``n`` points evenly spaced along a polyline (its start excluded) [m]."""
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    s = np.linspace(0.0, arc[-1], n + 1)[1:]
    return np.stack([np.interp(s, arc, pts[:, 0]), np.interp(s, arc, pts[:, 1])], axis=-1)


def optimize_trajectory(
    start: np.ndarray,
    start_velocity: np.ndarray,
    goal: np.ndarray,
    obstacles: np.ndarray | None = None,
    cfg: SolverConfig | None = None,
) -> TrajectoryResult:
    """Optimize a trajectory from ``(start, start_velocity)`` to ``goal`` at rest.

    Args:
        start: Start position (2,) [m], inside the workspace.
        start_velocity: Start velocity (2,) [m/s].
        goal: Goal position (2,) [m], inside the workspace and ``margin`` clear of obstacles.
        obstacles: Obstacle encoding (K, 6) (see :mod:`sa_arm.geometry`); empty slots ignored.
        cfg: Solver settings (defaults reproduce the shipped expert datasets).

    Returns:
        The trajectory; check :attr:`TrajectoryResult.converged` before using it.

    Raises:
        InvalidCommandError: NaN / inf or wrongly shaped input (obstacles not (K, 6)).
        SceneError: start or goal outside the workspace.
        InfeasibleProblemError: goal inside an obstacle or its margin.
        ValueError: settings :meth:`SolverConfig.check` refuses (e.g. ``max_iterations`` 0).
    """
    cfg = (cfg or SolverConfig()).check()  # ~6 us; a run takes milliseconds
    pc = cfg.problem
    obs_in = np.zeros((0, OBSTACLE_FEATURES)) if obstacles is None else obstacles
    p0, v0, g, obs = _check_inputs(start, start_velocity, goal, obs_in, pc.margin)
    res = Residuals(p0, v0, g, obs, pc)
    z_lin = _quadratic_init(res, [], 0.0)
    best: tuple[float, np.ndarray, str] | None = None
    first: tuple[float, np.ndarray, str] | None = None
    iterations = 0
    candidates = [z_lin]
    tried_detours = False
    while candidates:
        z0 = candidates.pop(0)
        z, f, it, status = _solve_lm(res, z0, cfg)
        iterations += it
        P = res.padded(z)
        ok = status == "converged" and _violation(P, obs, pc).feasible
        if first is None:
            first = (f, z, status)
        if ok and (best is None or f < best[0]):
            best = (f, z, status)
        if best is None and not tried_detours and cfg.detours and len(obs):
            candidates += _detour_inits(res, pc)
            tried_detours = True
    assert first is not None
    note = ""
    if best is None and cfg.fallback and cfg.detours:
        z_fb, note, it = _fallback(res, cfg)
        iterations += it
        if z_fb is not None:
            # The cost of the original problem (the escalated weights only steered LM there).
            best = (res.cost(res.cost_terms(res.padded(z_fb))), z_fb, "converged")
    f, z, status = best if best is not None else first
    P = res.padded(z)
    viol = _violation(P, obs, pc)
    converged = status == "converged" and viol.feasible
    if status == "converged" and not viol.feasible:
        status = f"infeasible local minimum ({viol})"
    if note:
        status = f"{status} ({note})"
    positions = P[1:-1]
    velocities = (P[1:-1] - P[:-2]) / DT
    return TrajectoryResult(
        positions=positions,
        velocities=velocities,
        commands=commands(P),
        cost=float(f),
        violation=viol,
        converged=converged,
        iterations=iterations,
        status=status,
    )
