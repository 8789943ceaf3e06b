"""Worlds: the planar pick-and-place world and the Baxter arm world, one interface."""

from sa_arm.worlds.base import Outcome, Phase, PlanarView, StepResult, World

__all__ = ["Outcome", "Phase", "PlanarView", "StepResult", "World"]
