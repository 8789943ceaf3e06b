"""Hand-crafted arbitration: alpha as a fixed function of the intent confidence.

``confidence`` is the normalised window score of the predicted goal ``g*`` (in [1/4, 1] with four
objects; see :mod:`sa_arm.policy.intent`), ``margin`` the gap between the two best normalised
window scores ``p1 - p2``.

- ``linear-timid`` (Dragan & Srinivasa 2013, "timid": assistance only when very confident):
  linear blend (Eq. 1) with ``alpha = ramp(confidence; 0.6, 0.9)``.
- ``linear-aggressive`` (Dragan & Srinivasa 2013, "aggressive": assistance early):
  linear blend with ``alpha = ramp(confidence; 0.3, 0.5)``.
- ``margin-gate`` (the rule of Javdani et al.'s ADA code: assist fully toward the best goal only
  when ``p1 - p2 > 0.4``): linear blend with ``alpha = 1[margin > 0.4]``. When the gate is open
  the robot's command replaces the person's (``a_s = a_r``), as the issue specifies; ADA's own
  action there is the person's command *plus* the assistance, which no blend of Eq. 1 gives.
- ``geometric-handcrafted`` (our reading of the paper's first study: "calculate a confidence
  value from intent prediction and map it to an arbitration function similar to [Dragan]"):
  geometric blend (Eq. 2) with ``alpha = ramp(confidence; 0.4, 0.8)``. The paper does not name
  that study's blend; Eq. 2 is the blend it introduces, and its Fig. 3 baseline is the *timid*
  rule, which ``linear-timid`` is. E1 runs all four, so either reading is covered.

``ramp(c; lo, hi) = clip((c - lo) / (hi - lo), 0, 1)``. The thresholds are ours, fixed before any
evaluation; the papers give the shapes, not these numbers for this task.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


def ramp(c: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """``clip((c - lo) / (hi - lo), 0, 1)``."""
    return np.clip((np.asarray(c, dtype=float) - lo) / (hi - lo), 0.0, 1.0)


@dataclass(frozen=True)
class HandcraftedArbiter:
    """A hand-crafted mode: its blend and its alpha rule.

    Attributes:
        blend: ``linear`` (Eq. 1) or ``geometric`` (Eq. 2).
        rule: ``alpha = rule(confidence, margin)``.
        doc: One line for tables.
    """

    blend: str
    rule: Callable[[np.ndarray, np.ndarray], np.ndarray]
    doc: str

    def alpha(self, confidence: np.ndarray, margin: np.ndarray) -> np.ndarray:
        return np.asarray(self.rule(confidence, margin), dtype=float)


TIMID = (0.6, 0.9)
AGGRESSIVE = (0.3, 0.5)
MARGIN_GATE = 0.4
GEOMETRIC = (0.4, 0.8)

HANDCRAFTED: dict[str, HandcraftedArbiter] = {
    "linear-timid": HandcraftedArbiter(
        "linear", lambda c, m: ramp(c, *TIMID), "linear, alpha = ramp(conf; 0.6, 0.9)"
    ),
    "linear-aggressive": HandcraftedArbiter(
        "linear", lambda c, m: ramp(c, *AGGRESSIVE), "linear, alpha = ramp(conf; 0.3, 0.5)"
    ),
    "margin-gate": HandcraftedArbiter(
        "linear", lambda c, m: (np.asarray(m) > MARGIN_GATE).astype(float), "linear, p1-p2 > 0.4"
    ),
    "geometric-handcrafted": HandcraftedArbiter(
        "geometric", lambda c, m: ramp(c, *GEOMETRIC), "geometric, alpha = ramp(conf; 0.4, 0.8)"
    ),
}
"""Every hand-crafted mode by name."""
