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

_LAZY: dict[str, str] = {
    # name -> module (imported on first use: torch and MuJoCo load only when needed)
    "ArmWorld": "sa_arm.worlds.arm.world",
    "linear_blend": "sa_arm.policy.blend",
    "geometric_blend": "sa_arm.policy.blend",
    "hindsight_alpha": "sa_arm.policy.hindsight",
    "IntentNet": "sa_arm.policy.intent",
    "IntentPredictor": "sa_arm.policy.intent_predictor",
    "MotionNet": "sa_arm.policy.motion",
    "MotionPolicy": "sa_arm.policy.motion",
    "ArbitrationNet": "sa_arm.policy.arbitration",
    "SharedAssistance": "sa_arm.policy.shared",
    "CeilingAssistance": "sa_arm.policy.ceiling",
    "StallOverride": "sa_arm.policy.override",
    "MotionRescue": "sa_arm.policy.motion_rescue",
    "NoisyPursuit": "sa_arm.operators.pursuit",
    "PathField": "sa_arm.pathfield",
    "SharedPolicy": "sa_arm.policy.shared",
    "build_mode": "sa_arm.modes",
    "mode_names": "sa_arm.modes",
    "ModeConfig": "sa_arm.modes",
    "Episode": "sa_arm.data",
    "EpisodeFile": "sa_arm.data",
    "EpisodeWriter": "sa_arm.data",
    "EpisodeSpec": "sa_arm.rollout",
    "OperatorSpec": "sa_arm.rollout",
    "make_jobs": "sa_arm.rollout",
    "run_rollouts": "sa_arm.rollout",
    "CollectConfig": "sa_arm.study",
    "collect": "sa_arm.study",
    "EvaluateConfig": "sa_arm.study",
    "evaluate": "sa_arm.study",
    "TransferConfig": "sa_arm.transfer_eval",
    "transfer": "sa_arm.transfer_eval",
    "AggregateConfig": "sa_arm.aggregation",
    "aggregate": "sa_arm.aggregation",
    "compare_losses": "sa_arm.loss_comparison",
    "optimize_trajectory": "sa_arm.expert",
}


def __getattr__(name: str) -> object:
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'sa_arm' has no attribute {name!r}")


def __dir__() -> list[str]:
    """The module's names including the lazily imported ones (for ``dir`` and completion)."""
    return sorted(set(globals()) | set(_LAZY))


def _register_envs() -> None:
    try:
        from sa_arm.worlds.gym_env import register
    except ImportError:  # gymnasium missing: the worlds still work
        return
    register()


_register_envs()

__all__ = [
    *sorted(_LAZY),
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
