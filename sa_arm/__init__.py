"""sa_arm: shared autonomy for robot teleoperation.

A person steers, the robot infers which object they want, and an arbitration function decides
how much the robot's own motion bends the person's command (Oh, Toussaint & Mainprice 2019).
"""

__version__ = "0.1.0"

from sa_arm.errors import (
    CheckpointError,
    DataFileError,
    InvalidCommandError,
    SaArmError,
    SceneError,
    UnknownNameError,
)
from sa_arm.operators.base import BatchOfOperators, Operator, OperatorBatch, OperatorCommand
from sa_arm.operators.participant import SimulatedParticipants
from sa_arm.operators.population import participant, participants, population
from sa_arm.scene import Box, Disc, Scene, eval_scene_set, sample_scene, sample_scenes
from sa_arm.worlds.base import Outcome, Phase, PlanarView, StepResult, World
from sa_arm.worlds.planar import PlanarWorld, PlanarWorldBatch


def _register_envs() -> None:
    try:
        from sa_arm.worlds.gym_env import register
    except ImportError:  # gymnasium missing: the worlds still work
        return
    register()


_register_envs()

__all__ = [
    "BatchOfOperators",
    "Box",
    "CheckpointError",
    "DataFileError",
    "Disc",
    "InvalidCommandError",
    "Operator",
    "OperatorBatch",
    "OperatorCommand",
    "Outcome",
    "Phase",
    "PlanarView",
    "PlanarWorld",
    "PlanarWorldBatch",
    "SaArmError",
    "Scene",
    "SceneError",
    "SimulatedParticipants",
    "StepResult",
    "UnknownNameError",
    "World",
    "__version__",
    "eval_scene_set",
    "participant",
    "participants",
    "population",
    "sample_scene",
    "sample_scenes",
]
