"""The sum-of-squares trajectory problem of the expert, and its banded Gauss-Newton system.

The gripper follows the planar world's dynamics (see :mod:`sa_arm.constants`): a velocity command
``u_t`` [m/s] moves the velocity by a first-order response ``v_{t+1} = v_t + k (u_t - v_t)`` with
``k = 1 - exp(-DT / tau)``, and the position integrates ``x_{t+1} = x_t + v_{t+1} DT``. Decision
variables are the positions ``x_1 .. x_{T-1}``; ``x_{-1} = x_0 - v_0 DT`` encodes the start
velocity and ``x_T = x_{T+1} = goal`` the goal at rest. Velocities, accelerations and commands are
then *linear* three-point stencils of the positions, so the Jacobian of every residual is banded
(upper bandwidth 5 in the interleaved ``[x_1, y_1, x_2, y_2, ...]`` layout).

Residuals (Gauss-Newton minimises half their squared sum):

- smoothness: ``w_acc * a_t`` for ``t = 0..T`` (squared accelerations, as in the paper's
  Gauss-Newton optimizer [Mainprice et al. 2016], which the paper's motion network imitates);
- goal tracking: ``w_goal * (x_t - goal)`` for ``t = 1..T-1``; a time-invariant running cost that
  makes the optimal motion (nearly) a *stationary* feedback law, which a state-space policy can
  represent (with ``w_goal = 0`` the problem is pure minimum acceleration);
- limits (hinges): ``w_limit * max(0, |u_t| - s v_max)`` and
  ``w_accel_limit * max(0, |a_t| - s a_max)``, ``s`` = ``limit_slack`` (0.97: the limits are
  aimed at from just inside); bounding the command also bounds the velocity (a convex
  combination of command and velocity);
- preferred clearance (soft hinge): ``w_prefer * max(0, prefer - sdf_k(x_t))``: keeps the
  path a few centimetres off obstacles where that costs little, so that a policy imitating it
  is not one small error away from contact;
- clearance (hinge): ``w_clear * max(0, margin + margin_slack - sdf_k(x_t))`` for every obstacle
  ``k`` (the slack so that the soft hinge leaves ``margin`` itself clear), with the
  analytic gradient of the disc / box signed distance;
- workspace (hinge): ``w_limit * max(0, lo - x_t, x_t - hi)`` per coordinate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from sa_arm.constants import DT, MAX_ACCEL, MAX_SPEED, VELOCITY_TIME_CONSTANT, WORKSPACE_SIZE

BANDWIDTH = 5
"""Upper bandwidth of J^T J in the interleaved layout: 3-point stencils, 2 coordinates."""

SPEED_BAND = 0.0
"""Speed below the limit from which its hinge enters the Gauss-Newton Hessian [m/s]."""
ACCEL_BAND = 0.0
"""Acceleration below the limit from which its hinge enters the Hessian [m/s^2]."""
CLEAR_BAND = 0.0
"""Clearance beyond the margin from which its hinge enters the Hessian [m]."""

RESPONSE_GAIN = 1.0 - math.exp(-DT / VELOCITY_TIME_CONSTANT)
"""Fraction ``k`` of the command-velocity gap closed in one decision period [-]."""


@dataclass(frozen=True)
class ProblemConfig:
    """Weights and limits of the trajectory problem.

    Attributes:
        horizon: Steps ``T`` to reach the goal at rest [steps] (3 s at DT = 0.05 s).
        w_acc: Weight of accelerations [1 / (m/s^2)].
        w_goal: Weight of the distance to the goal at every step [1 / m].
        w_limit: Weight of speed and workspace excess [1 / (m/s)], [1 / m].
        w_accel_limit: Weight of acceleration excess [1 / (m/s^2)] (``w_limit * DT``: an
            excess of ``a`` costs as much as a speed excess of ``a * DT``).
        w_clear: Weight of clearance deficit [1 / m].
        w_prefer: Weight of the deficit to the preferred clearance [1 / m].
        prefer: Preferred clearance from obstacles (a soft target) [m].
        margin: Clearance every waypoint keeps from every obstacle [m].
        margin_slack: Extra clearance the hinge aims for, so that the soft hinge leaves the
            hard margin satisfied [m].
        limit_slack: Fraction of the speed / acceleration limits the hinges aim for [-].
        max_speed: Speed limit of the command and the velocity [m/s].
        max_accel: Acceleration limit [m/s^2].
    """

    horizon: int = 60
    w_acc: float = 1.0
    w_goal: float = 12.0
    w_limit: float = 300.0
    w_accel_limit: float = 15.0
    w_clear: float = 3000.0
    w_prefer: float = 100.0
    prefer: float = 0.04
    margin: float = 0.01
    margin_slack: float = 0.002
    limit_slack: float = 0.97
    max_speed: float = MAX_SPEED
    max_accel: float = MAX_ACCEL

    @cached_property
    def speed_target(self) -> float:
        return self.limit_slack * self.max_speed

    @cached_property
    def accel_target(self) -> float:
        return self.limit_slack * self.max_accel


# Three-point stencils on (x_{t-1}, x_t, x_{t+1}) for t = 0..T.
_ACC = np.array([1.0, -2.0, 1.0]) / DT**2
_CMD = np.array(
    [
        -1.0 / DT + 1.0 / (DT * RESPONSE_GAIN),
        1.0 / DT - 2.0 / (DT * RESPONSE_GAIN),
        1.0 / (DT * RESPONSE_GAIN),
    ]
)
WORKSPACE_SLACK = 0.002
"""Distance inside the workspace edge the workspace hinge aims for [m] (the soft hinge then
leaves the hard edge satisfied)."""
_LO = np.full(2, WORKSPACE_SLACK)
_HI = np.asarray(WORKSPACE_SIZE, dtype=float) - WORKSPACE_SLACK


def stencil(P: np.ndarray, coef: np.ndarray) -> np.ndarray:
    """Apply a 3-point stencil to padded positions P (T+3, 2): rows t = 0..T, shape (T+1, 2)."""
    return coef[0] * P[:-2] + coef[1] * P[1:-1] + coef[2] * P[2:]


def commands(P: np.ndarray) -> np.ndarray:
    """Velocity commands ``u_t`` [m/s] for t = 0..T of padded positions (T+3, 2) [m]."""
    return stencil(P, _CMD)


def accelerations(P: np.ndarray) -> np.ndarray:
    """Accelerations ``a_t`` [m/s^2] for t = 0..T of padded positions (T+3, 2) [m]."""
    return stencil(P, _ACC)


def velocities(P: np.ndarray) -> np.ndarray:
    """Velocities ``v_t`` [m/s] for t = 0..T of padded positions (T+3, 2) [m]."""
    return (P[1:-1] - P[:-2]) / DT


def sdf_and_grad(p: np.ndarray, obstacles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance of points to each present obstacle and its analytic gradient.

    Args:
        p: Points (N, 2) [m].
        obstacles: Present obstacle rows (K, 6) (see :mod:`sa_arm.geometry`).

    Returns:
        ``(d, g)``: distances (N, K) [m] and unit gradients (N, K, 2) [-].
    """
    rel = p[:, None, :] - obstacles[None, :, 2:4]
    size = obstacles[None, :, 4:6]
    is_box = obstacles[None, :, 1] > 0.5
    # Disc.
    rn = np.sqrt(rel[..., 0] ** 2 + rel[..., 1] ** 2)
    d_disc = rn - size[..., 0]
    g_disc = rel / np.maximum(rn, 1e-12)[..., None]
    # Box.
    q = np.abs(rel) - size
    sgn = np.where(rel >= 0, 1.0, -1.0)
    qp = np.maximum(q, 0.0)
    qn = np.sqrt(qp[..., 0] ** 2 + qp[..., 1] ** 2)
    outside = qn > 0
    d_box = qn + np.minimum(np.maximum(q[..., 0], q[..., 1]), 0.0)
    g_out = sgn * qp / np.maximum(qn, 1e-12)[..., None]
    x_major = q[..., 0] >= q[..., 1]
    g_in = sgn * np.stack([x_major, ~x_major], axis=-1)
    g_box = np.where(outside[..., None], g_out, g_in)
    d = np.where(is_box, d_box, d_disc)
    g = np.where(is_box[..., None], g_box, g_disc)
    return d, g


class Residuals:
    """Residuals of one problem instance and their banded normal equations.

    Args:
        start: Start position (2,) [m].
        start_velocity: Start velocity (2,) [m/s].
        goal: Goal position (2,) [m].
        obstacles: Present obstacle rows (K, 6), K may be 0.
        cfg: Weights and limits.
    """

    def __init__(
        self,
        start: np.ndarray,
        start_velocity: np.ndarray,
        goal: np.ndarray,
        obstacles: np.ndarray,
        cfg: ProblemConfig,
    ) -> None:
        self.cfg = cfg
        self.T = cfg.horizon
        self.goal = goal
        self.start = start
        self.start_velocity = start_velocity
        self.obstacles = obstacles
        P = np.empty((self.T + 3, 2))
        P[0] = start - start_velocity * DT
        P[1] = start
        P[-2:] = goal
        self._P = P

    def padded(self, z: np.ndarray) -> np.ndarray:
        """Padded positions (T+3, 2) [m] for free positions z (T-1, 2) [m]."""
        P = self._P.copy()
        P[2:-2] = z
        return P

    def cost_terms(self, P: np.ndarray) -> dict[str, np.ndarray]:
        """Residual values by term (for the cost) and the stencil results the Jacobian needs."""
        c = self.cfg
        a = accelerations(P)
        u = commands(P)
        x = P[2:-2]
        un = np.sqrt(u[:, 0] ** 2 + u[:, 1] ** 2)
        an = np.sqrt(a[:, 0] ** 2 + a[:, 1] ** 2)
        out = {
            "a": a,
            "x": x,
            "u": u,
            "un": un,
            "an": an,
            "r_acc": c.w_acc * a,
            "r_goal": c.w_goal * (x - self.goal),
            "r_speed": c.w_limit * np.maximum(un - c.speed_target, 0.0),
            "r_accel": c.w_accel_limit * np.maximum(an - c.accel_target, 0.0),
            "r_lo": c.w_limit * np.maximum(_LO - x, 0.0),
            "r_hi": c.w_limit * np.maximum(x - _HI, 0.0),
        }
        if len(self.obstacles):
            d, g = sdf_and_grad(x, self.obstacles)
            out["d"] = d
            out["g"] = g
            out["r_clear"] = c.w_clear * np.maximum(c.margin + c.margin_slack - d, 0.0)
            out["r_prefer"] = c.w_prefer * np.maximum(c.prefer - d, 0.0)
        return out

    @staticmethod
    def cost(terms: dict[str, np.ndarray]) -> float:
        """Half the squared sum of every residual."""
        return 0.5 * sum(float(np.sum(terms[k] ** 2)) for k in terms if k.startswith("r_"))

    def normal_equations(self, terms: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """Banded ``J^T J`` (upper form, for ``solveh_banded``) and ``J^T r`` over the free vars."""
        c = self.cfg
        T = self.T
        n_pad = 2 * (T + 3)
        ab = np.zeros((BANDWIDTH + 1, n_pad))
        grad = np.zeros((T + 3, 2))
        # Three-point blocks over (x_{t-1}, x_t, x_{t+1}), t = 0..T: 6 x 6 in local vars.
        w2 = c.w_acc**2
        blocks = np.zeros((T + 1, 6, 6))
        eye = np.eye(2)
        for j in range(3):
            for m in range(3):
                blocks[:, 2 * j : 2 * j + 2, 2 * m : 2 * m + 2] += w2 * _ACC[j] * _ACC[m] * eye
        speed_near = c.speed_target - SPEED_BAND
        accel_near = c.accel_target - ACCEL_BAND
        for key, coef, norm, val, near, w in (
            ("r_speed", _CMD, terms["un"], terms["u"], speed_near, c.w_limit),
            ("r_accel", _ACC, terms["an"], terms["a"], accel_near, c.w_accel_limit),
        ):
            r = terms[key]
            active = r > 0
            # Hessian also for hinges within a band below their limit: a step that takes
            # them over the limit is then priced, instead of overshooting and being rejected.
            n = np.where((norm > near)[:, None], val / np.maximum(norm, 1e-12)[:, None], 0.0)
            # Gauss-Newton term w^2 n n^T plus the (PSD) curvature of the norm,
            # w r (I - n n^T) / |.|: the full Hessian of this hinge, which keeps steps
            # tangent to the limit circle from overshooting.
            nn = w**2 * n[:, :, None] * n[:, None, :]
            curv = np.where(active, w * r / np.maximum(norm, 1e-12), 0.0)
            nn += curv[:, None, None] * (eye - n[:, :, None] * n[:, None, :])
            for j in range(3):
                for m in range(3):
                    blocks[:, 2 * j : 2 * j + 2, 2 * m : 2 * m + 2] += coef[j] * coef[m] * nn
                grad[j : j + T + 1] += (w * coef[j] * r)[:, None] * n
        for j in range(3):
            grad[j : j + T + 1] += c.w_acc * _ACC[j] * terms["r_acc"]
        for a in range(6):
            for b in range(a, 6):
                # Row var 2*t + a, column var 2*t + b (t = block index, padded point t-1+...).
                ab[BANDWIDTH + a - b, b : b + 2 * (T + 1) : 2] += blocks[:, a, b]
        # One-point terms on the free points x_1..x_{T-1} (padded points 2..T).
        diag = np.zeros((T - 1, 2, 2))
        diag += c.w_goal**2 * eye
        grad[2:-2] += c.w_goal * terms["r_goal"]
        x = terms["x"]
        lim = (x < _LO + CLEAR_BAND) | (x > _HI - CLEAR_BAND)
        diag[:, 0, 0] += c.w_limit**2 * lim[:, 0]
        diag[:, 1, 1] += c.w_limit**2 * lim[:, 1]
        grad[2:-2] += c.w_limit * (terms["r_hi"] - terms["r_lo"])
        if "r_clear" in terms:
            r = terms["r_clear"]
            g = terms["g"] * (terms["d"] < c.margin + c.margin_slack + CLEAR_BAND)[..., None]
            diag += c.w_clear**2 * np.einsum("tki,tkj->tij", g, g)
            grad[2:-2] -= c.w_clear * np.einsum("tk,tki->ti", r, g)
            r = terms["r_prefer"]
            g = terms["g"] * (r > 0)[..., None]
            diag += c.w_prefer**2 * np.einsum("tki,tkj->tij", g, g)
            grad[2:-2] -= c.w_prefer * np.einsum("tk,tki->ti", r, g)
        lo = 4
        ab[BANDWIDTH, lo : lo + 2 * (T - 1) : 2] += diag[:, 0, 0]
        ab[BANDWIDTH, lo + 1 : lo + 2 * (T - 1) : 2] += diag[:, 1, 1]
        ab[BANDWIDTH - 1, lo + 1 : lo + 2 * (T - 1) : 2] += diag[:, 0, 1]
        return ab[:, lo : lo + 2 * (T - 1)], grad[2:-2].reshape(-1)
