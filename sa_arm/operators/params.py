"""Parameters of the simulated participant, their ranges and where they come from.

Each participant of a population draws every parameter uniformly from its range (see
:mod:`sa_arm.operators.population`). The ranges were fixed from the motor-control literature
before any method was evaluated, and are not tuned to make any arbitration look good.

| name | range | unit | meaning (source) |
|---|---|---|---|
| reaction_time | 0.20-0.35 | s | simple visual reaction time before the first movement (Luce 1986) |
| feedback_delay | 0.10-0.20 | s | visuomotor feedback delay: the person sees the gripper this late (Franklin & Wolpert 2011) |
| duration_ref | 0.30-0.45 | s | duration of a 10 cm submovement (Flash & Hogan 1985 minimum-jerk fits) |
| duration_exponent | 0.25-0.40 | - | duration grows as amplitude^exponent (Gordon et al. 1994) |
| noise_gain | 0.020-0.040 | s | signal-dependent noise: endpoint SD = gain x mean speed (Schmidt et al. 1979; Harris & Wolpert 1998) |
| heading_noise | 0.03-0.08 | rad | SD of slowly varying heading error of the command (van Beers et al. 2004) |
| feedback_gain | 1.5-3.5 | 1/s | gain of corrective steering toward the intended path (Saunders & Knill 2003) |
| path_margin | 0.020-0.032 | m | clearance the person keeps from obstacles along a curved path |
| path_curvature | 0.02-0.08 | - | SD of the sideways bulge of a free-space path, as a fraction of its length (Morasso 1981) |
| peak_speed | 0.70-0.95 | x MAX_SPEED | fastest planned submovement peak (commands with corrections can exceed it) |
| dwell | 0.05-0.15 | s | verification pause between submovements (Meyer et al. 1988) |
| caution | 0.6-1.0 | - | planned endpoint SD / tolerance: how much precision the person plans for (Meyer et al. 1988) |
| accuracy | 0.50-0.80 | x radius | the person presses grasp when the gripper looks within this fraction of the radius |
| left_bias | 0.0-1.0 | - | probability of passing an obstacle on the left when both sides are as short |
| hesitation_probability | 0.00-0.20 | - | chance per episode of one pause during the reach (optional behaviour) |
| hesitation_duration | 0.30-0.80 | s | length of that pause |
| decoy_probability | 0.00-0.15 | - | chance per episode that the first submovement heads to another object |
| decoy_switch | 0.40-0.70 | - | fraction of that first submovement after which the person turns to the target |

Fixed constants of the model (same for everyone) are below the table in code.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from typing import Any

PARAMETER_RANGES: dict[str, tuple[float, float, str]] = {
    "reaction_time": (0.20, 0.35, "s"),
    "feedback_delay": (0.10, 0.20, "s"),
    "duration_ref": (0.30, 0.45, "s"),
    "duration_exponent": (0.25, 0.40, "-"),
    "noise_gain": (0.020, 0.040, "s"),
    "heading_noise": (0.03, 0.08, "rad"),
    "feedback_gain": (1.5, 3.5, "1/s"),
    "path_margin": (0.020, 0.032, "m"),
    "path_curvature": (0.02, 0.08, "-"),
    "peak_speed": (0.70, 0.95, "x MAX_SPEED"),
    "dwell": (0.05, 0.15, "s"),
    "caution": (0.6, 1.0, "-"),
    "accuracy": (0.50, 0.80, "x radius"),
    "left_bias": (0.0, 1.0, "-"),
    "hesitation_probability": (0.00, 0.20, "-"),
    "hesitation_duration": (0.30, 0.80, "s"),
    "decoy_probability": (0.00, 0.15, "-"),
    "decoy_switch": (0.40, 0.70, "-"),
}
"""name -> (low, high, unit) of every participant parameter."""

PERPENDICULAR_NOISE_RATIO = 0.5
"""Endpoint SD across the movement / along it (van Beers, Haggard & Wolpert 2004)."""
HEADING_CORRELATION_TIME = 0.3
"""Correlation time of the heading error (Ornstein-Uhlenbeck) [s]."""
REFERENCE_AMPLITUDE = 0.10
"""Amplitude at which ``duration_ref`` applies [m]."""
DURATION_BOUNDS = (0.20, 2.50)
"""Shortest and longest submovement [s]."""
MIN_JERK_PEAK = 1.875
"""Peak speed of a minimum-jerk movement / its mean speed (Flash & Hogan 1985)."""


@dataclass(frozen=True)
class ParticipantParams:
    """One simulated participant; see the module docstring for each field's unit and source."""

    name: str
    reaction_time: float
    feedback_delay: float
    duration_ref: float
    duration_exponent: float
    noise_gain: float
    heading_noise: float
    feedback_gain: float
    path_margin: float
    path_curvature: float
    peak_speed: float
    dwell: float
    caution: float
    accuracy: float
    left_bias: float
    hesitation_probability: float
    hesitation_duration: float
    decoy_probability: float
    decoy_switch: float

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> ParticipantParams:
        names = {f.name for f in fields(cls)}
        missing = names - set(d)
        if missing:
            raise ValueError(f"participant parameters: missing {sorted(missing)}")
        return cls(**{k: d[k] for k in names})

    def validate(self) -> None:
        """Raise ValueError naming any parameter outside its documented range."""
        for key, (lo, hi, unit) in PARAMETER_RANGES.items():
            value = getattr(self, key)
            if not lo - 1e-12 <= value <= hi + 1e-12:
                raise ValueError(f"{self.name}: {key}={value} outside [{lo}, {hi}] {unit}")
